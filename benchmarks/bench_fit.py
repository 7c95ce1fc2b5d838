"""``piezoid fit-hysteresis`` wall time on a 100 k-sample log (issues 3 and 12).

Goals: PI <= 1 s, MPI <= 3 s, RDPI <= 10 s, and RDPI at most 2x PI (issue 12). The
log is a 20 s multi-rate burst log from the virtual stage at 5 kHz. Baseline in the
same run: ``piezoid info`` on the same log (start-up plus reading the CSV), so the
fit's own share is visible. The commands run alternately, best of several repeats (the
machine may be shared: alternating spreads the other jobs' load over all of them).

The library figures below them time ``fit_log`` alone in this process (wall time, also
alternated): the numerical work without start-up, reading and writing. (Not CPU time:
BLAS threads that spin count in it.)
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPEATS = 3
LIB_REPEATS = 5
GOALS = {"pi": 1.0, "mpi": 3.0, "rdpi": 10.0}


def _cli() -> list[str]:
    exe = shutil.which("piezoid")
    return [exe] if exe else [sys.executable, "-m", "piezoid"]


def _wall(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(_cli() + args, check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "big.csv"
        _wall(
            [
                "simulate",
                "--signal",
                "bursts",
                "--freqs",
                "2,8,30,80",
                "--duration",
                "20",
                "-o",
                str(log),
            ]
        )
        runs = {"info": ["info", str(log)]}
        for model in GOALS:
            out = str(Path(d) / f"{model}.json")
            runs[model] = ["fit-hysteresis", str(log), "--model", model, "-o", out, "--overwrite"]
        best = dict.fromkeys(runs, float("inf"))
        for _ in range(REPEATS):
            for name, args in runs.items():
                best[name] = min(best[name], _wall(args))
        base = best["info"]
        print(
            f"bench_fit: fit-hysteresis on a 100000-sample log (wall time, best of {REPEATS} "
            "alternate runs)"
        )
        print(f"  info (start-up + read)  {base:6.2f} s")
        for model, goal in GOALS.items():
            wall = best[model]
            print(f"  {model:<5} {wall:6.2f} s   (goal <= {goal:g} s; {wall / base:4.1f}x info)")
        print(f"  rdpi / pi wall time {best['rdpi'] / best['pi']:4.2f}x   (goal <= 2x)")
        _library(log)


def _library(path: Path) -> None:
    from piezoid.data import read_log
    from piezoid.hysteresis.fitting import fit_log

    log = read_log(path)
    models = ("pi", "rdpi")
    for m in models:
        fit_log(log, m)  # imports out of the timings
    best = dict.fromkeys(models, float("inf"))
    for _ in range(LIB_REPEATS):
        for m in models:
            t0 = time.perf_counter()
            fit_log(log, m)
            best[m] = min(best[m], time.perf_counter() - t0)
    print(f"  library fit_log (wall time, best of {LIB_REPEATS} alternate runs):")
    for m in models:
        print(f"    {m:<5} {1e3 * best[m]:7.1f} ms")
    print(
        f"    rdpi / pi {best['rdpi'] / best['pi']:5.1f}x (one PI solve against an RDPI "
        "search of 16+ such solves; the goal is on the command)"
    )


if __name__ == "__main__":
    main()
