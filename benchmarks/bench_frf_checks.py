"""Cost of the checks on measured points and of the delay-aware searches (issue 25).

Goal: ``piezoid pipeline datasets/stack-a`` no more than 10 % slower than without them.
Two figures, same run:

1. the checks themselves: building the acceptance test of stack-a's plant and judging
   each of its linear designs (sampled loop with the delay, measured points), against
   the design stage they belong to;
2. with ``--baseline DIR`` (a checkout without these checks, e.g. the main branch), the
   whole pipeline of this tree and of DIR, alternated ``--repeat`` times, by CPU time of
   the child processes (wall time on a shared machine measures the other jobs).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _cpu_of(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall


def checks_share() -> None:
    """Time of the acceptance tests inside the design stage of stack-a."""
    from piezoid.data import read_log
    from piezoid.design.api import controller_body, design_method, loop_check
    from piezoid.design.common import LOOPS
    from piezoid.plant.identify import fit_plant, frf_from_log, plant_body

    log = read_log(REPO / "datasets/stack-a/stepped_sine.csv")
    pdoc = plant_body(fit_plant(frf_from_log(log, "stepped-sine"), 2, 3))
    ts = log.dt
    t_design = t_check = 0.0
    for m in ("pavpf", "pvpf", "pid", "smc", "backstepping", "rc", "fhan", "multirate"):
        t0 = time.perf_counter()
        d = design_method(pdoc, m, ts, hysteresis="h.json")
        controller_body(d, pdoc, ts, "tustin")
        t_design += time.perf_counter() - t0
        if d.loop in LOOPS:
            t0 = time.perf_counter()
            loop_check(pdoc, ts).verdict(d)
            t_check += time.perf_counter() - t0
    print(
        f"  stack-a designs: {t_design:.2f} s for 8 methods; one acceptance test per linear "
        f"design {1e3 * t_check:.0f} ms in all ({100 * t_check / t_design:.1f} % of the stage)"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", help="checkout to compare the whole pipeline with")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    print("bench_frf_checks: checks on measured points and delay-aware searches")
    checks_share()
    if not args.baseline:
        return
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    runs: dict[str, list[tuple[float, float]]] = {"this tree": [], "baseline": []}
    for _ in range(args.repeat):
        for name, src in (("this tree", REPO), ("baseline", Path(args.baseline))):
            with tempfile.TemporaryDirectory() as d:
                cmd = [sys.executable, "-m", "piezoid", "pipeline", str(REPO / "datasets/stack-a")]
                runs[name].append(_cpu_of([*cmd, "-o", d], {**env, "PYTHONPATH": str(src)}))
    cpu = {k: min(c for c, _ in v) for k, v in runs.items()}
    for k, v in runs.items():
        print(
            f"  pipeline datasets/stack-a, {k}: CPU {cpu[k]:.2f} s (best of {len(v)}), "
            f"wall {min(w for _, w in v):.2f} s"
        )
    print(
        f"  ratio this tree / baseline (CPU): {cpu['this tree'] / cpu['baseline']:.3f} "
        "(goal <= 1.10)"
    )


if __name__ == "__main__":
    main()
