"""``piezoid batch`` on the sample fleet (datasets/fleet, eight units), --jobs 1 and 2 (issue 28).

Goal: wall time with --jobs 2 at most 0.6 x --jobs 1 on the 2-core machine when it is
quiet. Both runs design pavpf and pid (``--controllers pavpf,pid``; pass ``--all`` for
every method) into fresh output folders and databases; the two results are compared
file by file (they must be the same bytes). CPU time of the children is printed too.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run(cli: list[str], args: list[str]) -> tuple[float, float]:
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [*cli, *args],
        check=True,
        capture_output=True,
        text=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    wall = time.perf_counter() - t0
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, c1.ru_utime - c0.ru_utime + c1.ru_stime - c0.ru_stime


def main() -> None:
    exe = shutil.which("piezoid")
    cli = [exe] if exe else [sys.executable, "-m", "piezoid"]
    units = sorted(str(p) for p in (REPO / "datasets/fleet").glob("unit-*") if p.is_dir())
    opts = [] if "--all" in sys.argv else ["--controllers", "pavpf,pid"]
    with tempfile.TemporaryDirectory() as d:
        w1, c1 = run(cli, ["batch", *units, "-o", f"{d}/j1", "--jobs", "1", *opts])
        w2, c2 = run(cli, ["batch", *units, "-o", f"{d}/j2", "--jobs", "2", *opts])
        same = all(
            (Path(d, "j1", Path(u).name, f.name).read_bytes() == f.read_bytes())
            for u in units
            for f in Path(d, "j2", Path(u).name).iterdir()
        )
    print(
        f"bench_batch: piezoid batch on {len(units)} units of datasets/fleet "
        f"({' '.join(opts) or 'every controller'})"
    )
    print(f"  --jobs 1: {w1:7.1f} s wall, {c1:7.1f} s CPU")
    print(f"  --jobs 2: {w2:7.1f} s wall, {c2:7.1f} s CPU")
    print(f"  ratio jobs2 / jobs1: {w2 / w1:.2f} (goal <= 0.6 on a quiet 2-core machine)")
    print(f"  outputs of the two runs byte-identical: {same}")


if __name__ == "__main__":
    main()
