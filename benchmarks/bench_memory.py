"""Peak memory and time of the hysteresis fits on a 1.2 M-row log (issue 12).

Goals: ``fit-hysteresis --model mpi``, ``--model rdpi`` and ``compare-hysteresis``
(pi, mpi, rdpi; the TDNN is left out, its 1000 epochs on a million rows are a different
benchmark) peak at <= 1 GiB resident, and take time linear in the log length (the
ratio of the 1.2 M to the 0.3 M wall time should be about 4).

Baseline in the same run: ``piezoid info`` on the same log (start-up plus reading the
CSV into memory). Peak memory is the process's maximum resident set size (ru_maxrss).
The log is synthetic: a multi-tone drive 0-150 V at 5 kHz through a rate-dependent
loop with sensor noise; its numbers only need to look like a stage's.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

SIZES = (300_000, 1_200_000)
GIB = 1024**3

PROBE = """
import json, resource, sys, time
from piezoid.cli.main import cli
t0 = time.perf_counter()
cli.main(sys.argv[1:], prog_name="piezoid", standalone_mode=False)
wall = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"wall": wall, "peak": peak}), file=sys.stderr)
"""


def _log(path: Path, n: int) -> None:
    fs = 5000.0
    t = np.arange(n) / fs
    env = 0.55 + 0.45 * np.sin(2 * np.pi * 0.05 * t)
    tones = np.sin(2 * np.pi * 2 * t) + 0.4 * np.sin(2 * np.pi * 17 * t + 1.0)
    u = np.clip(75 + 52 * env * tones, 0, 150)
    # a loop whose width grows with the rate, plus a mild cubic: RDPI-like, not RDPI
    rate = np.gradient(u, 1 / fs)
    lag = np.convolve(u, np.ones(40) / 40, mode="same")
    y = 0.55 * u + 2e-6 * u**3 + 0.12 * (u - lag) + 2e-4 * rate
    y = y + 0.015 * np.random.default_rng(0).standard_normal(n)
    np.savetxt(path, np.column_stack([t, u, y]), fmt="%.6f", delimiter=",", header="t,u,y",
               comments="")  # fmt: skip


def _run(args: list[str]) -> dict[str, float]:
    r = subprocess.run(
        [sys.executable, "-c", PROBE, *args], capture_output=True, text=True, check=True
    )
    return json.loads(r.stderr.strip().splitlines()[-1])


def main() -> None:
    # optional: the commands to run (mpi, rdpi, compare), e.g. ``bench_memory.py mpi``
    only = set(sys.argv[1:])
    with tempfile.TemporaryDirectory() as d:
        res: dict[str, dict[int, dict[str, float]]] = {}
        for n in SIZES:
            log = Path(d) / f"log_{n}.csv"
            _log(log, n)
            cmds = {
                "info": ["info", str(log)],
                "mpi": ["fit-hysteresis", str(log), "--model", "mpi", "-o", f"{d}/m{n}.json"],
                "rdpi": ["fit-hysteresis", str(log), "--model", "rdpi", "-o", f"{d}/r{n}.json"],
                "compare": ["compare-hysteresis", str(log), "--models", "pi,mpi,rdpi", "--json"],
            }
            for name, args in cmds.items():
                if only and name not in only and name != "info":
                    continue
                res.setdefault(name, {})[n] = _run(args)
                m = res[name][n]
                print(f"  ({name} at {n} rows: {m['peak'] / GIB:.2f} GiB, {m['wall']:.1f} s)",
                      flush=True)  # fmt: skip
        small, big = SIZES
        print(f"bench_memory: peak resident memory and wall time, {small} and {big} rows")
        base = res["info"][big]
        print(
            f"  info (read the log)   {base['peak'] / GIB:5.2f} GiB  {base['wall']:6.1f} s"
            f"   (baseline)"
        )
        for name in ("mpi", "rdpi", "compare"):
            if name not in res:
                continue
            a, b = res[name][small], res[name][big]
            print(
                f"  {name:<20}  {b['peak'] / GIB:5.2f} GiB  {b['wall']:6.1f} s   "
                f"({b['peak'] / base['peak']:4.1f}x info's memory; time {big // small}x "
                f"the rows: {b['wall'] / a['wall']:4.1f}x)"
            )
        print("  goals: peak <= 1 GiB; time ratio about 4 (linear in length)")


if __name__ == "__main__":
    main()
