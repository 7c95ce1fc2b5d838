"""Tracking differentiator fhan for point-to-point moves (seed 002, Eq. 12-13; Han's TD).

    x1(k+1) = x1(k) + T_s v1(k)
    v1(k+1) = v1(k) + T_s fhan(x1(k) - x_d(k), v1(k), a, T_s)

gives the time-optimal transient from x1 to x_d whose acceleration stays within a.
Here a is a fraction (default 10 %) of the actuator's acceleration limit
``δ (v_max - v_min)``: the acceleration of the second-order model at rest under the
full voltage step.
"""

from __future__ import annotations

import numpy as np

from piezoid.design.common import Design
from piezoid.errors import FitError, ParameterError

__all__ = ["design_fhan", "fhan", "td_profile"]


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
    xd: np.ndarray, a: float, ts: float, x0: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Run the tracking differentiator on a set-point sequence; returns (x1, v1)."""
    x1, v1 = x0, 0.0
    xs = np.empty(len(xd))
    vs = np.empty(len(xd))
    for k, target in enumerate(np.asarray(xd, dtype=float)):
        xs[k], vs[k] = x1, v1
        x1, v1 = x1 + ts * v1, v1 + ts * fhan(x1 - target, v1, a, ts)
    return xs, vs


def design_fhan(
    second: dict[str, float],
    ts: float,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
    fraction: float = 0.1,
) -> Design:
    """The TD's acceleration limit a [µm/s²] and step h = T_s, with a full-stroke check."""
    if "error" in second:
        raise FitError(f"fhan needs the second-order reduction: {second['error']}")
    if not 0 < fraction <= 1:
        raise ParameterError(
            f"fraction of the acceleration limit must lie in (0, 1], got {fraction}"
        )
    a_max = second["delta"] * (v_range[1] - v_range[0])
    a = fraction * a_max
    stroke = second["delta"] / second["omega_m2"] * (v_range[1] - v_range[0])
    n = int(max(4 * np.sqrt(stroke / a), 0.01) / ts) + 10
    xs, _ = td_profile(np.full(n, stroke), a, ts)
    inside = np.flatnonzero(np.abs(xs - stroke) > 0.01 * stroke)
    t_move = (inside[-1] + 1) * ts if inside.size else 0.0
    g = {"a": float(a), "h": ts}
    notes = [
        f"a = {fraction:g} x the actuator's acceleration limit delta (v_max - v_min) "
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
