"""Write the stage files of the sample fleet: eight units of one design, one an outlier.

Run by ../regenerate.sh. The design is stack-a; each unit draws its piezo gain, loop
shape, creep gains and resonance from a seeded spread of the size a production line
sees (1-sigma: gain 2 %, alpha 3 %, creep 8 %, natural frequencies 1.5 %). Unit 6 is
the outlier: a stack with 12 % less stroke on a softer flexure (natural frequencies
18 % lower), as a faulty bond would give. Deterministic: the same files every run.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from piezoid.stage import builtin_stage

OUTLIER = 6


def unit_dict(i: int, rng: np.random.Generator) -> dict:
    """The stage description of unit ``i`` (1-based)."""
    base = builtin_stage("stack-a").to_dict()
    act = base["actuators"][0]
    hy = act["hysteresis"]
    k_d, k_alpha, k_creep, k_f = rng.normal(1.0, (0.02, 0.03, 0.08, 0.015))
    if i == OUTLIER:
        k_d, k_f = 0.88 * k_d, 0.82 * k_f
    hy["d_um_per_v"] = round(hy["d_um_per_v"] * k_d, 5)
    hy["alpha"] = round(hy["alpha"] * k_alpha, 5)
    act["creep"]["gains"] = [round(g * k_creep, 6) for g in act["creep"]["gains"]]
    # G(s) -> G(s / k_f): every pole and zero times k_f, the DC gain kept
    n = len(act["den"]) - 1
    m = len(act["num"]) - 1
    act["den"] = [c * k_f**k for k, c in enumerate(act["den"])]
    act["num"] = [c * k_f ** (n - (m - j)) for j, c in enumerate(act["num"])]
    return {"name": f"unit-{i:02d}", **{k: v for k, v in base.items() if k != "name"}}


def main(out_dir: str) -> None:
    """Write unit-01.json ... unit-08.json into ``out_dir``."""
    rng = np.random.default_rng(2028)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for i in range(1, 9):
        (out / f"unit-{i:02d}.json").write_text(json.dumps(unit_dict(i, rng), indent=2) + "\n")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "stages")
