"""PAVPF damping + integral tracking by 6th-order Butterworth matching (Zhu et al. 2024, Eq. 13-16).

Plant ``Γ / (s³ + b2 s² + b1 s + b0)`` (the third-order reduction without zeros),
damping controller ``Cd = (λ2 s² + λ1 s + λ0) / (s² + 2ξd ωd s + ωd²)`` and tracking
controller ``Ct = kt / s`` in the loop ``u = Ct (r - y) + Cd y``. The closed-loop
denominator is matched term by term to the 6th-order Butterworth polynomial
``s⁶ + K5 s⁵ + ... + K0`` of radius ωb:

    2ξd ωd = K5 - b2,   ωd² = K4 - b1 - b2 · 2ξd ωd,   kt = K0 / (Γ ωd²)
    λ2 = -(K3 - b2 ωd² - b1 · 2ξd ωd - b0) / Γ
    λ1 = -(K2 - b1 ωd² - b0 · 2ξd ωd - kt Γ) / Γ
    λ0 = -(K1 - b0 ωd² - kt Γ · 2ξd ωd) / Γ
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.design.butterworth import pattern_polynomial
from piezoid.design.common import Design, closed_loop
from piezoid.errors import FitError

__all__ = ["default_omega_b", "design_pavpf", "pavpf_gains"]


def pavpf_gains(gamma: float, b2: float, b1: float, b0: float, omega_b: float) -> dict[str, float]:
    """The PAVPF + integral gains for a Butterworth radius ωb [rad/s].

    Raises
    ------
    FitError
        When the pattern is infeasible (2ξdωd <= 0, ωd² <= 0 or kt <= 0).
    """
    k = pattern_polynomial(6, omega_b)[::-1]  # ascending: K0 .. K6
    two_xw = k[5] - b2
    wd2 = k[4] - b1 - b2 * two_xw
    if two_xw <= 0 or wd2 <= 0:
        raise FitError(
            f"Butterworth pattern infeasible at omega_b = {omega_b:.6g} rad/s "
            f"(2 xi_d omega_d = {two_xw:.4g}, omega_d^2 = {wd2:.4g} must be > 0)"
        )
    kt = k[0] / (gamma * wd2)
    if kt <= 0:
        raise FitError(f"Butterworth pattern infeasible at omega_b = {omega_b:.6g}: kt = {kt:.4g}")
    lam2 = -(k[3] - b2 * wd2 - b1 * two_xw - b0) / gamma
    lam1 = -(k[2] - b1 * wd2 - b0 * two_xw - kt * gamma) / gamma
    lam0 = -(k[1] - b0 * wd2 - kt * gamma * two_xw) / gamma
    wd = float(np.sqrt(wd2))
    return {
        "lambda2": float(lam2),
        "lambda1": float(lam1),
        "lambda0": float(lam0),
        "two_xi_omega_d": float(two_xw),
        "omega_d2": float(wd2),
        "xi_d": float(two_xw / (2 * wd)),
        "omega_d": wd,
        "kt": float(kt),
        "omega_b": float(omega_b),
    }


def _design(reduced: dict[str, float], omega_b: float) -> Design:
    g = pavpf_gains(reduced["gamma"], reduced["b2"], reduced["b1"], reduced["b0"], omega_b)
    blocks = {
        "Cd": (
            [g["lambda2"], g["lambda1"], g["lambda0"]],
            [1.0, g["two_xi_omega_d"], g["omega_d2"]],
        ),
        "Ct": ([g["kt"]], [1.0, 0.0]),
    }
    model = ([reduced["gamma"]], [1.0, reduced["b2"], reduced["b1"], reduced["b0"]])
    return Design("pavpf", g, blocks, "damping", model)


def _stable_on(design: Design, plant: tuple[list[float], list[float]]) -> bool:
    return bool(np.all(np.real(closed_loop(design, plant).poles()) < 0))


def default_omega_b(
    reduced: dict[str, float],
    full_plant: tuple[list[float], list[float]],
    omega_m: float,
    *,
    steps: int = 200,
) -> tuple[float, str]:
    """Largest ωb up to the first resonance ωm that is feasible and stable on the full plant.

    Zhu et al. 2024 places ωb "as close to the first resonance as stability allows"
    (1120, 1080, 1090 rad/s for resonances at 1292, 1216, 1222 rad/s).

    Raises
    ------
    FitError
        When no ωb in (0.05 ωm, ωm] works.
    """
    for wb in np.linspace(omega_m, 0.05 * omega_m, steps):
        try:
            d = _design(reduced, float(wb))
        except FitError:
            continue
        if _stable_on(d, full_plant):
            return float(wb), (
                f"omega_b = {wb:.6g} rad/s: the largest value up to the resonance "
                f"({omega_m:.6g} rad/s) that is feasible and stable on the full plant"
            )
    raise FitError(
        "no Butterworth radius up to the resonance is feasible and stable on the full plant"
    )


def feasible_range(reduced: dict[str, float], around: float) -> tuple[float, float] | None:
    """The span of feasible ωb on a log grid from 1e-3 to 1e3 times ``around`` [rad/s]."""
    ok = []
    for wb in np.geomspace(around * 1e-3, around * 1e3, 600):
        try:
            pavpf_gains(reduced["gamma"], reduced["b2"], reduced["b1"], reduced["b0"], float(wb))
            ok.append(float(wb))
        except FitError:
            continue
    return (min(ok), max(ok)) if ok else None


def design_pavpf(
    reduced: dict[str, float],
    full_plant: tuple[list[float], list[float]],
    *,
    omega_b: float | None = None,
    omega_m: float | None = None,
    check: Any = None,
) -> Design:
    """PAVPF + integral design on the third-order reduction.

    Parameters
    ----------
    reduced : dict
        ``gamma``, ``b2``, ``b1``, ``b0`` of the third-order reduction.
    full_plant : (num, den)
        The identified plant, for the default ωb's stability check.
    omega_b : float, optional
        Butterworth radius [rad/s]; default :func:`default_omega_b`.
    omega_m : float, optional
        First resonance [rad/s] bounding the default search (default from b1).
    check : LoopCheck, optional
        The acceptance test (:class:`piezoid.design.loopcheck.LoopCheck`: the full plant
        with its delay, sampled, and the measured points). With it the default ωb is the
        largest up to ωm that it accepts, and a given ωb it refuses carries the range
        that it accepts in ``extra["margin_range"]``; without it, the continuous
        delay-free check of :func:`default_omega_b`.
    """
    notes = []
    wm = float(np.sqrt(reduced["b1"])) if omega_m is None else omega_m
    extra: dict[str, Any] = {}
    if omega_b is None and check is not None:
        from piezoid.design.loopcheck import largest_radius

        omega_b, v = largest_radius(lambda wb: _design(reduced, wb), check, 0.05 * wm, wm)
        notes.append(
            f"omega_b = {omega_b:.6g} rad/s: the largest value up to the resonance "
            f"({wm:.6g} rad/s) that is feasible, stable on the full plant and keeps "
            f"{check.criteria_text()} on {check.where()}"
            if v.ok
            else f"omega_b = {omega_b:.6g} rad/s: the largest value up to {wm:.6g} rad/s that is "
            f"feasible and stable on the full plant; short of {check.criteria_text()} on "
            f"{check.where()} ({'; '.join(v.reasons)}), kept as asked"
        )
    elif omega_b is None:
        omega_b, why = default_omega_b(reduced, full_plant, wm)
        notes.append(why)
    try:
        d = _design(reduced, omega_b)
    except FitError as exc:
        span = feasible_range(reduced, omega_b)
        hint = (
            f"; feasible for omega_b from about {span[0]:.4g} to {span[1]:.4g} rad/s "
            f"(searched {omega_b * 1e-3:.3g} to {omega_b * 1e3:.3g} rad/s)"
            if span
            else f"; no feasible omega_b from {omega_b * 1e-3:.3g} to {omega_b * 1e3:.3g} rad/s"
        )
        raise FitError(f"{exc}{hint}") from None
    if check is not None and not notes and not check.verdict(d).ok:
        from piezoid.design.loopcheck import radius_summary, scan_radius

        scan = scan_radius(lambda wb: _design(reduced, wb), check, 0.05 * wm, max(wm, omega_b))
        extra["margin_range"] = radius_summary(scan, check)
    return Design(d.method, d.gains, d.blocks, d.loop, d.model, notes, extra)
