"""read_log on a 1 M-row, 3-column CSV: wall time and peak memory.

Goal (issue 2): under 2 s and under 3x the bytes of the resulting arrays. Baselines in
the same run: plain ``pandas.read_csv`` of the same file (the parser read_log builds
on) and ``numpy.loadtxt``. Each measurement runs in a fresh interpreter so peak
resident memory is its own.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROWS = 1_000_000

PROBE = r"""
import json, resource, sys, time
import numpy as np, pandas as pd
import piezoid.data
path, how = sys.argv[1], sys.argv[2]
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
if how == "read_log":
    log = piezoid.data.read_log(path)
    nbytes = log.t.nbytes + log.u.nbytes + log.y.nbytes
elif how == "pandas":
    df = pd.read_csv(path, comment="#")
    nbytes = df.memory_usage(index=False).sum()
else:
    a = np.loadtxt(path, delimiter=",", skiprows=1)
    nbytes = a.nbytes
dt = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"s": dt, "peak_extra_mb": (peak - base) / 1024, "arrays_mb": nbytes / 2**20}))
"""


def _run(path: Path, how: str) -> dict[str, float]:
    out = subprocess.run(
        [sys.executable, "-c", PROBE, str(path), how], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "big.csv"
        t = np.arange(ROWS) / 5000.0
        u = 75 + 70 * np.sin(2 * np.pi * 3 * t)
        y = 0.4 * u + 0.01 * np.cos(t)
        np.savetxt(
            path, np.column_stack([t, u, y]), fmt="%.6f", delimiter=",", header="t,u,y", comments=""
        )
        print(f"bench_io: {ROWS} rows x 3 columns, {path.stat().st_size / 2**20:.1f} MiB of CSV")
        results = {how: _run(path, how) for how in ("read_log", "pandas", "loadtxt")}
    rl = results["read_log"]
    for how, r in results.items():
        print(
            f"  {how:<9} {r['s']:6.3f} s   peak +{r['peak_extra_mb']:7.1f} MiB   "
            f"arrays {r['arrays_mb']:5.1f} MiB   time vs read_log {r['s'] / rl['s']:5.2f}x"
        )
    ratio = rl["peak_extra_mb"] / rl["arrays_mb"]
    print(f"  read_log: {rl['s']:.3f} s (goal < 2 s), peak memory {ratio:.2f}x arrays (goal < 3x)")


if __name__ == "__main__":
    main()
