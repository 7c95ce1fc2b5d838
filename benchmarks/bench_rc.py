"""Repetitive-control design: discretisations and wall time of the lead sweep (issue 13).

``design_rc`` sweeps the phase lead m1 over 0..200 against the stability bound. The
plant and the feedback controller are discretised once for the whole sweep; the same-run
baseline evaluates the bound lead by lead with ``rc_bound`` (two discretisations each,
as the sweep did before). Goal: 2 conversions, and the sweep well under the baseline.
"""

from __future__ import annotations

import time

import control

from piezoid.design import repetitive
from piezoid.design.pid import pid_block
from piezoid.design.repetitive import design_rc, rc_bound

TS = 2e-4
PLANT = ([682.2, 2.43e5, 1.785e9], [1.0, 1371.0, 1.722e6, 2.225e9])
PID = pid_block(0.05, 300.0, 1e-5, 1e-4)


def _counted(fn):
    calls = {"n": 0}
    orig = control.sample_system

    def wrapped(*a, **k):
        calls["n"] += 1
        return orig(*a, **k)

    control.sample_system = wrapped
    try:
        t0 = time.perf_counter()
        fn()
        return calls["n"], time.perf_counter() - t0
    finally:
        control.sample_system = orig


def _lead_by_lead() -> None:
    for m in range(201):
        repetitive._discrete_cached.cache_clear()  # as before the sweep shared one
        rc_bound(PLANT, PID, TS, alpha=0.995, k_r=0.5, lead=m, q_order=4)


def main() -> None:
    repetitive._discrete_cached.cache_clear()
    n_new, t_new = _counted(lambda: design_rc(PLANT, PID, TS, 0.2))
    n_old, t_old = _counted(_lead_by_lead)
    print("bench_rc: repetitive-control lead sweep (m1 = 0..200)")
    print(f"  design_rc           {n_new:4d} discretisations  {t_new:.3f} s")
    print(f"  lead by lead (old)  {n_old:4d} discretisations  {t_old:.3f} s")
    print(f"  speed-up {t_old / t_new:.0f}x (goal: 2 discretisations)")


if __name__ == "__main__":
    main()
