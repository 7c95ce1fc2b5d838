"""Cost of one exported ``piezoid_ctl_step`` call (issue 15), compiled -O2.

Two cases on the stack-a plant: PAVPF with the inverse of a 10-operator PI model as
feedforward, and RC around the PID with N = 1000 (a 0.2 s reference period at 5 kHz).
Each is exported in double and float, compiled with the system C compiler at -O2, and
timed over 4 million calls on a sine with measurement noise (saturation included).
Goal: well under 1 µs per call. Baseline in the same run: piezoid's own per-sample
Python law (``piezoid.export.ExportedLaw.step``) on the same inputs.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from piezoid.artifacts import make_artifact
from piezoid.data import read_log
from piezoid.design.api import controller_body, design_method
from piezoid.export import ExportedLaw, export_c
from piezoid.hysteresis.fitting import fit_log
from piezoid.plant.identify import fit_plant, frf_from_log, plant_body

DATA = Path(__file__).resolve().parents[1] / "datasets" / "stack-a"
CALLS = 4_000_000
PY_CALLS = 20_000

MAIN = r"""
#include <stdio.h>
#include <time.h>
#include <math.h>
#include "piezoid_ctl.h"
#define NS 4096
int main(void)
{
    static double r[NS], y[NS];
    piezoid_ctl_state s;
    long k, calls = %(calls)d;
    double acc = 0, t0, t1;
    unsigned u = 12345u;
    for (k = 0; k < NS; ++k) {
        u = u * 1103515245u + 12345u;
        r[k] = 38.0 + 40.0 * sin(6.283185307179586 * (double)k / 1000.0);
        y[k] = r[k] - 0.5 + (double)(u >> 16) / 65536.0;
    }
    piezoid_ctl_reset(&s);
    t0 = (double)clock();
    for (k = 0; k < calls; ++k) acc += piezoid_ctl_step(&s, r[k & (NS - 1)], y[k & (NS - 1)]);
    t1 = (double)clock();
    printf("%%.6g %%.17g\n", 1e9 * (t1 - t0) / CLOCKS_PER_SEC / (double)calls, acc);
    return 0;
}
"""


def _designs():
    log = read_log(DATA / "stepped_sine.csv")
    plant = make_artifact(
        "plant-model", plant_body(fit_plant(frf_from_log(log, "stepped-sine"), 2, 3))
    )
    ts = log.dt
    pav = design_method(plant, "pavpf", ts)
    rc = design_method(plant, "rc", ts, period_s=1000 * ts)
    sine = read_log(DATA / "sine_10hz.csv")
    fit = fit_log(sine, "pi", "forward", n_operators=10)
    hyst = make_artifact(
        "hysteresis-model",
        {
            "model": "pi",
            "direction": "forward",
            "params": fit.params,
            "metrics": {"train": fit.train, "validation": []},
        },
        provenance=sine.provenance(),
    )

    def ctl(design):
        return make_artifact("controller", controller_body(design, plant, ts, "tustin"))

    return (
        ("PAVPF + 10-operator PI inverse", ctl(pav), hyst),
        ("RC (N = 1000) around the PID", ctl(rc), None),
    )


def _c_ns(cc: str, ctl: dict, hyst: dict | None, single: bool, work: Path) -> float:
    e = export_c(ctl, hyst, single=single)
    d = Path(tempfile.mkdtemp(dir=work))
    (d / e.header_name).write_text(e.header)
    (d / e.source_name).write_text(e.source)
    (d / "main.c").write_text(MAIN % {"calls": CALLS})
    exe = d / "bench"
    srcs = [str(d / "main.c"), str(d / e.source_name)]
    subprocess.run([cc, "-std=c99", "-O2", f"-I{d}", "-o", str(exe), *srcs, "-lm"], check=True)
    runs = [
        subprocess.run([str(exe)], capture_output=True, text=True, check=True) for _ in range(3)
    ]
    return min(float(p.stdout.split()[0]) for p in runs)


def _py_ns(ctl: dict, hyst: dict | None) -> float:
    law = ExportedLaw(ctl, hyst)
    k = np.arange(PY_CALLS)
    r = 38.0 + 40.0 * np.sin(2 * np.pi * k / 1000.0)
    y = r - 0.5 + np.random.default_rng(0).random(PY_CALLS)
    t0 = time.perf_counter()
    for a, b in zip(r.tolist(), y.tolist(), strict=True):
        law.step(a, b)
    return 1e9 * (time.perf_counter() - t0) / PY_CALLS


def main() -> None:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        print("bench_export: skipped, no system C compiler (cc, gcc or clang) on PATH")
        return
    print(f"bench_export: ns per piezoid_ctl_step, {cc} -O2, {CALLS} calls, best of 3")
    with tempfile.TemporaryDirectory() as tmp:
        for name, ctl, hyst in _designs():
            py = _py_ns(ctl, hyst)
            for single in (False, True):
                ns = _c_ns(cc, ctl, hyst, single, Path(tmp))
                prec = "float " if single else "double"
                print(
                    f"  {name:<32} {prec} {ns:8.1f} ns   Python law {py / 1e3:7.1f} us   "
                    f"ratio {py / ns:7.0f}x"
                )
    print("  goal: well under 1 us (1000 ns) per call")


if __name__ == "__main__":
    main()
