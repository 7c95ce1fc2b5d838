"""Bounded least squares on a tall, narrow system (issue 12).

A 200 k x 14 system with non-negativity on 10 of the unknowns, as a PI or RDPI fit
builds. ``bounded_lstsq`` factorises ``[A | b]`` once in ``mode="r"`` (no Q), in
cache-sized row blocks, with one BLAS thread. Baseline in the same run: the previous
solver's reduction, a thin QR of ``A`` that forms Q and then ``Qᵀb``, with the BLAS
threads left as they are.
"""

from __future__ import annotations

import time

import numpy as np

from piezoid.hysteresis._lsq import bounded_lstsq

N, P, REPEATS = 200_000, 14, 5


def _best(f) -> float:
    best = np.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    rng = np.random.default_rng(0)
    a = rng.standard_normal((N, P))
    b = a @ rng.uniform(-1, 1, P) + 0.1 * rng.standard_normal(N)
    lb = np.concatenate([np.zeros(10), np.full(P - 10, -np.inf)])
    ub = np.full(P, np.inf)

    def old() -> None:
        q, _ = np.linalg.qr(a, mode="reduced")
        q.T @ b

    base = _best(old)
    new = _best(lambda: bounded_lstsq(a, b, lb, ub))
    print(f"bench_lsq: {N} x {P} bounded least squares, best of {REPEATS}")
    print(f"  thin QR with Q (old reduction only)  {1e3 * base:8.1f} ms")
    print(f"  bounded_lstsq (whole solve)          {1e3 * new:8.1f} ms   {base / new:4.1f}x faster")


if __name__ == "__main__":
    main()
