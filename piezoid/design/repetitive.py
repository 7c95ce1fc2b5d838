"""Discrete repetitive control plugged into a feedback loop (Li et al. 2019, Eq. 14-19).

Li et al. 2019 writes ``G_RC(z) = kR Gf(z) z^{-N+m1+m2} / (1 - Gf(z) z^{-N+m1})`` with the
unit-gain filter ``Gf = (1-α) z / (z - α)`` and ``N = T_d / T_s`` samples per reference
period. Piezoid keeps the internal model's period exactly N and puts the phase lead in
the numerator only (the usual plug-in form):

    G_RC(z) = kR Q(z) z^{-N+m1} / (1 - Q(z) z^{-N})

its output added to the feedback loop's reference. With the feedback loop's sensitivity
S̄ and complementary sensitivity T̄ = 1 - S̄ (plant discretised by ZOH, feedback
controller by Tustin), the RC loop is stable when the poles of S̄ lie inside the unit
circle and

    |Q(e^{jω}) (1 - kR e^{jωm1} T̄(e^{jω}))| < 1   for ω in [0, π/T_s].

Q is by default the zero-phase low-pass ``((z^-1 + 2 + z)/4)^p`` (p = 4; its look-ahead
comes from the memory, one period back), or the paper's Gf. Piezoid sweeps m1 and keeps
the one with the smallest maximum; the bound's maximum is reported. Li et al. 2019: N = 4000,
m1 = 50, m2 = 0, α = 0.995, kR = 0.8.
"""

from __future__ import annotations

import functools

import numpy as np

from piezoid.checks import check_rc_period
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


def _loop_response(
    plant: tuple[list[float], list[float]],
    feedback: tuple[list[float], list[float]],
    ts: float,
    n_freq: int,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """z on the upper unit circle, T̄(z) there, and whether S̄'s poles are inside it.

    The plant (ZOH) and the feedback controller (Tustin) are discretised once here.
    """
    pb, pa = _discrete(*plant, ts, "zoh")
    cb, ca = _discrete(*feedback, ts, "tustin")
    lb, la = np.polymul(np.atleast_1d(pb), np.atleast_1d(cb)), np.polymul(pa, ca)
    char = np.polyadd(la, lb)
    s_stable = bool(np.all(np.abs(np.roots(char)) < 1))
    z = np.exp(1j * np.linspace(0, np.pi, n_freq))
    # T = L / (1 + L) = lb / (la + lb): finite at z = 1, where the integrator makes la zero
    return z, np.polyval(lb, z) / np.polyval(char, z), s_stable


def _q_response(z: np.ndarray, alpha: float, q_order: int) -> np.ndarray:
    """Frequency response of the RC filter: ``((z^-1 + 2 + z)/4)^p`` (zero phase) or Gf."""
    if q_order > 0:
        return ((2 + 2 * np.cos(np.angle(z))) / 4) ** q_order
    return (1 - alpha) * z / (z - alpha)


def _bound(
    z: np.ndarray, t_bar: np.ndarray, alpha: float, k_r: float, leads, q_order: int = 0
) -> np.ndarray:
    """max over ω of |Q (1 - kR z^lead T̄)| for each lead (vectorised over leads)."""
    gf = _q_response(z, alpha, q_order)
    m = np.asarray(leads, dtype=float)[:, None]
    return np.abs(gf * (1 - k_r * z**m * t_bar)).max(axis=1)


def rc_bound(
    plant: tuple[list[float], list[float]],
    feedback: tuple[list[float], list[float]],
    ts: float,
    *,
    alpha: float,
    k_r: float,
    lead: int,
    n_freq: int = 2000,
    q_order: int = 0,
) -> tuple[float, bool]:
    """max over ω of |Q (1 - kR z^lead T̄)|, and whether S̄'s poles are inside the unit circle.

    Q is Gf (``q_order`` = 0) or the zero-phase low-pass of order ``q_order``.
    """
    z, t_bar, s_stable = _loop_response(plant, feedback, ts, n_freq)
    return float(_bound(z, t_bar, alpha, k_r, [lead], q_order)[0]), s_stable


def design_rc(
    plant: tuple[list[float], list[float]],
    feedback: tuple[list[float], list[float]],
    ts: float,
    period_s: float,
    *,
    alpha: float = 0.995,
    k_r: float = 0.5,
    m2: int = 0,
    max_lead: int | None = None,
    q_order: int = 4,
) -> Design:
    """Repetitive controller for a reference of period ``period_s`` [s] around a feedback loop.

    Parameters
    ----------
    plant, feedback : (num, den)
        Full plant (V -> µm) and the feedback controller it is plugged into.
    ts : float
        Sample period [s].
    period_s : float
        Reference period [s]; N = period / ts (the validation sets N per reference).
    alpha : float
        Pole of the paper's filter Gf, used when ``q_order`` = 0 (Li et al. 2019: 0.995).
    k_r : float
        Learning gain kR.
    m2 : int
        Reported only (0).
    max_lead : int, optional
        Largest lead swept (default min(N/4, 200)).
    q_order : int
        Order p of the zero-phase low-pass ``((z^-1 + 2 + z)/4)^p`` used as the filter
        (default 4); 0 selects the paper's first-order Gf, whose cutoff
        (1 - alpha) / (2 pi Ts), 4 Hz at 5 kHz with alpha = 0.995, is too low to learn the
        harmonics of a 5 Hz triangle.
    """
    if not (0 < alpha < 1):
        raise ParameterError(f"alpha must lie in (0, 1), got {alpha}")
    if not (0 < k_r < 2):
        raise ParameterError(f"kR must lie in (0, 2), got {k_r}")
    n = check_rc_period(period_s, ts, "reference period")
    if n < 4:
        raise ParameterError(f"reference period {period_s} s is only {n} samples at Ts = {ts} s")
    if abs(n * ts - period_s) > 1e-6 * period_s:
        note_n = f"N = {n}: the period {period_s:g} s is not a whole number of samples (rounded)"
    else:
        note_n = f"N = T_d / T_s = {n}"
    top = min(n // 4, 200) if max_lead is None else max_lead
    # one discretisation of plant and controller for the whole sweep of leads
    z, t_bar, s_stable = _loop_response(plant, feedback, ts, 2000)
    values = _bound(z, t_bar, alpha, k_r, range(top + 1), q_order)
    results = [(float(v), m) for m, v in enumerate(values)]
    best, m1 = min(results)
    stable = s_stable and best < 1
    g = {"N": n, "m1": m1, "m2": m2, "alpha": alpha, "kR": k_r, "q_order": q_order}
    notes = [
        note_n,
        ("Q = ((z^-1 + 2 + z)/4)^" + str(q_order) + " (zero phase)" if q_order else "Q = Gf")
        + f"; m1 = {m1} minimises max|Q (1 - kR z^m1 T)| = {best:.4f} over m1 = 0..{top} "
        f"({'< 1: stable' if stable else 'NOT < 1: the RC loop may be unstable'})",
    ]
    extra = {
        "bound_max": best,
        "sensitivity_stable": s_stable,
        "rc_stable": stable,
        "feedback": {"num": list(feedback[0]), "den": list(feedback[1])},
        "sweep": [{"m1": m, "bound_max": v} for v, m in results],
    }
    return Design("rc", g, {"C": feedback}, "unity", (list(plant[0]), list(plant[1])), notes, extra)
