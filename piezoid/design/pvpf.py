"""PVPF + integral on the second-order model, 5th-order Butterworth matching.

Zhu et al. 2024, Eq. 25-28.

Plant ``δ / (s² + 2ξm ωm s + ωm²)``, damping controller
``Cdv = (γ2 s + γ1) / (s² + 2ξv ωv s + ωv²)``, tracking ``Ctv = kv / s``, loop
``u = Ctv (r - y) + Cdv y``. Closed-loop denominator (Eq. 26):

    s⁵ + (2ξmωm + 2ξvωv) s⁴ + (ωm² + ωv² + 2ξmωm·2ξvωv) s³
       + (2ξmωm ωv² + 2ξvωv ωm² - δγ2 + kvδ) s² + (ωm² ωv² - δγ1 + kvδ·2ξvωv) s + kvδ ωv²

matched to ``(s + ωb)(s² + 2 cos36° ωb s + ωb²)(s² + 2 cos72° ωb s + ωb²)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.design.butterworth import pattern_polynomial
from piezoid.design.common import Design
from piezoid.errors import FitError

__all__ = ["design_pvpf", "pvpf_gains"]


def pvpf_gains(
    delta: float, two_xi_omega: float, omega_m2: float, omega_b: float
) -> dict[str, float]:
    """PVPF + integral gains for a Butterworth radius ωb [rad/s] (infeasible: FitError)."""
    b = pattern_polynomial(5, omega_b)[::-1]  # ascending B0 .. B5
    a1, a0 = two_xi_omega, omega_m2
    two_xv = b[4] - a1
    wv2 = b[3] - a0 - a1 * two_xv
    if two_xv <= 0 or wv2 <= 0:
        raise FitError(
            f"Butterworth pattern infeasible at omega_b = {omega_b:.6g} rad/s "
            f"(2 xi_v omega_v = {two_xv:.4g}, omega_v^2 = {wv2:.4g} must be > 0)"
        )
    kv = b[0] / (delta * wv2)
    gamma2 = (a1 * wv2 + two_xv * a0 + kv * delta - b[2]) / delta
    gamma1 = (a0 * wv2 + kv * delta * two_xv - b[1]) / delta
    wv = float(np.sqrt(wv2))
    return {
        "gamma2": float(gamma2),
        "gamma1": float(gamma1),
        "two_xi_omega_v": float(two_xv),
        "omega_v2": float(wv2),
        "xi_v": float(two_xv / (2 * wv)),
        "omega_v": wv,
        "kv": float(kv),
        "omega_b": float(omega_b),
    }


def _design(reduced: dict[str, float], omega_b: float) -> Design:
    g = pvpf_gains(reduced["delta"], reduced["two_xi_omega"], reduced["omega_m2"], omega_b)
    blocks = {
        "Cdv": ([g["gamma2"], g["gamma1"]], [1.0, g["two_xi_omega_v"], g["omega_v2"]]),
        "Ctv": ([g["kv"]], [1.0, 0.0]),
    }
    model = ([reduced["delta"]], [1.0, reduced["two_xi_omega"], reduced["omega_m2"]])
    return Design("pvpf", g, blocks, "damping", model)


def design_pvpf(
    reduced: dict[str, float], *, omega_b: float | None = None, check: Any = None
) -> Design:
    """PVPF + integral design on the second-order model.

    Parameters
    ----------
    reduced : dict
        ``delta``, ``two_xi_omega``, ``omega_m2``, ``omega_m`` of the second-order reduction.
    omega_b : float, optional
        Butterworth radius [rad/s]. Default: with ``check``, the largest ωb up to ωm that
        the check accepts; without it, ωm (Zhu et al. 2024's choice for Table 5).
    check : LoopCheck, optional
        The acceptance test (:class:`piezoid.design.loopcheck.LoopCheck`); a given ωb it
        refuses carries the range it accepts in ``extra["margin_range"]``.
    """
    notes = []
    extra: dict[str, Any] = {}
    wm = float(reduced["omega_m"])
    if omega_b is None and check is not None:
        from piezoid.design.loopcheck import largest_radius

        omega_b, v = largest_radius(lambda wb: _design(reduced, wb), check, 0.05 * wm, wm)
        notes.append(
            f"omega_b = {omega_b:.6g} rad/s: the largest value up to omega_m ({wm:.6g} rad/s, "
            f"Zhu et al. 2024's choice for Table 5) that is feasible, stable on the full plant "
            f"and keeps {check.criteria_text()} on {check.where()}"
            if v.ok
            else f"omega_b = {omega_b:.6g} rad/s: the largest value up to {wm:.6g} rad/s that is "
            f"feasible and stable on the full plant; short of {check.criteria_text()} on "
            f"{check.where()} ({'; '.join(v.reasons)}), kept as asked"
        )
    elif omega_b is None:
        omega_b = wm
        notes.append(
            f"omega_b = omega_m = {omega_b:.6g} rad/s (Zhu et al. 2024's choice for Table 5)"
        )
    d = _design(reduced, omega_b)
    if check is not None and not notes and not check.verdict(d).ok:
        from piezoid.design.loopcheck import radius_summary, scan_radius

        scan = scan_radius(lambda wb: _design(reduced, wb), check, 0.05 * wm, max(wm, omega_b))
        extra["margin_range"] = radius_summary(scan, check)
    return Design(d.method, d.gains, d.blocks, d.loop, d.model, notes, extra)
