"""Closed-loop simulation per sample: compiled kernels against the Python loop (issue 24).

The loop of ``validate`` on the virtual stage stack-a (Bouc-Wen, creep, G11) with a
PI-inverse feedforward, for three laws: PID (back-calculation), PAVPF (two difference
equations) and backstepping with its disturbance observer. Baseline in the same run:
the same ``simulate_loop`` with ``PIEZOID_JIT=0`` (the plain-Python path, which is the
loop as it was before the kernels). Goal: >= 100x per sample, warm.

- warm: best of several repeats, CPU time of this process (the machine may be shared);
  the compiled loop on 200 k samples, the Python loop on 10 k;
- cold: a fresh process with an empty numba cache (``NUMBA_CACHE_DIR``): the first call,
  compile included, and the same again in a second process that loads the cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

TS = 2e-4
CLOCK = time.process_time
REPEATS = 3
PLANT = ([682.2, 2.43e5, 1.785e9], [1.0, 1371.0, 1.722e6, 2.225e9])
SECOND = {"delta": 1.34e6, "two_xi_omega": 39.0, "omega_m2": 1.67e6}
PID = {"kp": 0.035, "ki": 645.0, "kd": 5.8e-4, "kb": 1056.0, "tau_f": 4e-4}
LAWS = {
    "pid": {"method": "pid", "gains": PID},
    "pavpf": {
        "method": "pavpf",
        "gains": {},
        "continuous": {"Cd": 0, "Ct": 0},
        "discrete": {
            "blocks": {
                "Cd": {"b": [-0.2, 0.05, 0.12], "a": [1.0, -1.6, 0.68]},
                "Ct": {"b": [3e-2, 3e-2], "a": [1.0, -1.0]},
            }
        },
    },
    "backstepping+observer": {
        "method": "backstepping",
        "gains": {"k1": 800.0, "k2": 3000.0, "ki": 1e5, "beta": 500.0, "omega_o": 600.0},
        "extra": {"second_order": SECOND, "full_plant": {"num": PLANT[0], "den": PLANT[1]}},
    },
}

COLD = """
import time
t0 = time.perf_counter()
import numpy as np
from piezoid.hysteresis.pi import PIModel
from piezoid.stage import builtin_stage
from piezoid.validate.loop import simulate_loop
ff = PIModel(np.linspace(0, 60, 8), np.full(8, 0.2), np.zeros(8))
r = np.full(2000, 40.0)
t1 = time.perf_counter()
simulate_loop(r, 2e-4, ([1.0], [1e-3, 1.0]), feedforward=ff, stage=builtin_stage("stack-a"),
              controller={"method": "pid", "gains": %r})
t2 = time.perf_counter()
print(t2 - t1, t2 - t0)
"""


def _reference(n: int) -> np.ndarray:
    t = np.arange(n) * TS
    return 40 + 25 * (1 - np.abs(2 * ((5 * t) % 1) - 1))


class _KernelClock:
    """CPU time spent inside the compiled loop itself (piezoid.kernels.simulate_loop)."""

    def __init__(self) -> None:
        from piezoid import _jit

        self.mod = _jit.kernels()
        self.inner = self.mod.simulate_loop
        self.best = np.inf

    def __call__(self, *args):
        t0 = CLOCK()
        out = self.inner(*args)
        self.best = min(self.best, CLOCK() - t0)
        return out


def _per_sample(jit: str, doc: dict, n: int) -> float:
    from piezoid.hysteresis.pi import PIModel
    from piezoid.stage import builtin_stage
    from piezoid.validate.loop import simulate_loop

    os.environ["PIEZOID_JIT"] = jit
    ff = PIModel(np.linspace(0, 60, 8), np.full(8, 0.2), np.zeros(8))
    r = _reference(n)
    best = np.inf
    for _ in range(REPEATS):
        t0 = CLOCK()
        res = simulate_loop(
            r, TS, PLANT, feedforward=ff, controller=doc, stage=builtin_stage("stack-a"),
            noise_rms=0.015,
        )  # fmt: skip
        best = min(best, CLOCK() - t0)
        assert res.bounded
    return best / n


def _cold() -> tuple[float, float, float, float]:
    env = {**os.environ, "PIEZOID_JIT": "1"}
    with tempfile.TemporaryDirectory() as d:
        env["NUMBA_CACHE_DIR"] = d
        out = []
        for _ in range(2):
            r = subprocess.run(
                [sys.executable, "-c", COLD % PID], env=env, capture_output=True, text=True,
                check=True,
            )  # fmt: skip
            out += [float(v) for v in r.stdout.split()]
    return out[0], out[1], out[2], out[3]


def main() -> None:
    load = os.getloadavg()[0]
    print(f"bench_loop: closed loop on the stage stack-a, per sample (load {load:.1f})")
    first, proc, first_w, proc_w = _cold()
    print(
        f"  cold (empty numba cache): first call {first:.2f} s, whole process {proc:.2f} s; "
        f"warm cache: first call {first_w:.2f} s, process {proc_w:.2f} s"
    )
    _per_sample("1", LAWS["pid"], 1000)  # this process: load the compiled loop once
    clock = _KernelClock()
    clock.mod.simulate_loop = clock
    print("  simulate_loop per sample (in the kernel alone: the loop, without the set-up)")
    for name, doc in LAWS.items():
        clock.best = np.inf
        fast = _per_sample("1", doc, 200_000)
        inner = clock.best / 200_000
        slow = _per_sample("0", doc, 10_000)
        print(
            f"  {name:<22} compiled {1e6 * fast:6.3f} ({1e6 * inner:6.3f}) us   python "
            f"{1e6 * slow:6.2f} us   {slow / fast:5.0f}x ({slow / inner:4.0f}x) (goal >= 100x)"
        )
    clock.mod.simulate_loop = clock.inner


if __name__ == "__main__":
    main()
