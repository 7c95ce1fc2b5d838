"""``piezoid fit-hysteresis`` wall time on a 100 k-sample log (issue 3).

Goals: PI <= 1 s, MPI <= 3 s, RDPI <= 10 s, and RDPI at most 2x PI (issue 12). The
log is a 20 s multi-rate burst log from the virtual stage at 5 kHz. Baseline in the
same run: ``piezoid info`` on the same log (start-up plus reading the CSV), so the
fit's own share is visible.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPEATS = 3


def _cli() -> list[str]:
    exe = shutil.which("piezoid")
    return [exe] if exe else [sys.executable, "-m", "piezoid"]


def _wall(args: list[str], repeats: int = 1) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(_cli() + args, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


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
        base = _wall(["info", str(log)], REPEATS)
        print(f"bench_fit: fit-hysteresis on a 100000-sample log (wall time, best of {REPEATS})")
        print(f"  info (start-up + read)  {base:6.2f} s")
        walls = {}
        for model, goal in (("pi", 1.0), ("mpi", 3.0), ("rdpi", 10.0)):
            wall = _wall(
                ["fit-hysteresis", str(log), "--model", model, "-o", str(Path(d) / f"{model}.json")]
            )
            walls[model] = wall
            print(f"  {model:<5} {wall:6.2f} s   (goal <= {goal:g} s; {wall / base:4.1f}x info)")
        print(f"  rdpi / pi wall time {walls['rdpi'] / walls['pi']:4.2f}x   (goal <= 2x)")


if __name__ == "__main__":
    main()
