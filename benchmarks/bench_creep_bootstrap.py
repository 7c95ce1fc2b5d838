"""Creep and bootstrap cost against a plain fit, in the same run (issue 14).

Goals: ``--creep auto`` at most 1.5x the fit time without it (PI, modified PI, RDPI), and
``--bootstrap 200`` on a 20 k-sample PI fit at most 20x one fit (the factorisation is
computed once and reused by every replicate). The log is the sample stage's 20 000-sample
two-tone identification log. Times are library calls (no start-up, no CSV), CPU time of
this process, best of several repeats run alternately, so the ratios compare the
numerical work only. BLAS runs on one thread here (set before numpy is imported) so its
threads do not fight a shared machine's other jobs.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import time
from pathlib import Path

REPEATS = 9
LOG = Path(__file__).resolve().parents[1] / "datasets" / "stack-a" / "ident_two_tone.csv"


#: The clock: CPU time of this process (``process_time``), which the other jobs on a shared
#: machine disturb far less than wall time; run with one BLAS thread for the same reason.
CLOCK = time.process_time


def _best(fn, repeats: int = REPEATS) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = CLOCK()
        fn()
        best = min(best, CLOCK() - t0)
    return best


def _pair(fa, fb, repeats: int) -> tuple[float, float]:
    """Best times of two functions run alternately (a shared machine's load hits both)."""
    a = b = float("inf")
    for _ in range(repeats):
        a = min(a, _best(fa, 1))
        b = min(b, _best(fb, 1))
    return a, b


def main() -> None:
    from piezoid.data import read_log
    from piezoid.hysteresis.bootstrap import bootstrap_pi
    from piezoid.hysteresis.fitting import fit_log
    from piezoid.hysteresis.pi import fit_pi

    log = read_log(LOG)
    fit_log(log, "pi", creep="auto")  # imports and caches out of the timings
    print(
        f"bench_creep_bootstrap: {log.source}, {log.n} samples "
        "(CPU time, best of alternate repeats; the machine may be shared)"
    )
    for model, repeats in (("pi", 20), ("mpi", REPEATS), ("rdpi", REPEATS)):
        plain, crept = _pair(
            lambda m=model: fit_log(log, m, creep="none"),
            lambda m=model: fit_log(log, m, creep="auto"),
            repeats,
        )
        print(
            f"  {model:<5} fit {plain * 1e3:8.1f} ms, --creep auto {crept * 1e3:8.1f} ms: "
            f"{crept / plain:4.2f}x (goal <= 1.5x)"
        )
    model = fit_pi(log.u, log.y).model
    one, boot = _pair(
        lambda: fit_pi(log.u, log.y),
        lambda: bootstrap_pi(log.u, log.y, model, log.dt, 200, seed=0),
        10,
    )
    print(
        f"  pi    one fit {one * 1e3:8.1f} ms, --bootstrap 200 {boot * 1e3:8.1f} ms: "
        f"{boot / one:5.1f}x (goal <= 20x)"
    )


if __name__ == "__main__":
    main()
