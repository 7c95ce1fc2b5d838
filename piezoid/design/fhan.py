"""Tracking differentiator fhan for point-to-point moves (Li et al. 2019, Eq. 12-13; Han's TD).

    x1(k+1) = x1(k) + T_s v1(k)
    v1(k+1) = v1(k) + T_s fhan(x1(k) - x_d(k), v1(k), a, T_s)

gives the time-optimal transient from x1 to x_d whose acceleration stays within a.
Here a is a fraction (default 10 %) of the actuator's acceleration limit
``δ (v_max - v_min)``: the acceleration of the second-order model at rest under the
full voltage step. For an integrating (walking) stage, whose position has no static
gain, :func:`design_fhan_type1` takes a from the limits the user states (``--max-accel``,
``--max-velocity``) or, by default, from the stage's response to a drive step; the
profile's velocity is then clamped to the velocity limit as well.
"""

from __future__ import annotations

import numpy as np

from piezoid.design.common import Design
from piezoid.errors import FitError, ParameterError

__all__ = ["design_fhan", "design_fhan_type1", "fhan", "td_profile"]


def fhan(x1: float, x2: float, a: float, h: float) -> float:
    """Han's time-optimal synthesis function (x1: position error, x2: velocity)."""
    d = a * h * h
    a0 = h * x2
    y = x1 + a0
    a1 = np.sqrt(d * (d + 8 * abs(y)))
    a2 = a0 + np.sign(y) * (a1 - d) / 2
    sy = (np.sign(y + d) - np.sign(y - d)) / 2
    a_ = (a0 + y - a2) * sy + a2
    sa = (np.sign(a_ + d) - np.sign(a_ - d)) / 2
    return float(-a * (a_ / d - np.sign(a_)) * sa - a * np.sign(a_))


