"""``piezoid pipeline datasets/stack-a``, ``design-controller --method all`` and ``validate``
with 8 controllers: wall and CPU time against a baseline in the same run (issues 7, 24).

Baseline: the same commands with ``PIEZOID_JIT=0`` (the plain-Python loops, as before the
compiled kernels), or, with ``--baseline-src DIR``, another checkout of piezoid run by
this interpreter (``PYTHONPATH=DIR``; e.g. the commit before issue 24, which also lacks
its design caches). The compiled path is timed cold (an empty numba cache, so its
compile time is counted) and warm (the cache from the cold run). CPU time is the
children's user + system time; the machine may be shared, and its other jobs disturb
wall time far more than CPU time, so the load average is printed too. Goals (issue 24,
warm): pipeline <= 0.2x the baseline and <= 8 s wall when the machine is quiet (load
below 0.5); design-controller --method all <= 0.2x; validate <= 0.2x.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
METHODS = ("pavpf", "pvpf", "pid", "smc", "backstepping", "rc", "fhan", "multirate")


def _run(cmd: list[str], env: dict[str, str]) -> tuple[float, float, str]:
    """Wall and CPU time [s] of one command, and its stdout.

    Run from the temporary directory: ``python -m piezoid`` puts the working directory
    first on sys.path, which would shadow a ``--baseline-src`` checkout.
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    cwd = env["PIEZOID_BENCH_CWD"]
    r = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env, cwd=cwd)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, r.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-src", help="a piezoid checkout to run as the baseline")
    args = ap.parse_args()
    exe = shutil.which("piezoid")
    cli = [exe] if exe else [sys.executable, "-m", "piezoid"]
    base_env = {**os.environ, "PIEZOID_JIT": "0"}
    base_cli = cli
    if args.baseline_src:
        base_env = {**os.environ, "PYTHONPATH": str(Path(args.baseline_src).resolve())}
        base_cli = [sys.executable, "-m", "piezoid"]
    with tempfile.TemporaryDirectory() as d:
        cache = os.path.join(d, "numba-cache")
        fast_env = {**os.environ, "PIEZOID_JIT": "1", "NUMBA_CACHE_DIR": cache}
        for env in (fast_env, base_env):
            env["PIEZOID_BENCH_CWD"] = d
        out = os.path.join(d, "out")
        data = str(REPO / "datasets/stack-a")
        pipe = ["pipeline", data, "-o", out, "--overwrite"]
        plant = os.path.join(out, "plant.json")
        design = ["design-controller", plant, "--method", "all", "-o", f"{d}/c/ctl.json"]
        validate = ["validate", "--plant", plant, "--stage", "stack-a", "-o", f"{d}/v.html"]
        validate += ["--overwrite"]
        for m in METHODS:
            validate += ["--controller", os.path.join(out, f"controller.{m}.json")]
        for h in ("hysteresis.json", "hysteresis.inverse.json"):
            validate += ["--hysteresis", os.path.join(out, h)]
        rows = []
        load0 = os.getloadavg()[0]
        cold = _run([*cli, *pipe], fast_env)
        rows.append(("pipeline", "compiled, cold cache", cold))
        base = _run([*base_cli, *pipe], base_env)
        warm = _run([*cli, *pipe], fast_env)
        rows += [("pipeline", "baseline", base), ("pipeline", "compiled, warm", warm)]
        table = warm[2]
        os.makedirs(f"{d}/c", exist_ok=True)
        design += ["--overwrite"]
        rows.append(("design-controller all", "baseline", _run([*base_cli, *design], base_env)))
        rows.append(("design-controller all", "compiled, warm", _run([*cli, *design], fast_env)))
        rows.append(("validate, 8 controllers", "baseline", _run([*base_cli, *validate], base_env)))
        rows.append(
            ("validate, 8 controllers", "compiled, warm", _run([*cli, *validate], fast_env))
        )
        load1 = os.getloadavg()[0]
    which = f"PYTHONPATH={args.baseline_src}" if args.baseline_src else "PIEZOID_JIT=0"
    print(f"bench_pipeline: baseline {which}; load average {load0:.1f} -> {load1:.1f}")
    print("  per-stage table of the warm pipeline:")
    for line in table.splitlines()[1:-1]:
        print("    " + line.strip())
    baseline = {name: t for name, kind, t in rows if kind == "baseline"}
    for name, kind, (wall, cpu, _) in rows:
        b = baseline[name]
        print(
            f"  {name:<24} {kind:<21} wall {wall:6.2f} s  CPU {cpu:6.2f} s   "
            f"vs baseline: wall {wall / b[0]:4.2f}x  CPU {cpu / b[1]:4.2f}x"
        )
    print("  goals (warm): <= 0.2x the baseline; pipeline <= 8 s wall when quiet (load < 0.5)")


if __name__ == "__main__":
    main()
