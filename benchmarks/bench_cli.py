"""Start-up cost: ``piezoid --help`` wall time and what it imports.

Goal (issue 2): under 0.3 s, loading none of matplotlib, pandas, scipy.optimize or
control. Baseline in the same run: a bare ``python -c pass`` and ``import numpy``.
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import time

REPEATS = 7


def _time(cmd: list[str]) -> float:
    runs = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def main() -> None:
    exe = shutil.which("piezoid")
    help_cmd = [exe, "--help"] if exe else [sys.executable, "-m", "piezoid", "--help"]
    bare = _time([sys.executable, "-c", "pass"])
    numpy = _time([sys.executable, "-c", "import numpy"])
    helpt = _time(help_cmd)
    print(f"bench_cli: median of {REPEATS} runs")
    print(f"  python -c pass     {bare:6.3f} s")
    print(f"  import numpy       {numpy:6.3f} s")
    print(f"  piezoid --help     {helpt:6.3f} s   ({helpt / bare:4.1f}x bare python; goal < 0.3 s)")
    probe = (
        "import sys; from piezoid.cli.main import cli\n"
        "try:\n    cli(['--help'])\nexcept SystemExit:\n    pass\n"
        "mods = ('matplotlib', 'pandas', 'scipy.optimize', 'control')\n"
        "heavy = [m for m in mods if m in sys.modules]\n"
        "print('heavy modules loaded:', heavy or 'none', file=sys.stderr)"
    )
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    print("  " + r.stderr.strip())


if __name__ == "__main__":
    main()
