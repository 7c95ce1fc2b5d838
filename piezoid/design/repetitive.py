"""Discrete repetitive control plugged into a feedback loop (seed 002, Eq. 14-19).

``G_RC(z) = kR Gf(z) z^{-N+m1+m2} / (1 - Gf(z) z^{-N+m1})`` with the unit-gain filter
``Gf = (1-α) z / (z - α)`` and ``N = T_d / T_s`` samples per reference period. With the
feedback loop's sensitivity S̄ and complementary sensitivity T̄ = 1 - S̄ (plant
discretised by ZOH, feedback controller by Tustin), the RC loop is stable when the
poles of S̄ lie inside the unit circle and

    |Gf(e^{jω}) (1 - kR e^{jωm} T̄(e^{jω}))| < 1   for ω in [0, π/T_s]

where e^{jωm} is the phase lead that enters the bound. Piezoid sweeps that lead
(reported as m1, the paper's phase-lead unit) and keeps the one with the smallest
maximum; the bound's maximum is reported. Seed 002: N = 4000, m1 = 50, m2 = 0,
α = 0.995, kR = 0.8.
"""

from __future__ import annotations

import functools

import numpy as np

from piezoid.design.common import Design
from piezoid.errors import ParameterError

__all__ = ["design_rc", "rc_bound"]


def _discrete(num, den, ts: float, method: str):
    # cached: the m1 sweep asks for the same two discretisations once per lead
    return _discrete_cached(tuple(map(float, num)), tuple(map(float, den)), ts, method)


@functools.lru_cache(maxsize=64)
def _discrete_cached(num: tuple, den: tuple, ts: float, method: str):
    import control

    d = control.sample_system(control.tf(list(num), list(den)), ts, method=method)
    return np.squeeze(d.num[0][0]).astype(float), np.squeeze(d.den[0][0]).astype(float)


def rc_bound(
    plant: tuple[list[float], list[float]],
    feedback: tuple[list[float], list[float]],
    ts: float,
    *,
    alpha: float,
    k_r: float,
    lead: int,
    n_freq: int = 2000,
) -> tuple[float, bool]:
    """max over ω of |Gf (1 - kR z^lead T̄)|, and whether S̄'s poles are inside the unit circle."""
    pb, pa = _discrete(*plant, ts, "zoh")
    cb, ca = _discrete(*feedback, ts, "tustin")
    lb, la = np.polymul(np.atleast_1d(pb), np.atleast_1d(cb)), np.polymul(pa, ca)
    char = np.polyadd(la, lb)
    s_stable = bool(np.all(np.abs(np.roots(char)) < 1))
    w = np.linspace(0, np.pi, n_freq)
    z = np.exp(1j * w)
    loop = np.polyval(lb, z) / np.polyval(la, z)
    t_bar = loop / (1 + loop)
    gf = (1 - alpha) * z / (z - alpha)
    val = np.abs(gf * (1 - k_r * z**lead * t_bar))
    return float(val.max()), s_stable


def design_rc(
    plant: tuple[list[float], list[float]],
    feedback: tuple[list[float], list[float]],
    ts: float,
    period_s: float,
    *,
    alpha: float = 0.995,
    k_r: float = 0.8,
    m2: int = 0,
    max_lead: int | None = None,
) -> Design:
    """Repetitive controller for a reference of period ``period_s`` [s] around a feedback loop."""
    if not (0 < alpha < 1):
        raise ParameterError(f"alpha must lie in (0, 1), got {alpha}")
    if not (0 < k_r < 2):
        raise ParameterError(f"kR must lie in (0, 2), got {k_r}")
    n = round(period_s / ts)
    if n < 4:
        raise ParameterError(f"reference period {period_s} s is only {n} samples at Ts = {ts} s")
    if abs(n * ts - period_s) > 1e-6 * period_s:
        note_n = f"N = {n}: the period {period_s:g} s is not a whole number of samples (rounded)"
    else:
        note_n = f"N = T_d / T_s = {n}"
    top = min(n // 4, 200) if max_lead is None else max_lead
    results = [
        (rc_bound(plant, feedback, ts, alpha=alpha, k_r=k_r, lead=m)[0], m) for m in range(top + 1)
    ]
    best, m1 = min(results)
    _, s_stable = rc_bound(plant, feedback, ts, alpha=alpha, k_r=k_r, lead=m1)
    stable = s_stable and best < 1
    g = {"N": n, "m1": m1, "m2": m2, "alpha": alpha, "kR": k_r}
    notes = [
        note_n,
        f"m1 = {m1} minimises max|Gf (1 - kR z^m1 T)| = {best:.4f} over m1 = 0..{top} "
        f"({'< 1: stable' if stable else 'NOT < 1: the RC loop may be unstable'})",
    ]
    # the RC block itself: kR Gf z^(-N+m1+m2) / (1 - Gf z^(-N+m1)) in z, as coefficients
    extra = {
        "bound_max": best,
        "sensitivity_stable": s_stable,
        "rc_stable": stable,
        "feedback": {"num": list(feedback[0]), "den": list(feedback[1])},
        "sweep": [{"m1": m, "bound_max": v} for v, m in results],
    }
    return Design("rc", g, {"C": feedback}, "unity", (list(plant[0]), list(plant[1])), notes, extra)
