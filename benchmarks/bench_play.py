"""Play-operator kernels against a per-sample numpy loop (issues 3 and 12).

100 k samples x 10 thresholds; goals: ``play`` >= 20x on a smooth input and >= 10x on
the same input with sensor noise; ``rate_play`` (segments where the bounds allow, the
blocked scan elsewhere) likewise. Baseline in the same run: ``loop_clamp``, the plain
loop, on the same bounds. Each kernel and its loop run alternately and the best of
several repeats is kept, timed as CPU time of this process: the machine may be shared,
and its other jobs disturb wall time far more than CPU time.
"""

from __future__ import annotations

import time

import numpy as np

from piezoid.hysteresis.operators import loop_clamp, play, rate_play

N, M, REPEATS = 100_000, 10, 7
#: sample period [s] and rate coefficients [s] of the rate-dependent play
DT, C3, C4 = 1 / 5000.0, 2e-4, 2e-4
CLOCK = time.process_time


def _pair(base, fast) -> tuple[float, float]:
    """Best times of the loop and the kernel, run alternately."""
    tb = tf = np.inf
    for _ in range(REPEATS):
        t0 = CLOCK()
        base()
        tb = min(tb, CLOCK() - t0)
        t0 = CLOCK()
        fast()
        tf = min(tf, CLOCK() - t0)
    return tb, tf


def main() -> None:
    t = np.arange(N) / 5000.0
    smooth = 75 + 70 * np.sin(2 * np.pi * 3 * t)
    noisy = smooth + 0.05 * np.random.default_rng(0).standard_normal(N)
    r = np.linspace(0, 70, M)
    print(
        f"bench_play: {N} samples x {M} thresholds, CPU time, best of {REPEATS} "
        "alternate repeats with the loop"
    )
    for name, x in (("smooth", smooth), ("noisy", noisy)):
        lo, hi = x[:, None] - r, x[:, None] + r
        for method in ("auto", "segments", "scan"):
            base, dt = _pair(
                lambda lo=lo, hi=hi: loop_clamp(lo, hi, np.zeros(M)),
                lambda x=x, m=method: play(x, r, method=m),
            )
            print(
                f"  {name:<6} {method:<9} {1e3 * dt:7.2f} ms   loop {1e3 * base:7.1f} ms   "
                f"speed-up {base / dt:5.1f}x"
            )
        rate = np.abs(np.diff(x, prepend=x[0])) / DT
        lo = (x - C3 * rate)[:, None] - r
        hi = (x + C4 * rate)[:, None] + r
        base, dt = _pair(
            lambda lo=lo, hi=hi: loop_clamp(lo, hi, np.zeros(M)),
            lambda x=x: rate_play(x, r, C3, C4, DT),
        )
        print(
            f"  {name:<6} rate_play {1e3 * dt:7.2f} ms   loop {1e3 * base:7.1f} ms   "
            f"speed-up {base / dt:5.1f}x"
        )
    print("  goals: auto >= 20x on smooth, >= 10x on noisy (play and rate_play)")


if __name__ == "__main__":
    main()
