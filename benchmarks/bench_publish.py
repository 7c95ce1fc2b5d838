"""Cost of publishing a command's outputs as one set (issue 23), against the pipeline.

Runs ``piezoid pipeline datasets/stack-a`` once, then writes its output files again
(a) one by one with the plain atomic write (temporary file + rename) and (b) as one
output set (staging folder, build id, journal, moves, manifest), in the same run, and
prints both times and their share of the pipeline's wall time. Goal: the set adds less
than 10 % to the pipeline.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ROUNDS = 20


def main() -> None:
    from piezoid.artifacts import write_atomic
    from piezoid.publish import output_set

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "out"
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "piezoid", "pipeline", str(REPO / "datasets/stack-a"),
             "-o", str(out)],
            check=True, capture_output=True, env=env,
        )  # fmt: skip
        wall = time.perf_counter() - t0
        files = {p.name: p.read_bytes() for p in out.iterdir() if not p.name.startswith(".")}
        size = sum(len(b) for b in files.values())
        plain_dir, set_dir = Path(d) / "plain", Path(d) / "set"
        plain_dir.mkdir()
        set_dir.mkdir()

        def plain() -> None:
            for name, data in files.items():
                write_atomic(plain_dir / name, data)

        def as_set() -> None:
            with output_set([set_dir / n for n in files]):
                for name, data in files.items():
                    write_atomic(set_dir / name, data)

        timings = {}
        for label, fn in (("plain", plain), ("set", as_set)):
            best = float("inf")
            for _ in range(ROUNDS):
                t = time.perf_counter()
                fn()
                best = min(best, time.perf_counter() - t)
            timings[label] = best
        shutil.rmtree(plain_dir)
    extra = timings["set"] - timings["plain"]
    print(f"bench_publish: {len(files)} pipeline outputs, {size / 1e6:.2f} MB")
    print(f"  pipeline datasets/stack-a wall time       {wall:8.2f} s")
    print(f"  written one by one (tmp + rename), best   {timings['plain'] * 1e3:8.1f} ms")
    print(f"  published as one set, best of {ROUNDS}          {timings['set'] * 1e3:8.1f} ms")
    print(
        f"  the set costs {extra * 1e3:.1f} ms more: {100 * extra / wall:.3f} % of the pipeline "
        "(goal < 10 %)"
    )


if __name__ == "__main__":
    main()