def td_profile(
    xd: np.ndarray, a: float, ts: float, x0: float = 0.0, *, v_max: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Run the tracking differentiator on a set-point sequence; returns (x1, v1).

    ``a`` is the acceleration limit [µm/s²]; with ``v_max`` [µm/s] the velocity v1 is
    also clamped to ±v_max (a cruise phase between the two bang-bang arcs).
    """
    if not (np.isfinite(a) and a > 0):
        raise ParameterError(f"fhan's acceleration limit a must be positive, got {a}")
    vlim = np.inf if v_max is None else float(v_max)
    if not vlim > 0:
        raise ParameterError(f"the velocity limit must be positive, got {v_max}")
    x1, v1 = x0, 0.0
    xs = np.empty(len(xd))
    vs = np.empty(len(xd))
    for k, target in enumerate(np.asarray(xd, dtype=float)):
        xs[k], vs[k] = x1, v1
        x1, v1 = x1 + ts * v1, v1 + ts * fhan(x1 - target, v1, a, ts)
        v1 = min(max(v1, -vlim), vlim)
    return xs, vs


def design_fhan_type1(
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    v_range: tuple[float, float],
    max_accel: float | None = None,
    max_velocity: float | None = None,
    fraction: float = 0.1,
) -> Design:
    """fhan for an integrating (walking) stage, from limits the user can state.

    Defaults: the velocity limit is half of what the drive range gives, ``0.5 Kv
    min(|v_min|, v_max)`` (the other half is left to the feedback); the acceleration limit
    is ``fraction`` (10 %) of the stage's peak acceleration after a full-range drive step,
    ``Kv min(|v_min|, v_max) max|p(t)|`` with p the impulse response of ``s G(s) / Kv``.

    Parameters
    ----------
    full_plant : (num, den)
        Identified plant V -> µm with one integrator.
    ts : float
        Sample period [s] (the TD's step h).
    v_range : (float, float)
        Drive range [V].
    max_accel : float, optional
        Acceleration limit a [µm/s²].
    max_velocity : float, optional
        Velocity limit [µm/s].
    """
    from piezoid.design.type1 import (
        check_drive_around_zero,
        check_type1,
        velocity_constant,
        velocity_step_peak_accel,
    )

    num, den = [float(v) for v in full_plant[0]], [float(v) for v in full_plant[1]]
    check_type1(num, den)
    check_drive_around_zero(v_range)
    for name, v in (("--max-accel", max_accel), ("--max-velocity", max_velocity)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise ParameterError(f"{name} must be positive, got {v}")
    kv = velocity_constant(num, den)
    u_lim = min(-v_range[0], v_range[1])
    notes = []
    if max_velocity is None:
        max_velocity = 0.5 * kv * u_lim
        notes.append(
            f"velocity limit {max_velocity:.4g} um/s = half of Kv x {u_lim:g} V (default; "
            "set --max-velocity)"
        )
    a_default = max_accel is None
    if max_accel is None:
        a_drive = u_lim * velocity_step_peak_accel(num, den)
        max_accel = fraction * a_drive
        notes.append(
            f"a = {fraction:g} x the peak acceleration after a {u_lim:g} V drive step "
            f"({a_drive:.4g} um/s^2) = {max_accel:.4g} um/s^2 (default; set --max-accel)"
        )
    g = {"a": float(max_accel), "v_max": float(max_velocity), "h": ts}
    if a_default:
        notes.append(
            "short moves use a lower a (at most 0.5 % of the move over the feedforward's "
            "residual c2, so the following error c2 a stays within 0.5 % of the move)"
        )
    return Design(
        "fhan",
        g,
        {},
        "none",
        (num, den),
        notes,
        {
            "plant_type": 1,
            "velocity_constant": kv,
            "v_range": list(v_range),
            "a_default": a_default,
        },
    )


def design_fhan(
    second: dict[str, float],
    ts: float,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
    fraction: float = 0.1,
    max_accel: float | None = None,
) -> Design:
    """The TD's acceleration limit a [µm/s²] and step h = T_s, with a full-stroke check.

    ``max_accel`` [µm/s²], when given, is used as a instead of the fraction of the limit.
    """
    if "error" in second:
        raise FitError(f"fhan needs the second-order reduction: {second['error']}")
    if not 0 < fraction <= 1:
        raise ParameterError(
            f"fraction of the acceleration limit must lie in (0, 1], got {fraction}"
        )
    if max_accel is not None and not (np.isfinite(max_accel) and max_accel > 0):
        raise ParameterError(f"--max-accel must be positive, got {max_accel}")
    a_max = second["delta"] * (v_range[1] - v_range[0])
    a = fraction * a_max if max_accel is None else float(max_accel)
    stroke = second["delta"] / second["omega_m2"] * (v_range[1] - v_range[0])
    n = int(max(4 * np.sqrt(stroke / a), 0.01) / ts) + 10
    xs, _ = td_profile(np.full(n, stroke), a, ts)
    inside = np.flatnonzero(np.abs(xs - stroke) > 0.01 * stroke)
    t_move = (inside[-1] + 1) * ts if inside.size else 0.0
    g = {"a": float(a), "h": ts}
    how = (
        f"a = {fraction:g} x" if max_accel is None else f"a = {a:.4g} um/s^2 (--max-accel); compare"
    )
    notes = [
        f"{how} the actuator's acceleration limit delta (v_max - v_min) "
        f"= {a_max:.4g} um/s^2; "
        f"a full-stroke move ({stroke:.4g} um) settles within 1 % in {1e3 * t_move:.3g} ms "
        f"(time-optimal: {1e3 * 2 * np.sqrt(stroke / a):.3g} ms)"
    ]
    return Design(
        "fhan",
        g,
        {},
        "none",
        ([second["delta"]], [1.0, second["two_xi_omega"], second["omega_m2"]]),
        notes,
        {"move_time_s": t_move, "stroke_um": stroke, "a_max": a_max},
    )
