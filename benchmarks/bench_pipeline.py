"""``piezoid pipeline datasets/stack-a`` wall time with its per-stage table (issue 7).

Goal: under 60 s on the 2-core machine. Baseline in the same run: ``piezoid info`` on
the identification log (start-up plus one CSV read).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    exe = shutil.which("piezoid")
    cli = [exe] if exe else [sys.executable, "-m", "piezoid"]
    t0 = time.perf_counter()
    subprocess.run(
        [*cli, "info", str(REPO / "datasets/stack-a/ident_multirate.csv")],
        check=True,
        capture_output=True,
    )
    base = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        r = subprocess.run(
            [*cli, "pipeline", str(REPO / "datasets/stack-a"), "-o", d],
            check=True,
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - t0
    print("bench_pipeline: piezoid pipeline datasets/stack-a")
    for line in r.stdout.splitlines()[1:-1]:
        print("  " + line.strip())
    print(
        f"  wall time {wall:.2f} s (goal < 60 s); piezoid info on one log {base:.2f} s "
        f"({wall / base:.0f}x)"
    )


if __name__ == "__main__":
    main()
