"""Play-operator kernel against a per-sample numpy loop (issue 3).

100 k samples x 10 thresholds; goal >= 20x on a smooth input and >= 3x on the same
input with sensor noise. Baseline in the same run: ``loop_clamp``, the plain loop.
"""

from __future__ import annotations

import time

import numpy as np

from piezoid.hysteresis.operators import loop_clamp, play

N, M, REPEATS = 100_000, 10, 5


def _best(f) -> float:
    best = np.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    t = np.arange(N) / 5000.0
    smooth = 75 + 70 * np.sin(2 * np.pi * 3 * t)
    noisy = smooth + 0.05 * np.random.default_rng(0).standard_normal(N)
    r = np.linspace(0, 70, M)
    print(f"bench_play: {N} samples x {M} thresholds, best of {REPEATS}")
    for name, x in (("smooth", smooth), ("noisy", noisy)):
        base = _best(lambda x=x: loop_clamp(x[:, None] - r, x[:, None] + r, np.zeros(M)))
        for method in ("auto", "segments", "scan"):
            dt = _best(lambda x=x, m=method: play(x, r, method=m))
            print(
                f"  {name:<6} {method:<8} {1e3 * dt:8.2f} ms   loop {1e3 * base:7.1f} ms   "
                f"speed-up {base / dt:5.1f}x"
            )
    print("  goals: auto >= 20x on smooth, >= 3x on noisy")


if __name__ == "__main__":
    main()
