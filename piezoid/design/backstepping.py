"""Backstepping on the second-order model (seed 004, Eq. 12-17).

Model ``m ẍ + b ẋ + k x = k (d u - h)``; from ``δ / (s² + 2ξω s + ω²)``:
``b/m = 2ξω``, ``k/m = ω²``, ``d = δ / ω²``. With ``e1 = x - x_ref``,
``v = ẋ_ref - k1 e1`` and ``e2 = ẋ - v``:

    u = (m / (k d)) (b/m ẋ + k/m x + k/m h + v̇ - k2 e2 - β sign(e2))

stable when ``β >= |D|`` (the model inaccuracy in ẍ units). Gains from the model:
k2 = 0.5/T_s, about the largest the sampled law tolerates, and k1 from
``k1 k2 = 3 ωm²``: the law cancels the model's stiffness with ``ω² x / δ``, and when the
real gain exceeds the model's that term becomes positive feedback, which the error
feedback ``k1 k2 e1 / δ`` must outweigh (here by 3x). β = 1.2 × max|D| estimated on the
full plant's response to a full-range 5 Hz sine. Seed 004: k1 = 500, k2 = 30000, β = 1000.
"""

from __future__ import annotations

import numpy as np

from piezoid.design.common import Design
from piezoid.design.discrete_plant import sine_test
from piezoid.errors import FitError

__all__ = ["BacksteppingLaw", "design_backstepping"]

#: k1 k2 / ωm²: how much the error feedback outweighs the model-cancellation term.
ROBUSTNESS = 3.0


class BacksteppingLaw:
    """Discrete backstepping law; velocities by a filtered difference."""

    def __init__(
        self, g: dict[str, float], second: dict[str, float], ts: float, v_range: tuple[float, float]
    ):
        self.k1, self.k2, self.beta = g["k1"], g["k2"], g["beta"]
        self.a1, self.a0, self.delta = second["two_xi_omega"], second["omega_m2"], second["delta"]
        self.ts, self.lo, self.hi = ts, v_range[0], v_range[1]
        self.x_prev: float | None = None
        self.v_f = 0.0
        self.alpha = np.exp(-ts * min(4 * np.sqrt(self.a0), 0.5 / ts))

    def __call__(self, xr: float, xr_dot: float, xr_ddot: float, x: float) -> float:
        raw = 0.0 if self.x_prev is None else (x - self.x_prev) / self.ts
        self.x_prev = x
        self.v_f = self.alpha * self.v_f + (1 - self.alpha) * raw
        xd = self.v_f
        e1 = x - xr
        v = xr_dot - self.k1 * e1
        e2 = xd - v
        v_dot = xr_ddot - self.k1 * (xd - xr_dot)
        u = (
            self.a1 * xd + self.a0 * x + v_dot - self.k2 * e2 - self.beta * np.sign(e2)
        ) / self.delta
        return min(max(u, self.lo), self.hi)


def _model_error_bound(second: dict[str, float], full_plant, ts: float, v_range) -> float:
    _, u, y = sine_test(full_plant, ts, v_range)
    yd = np.gradient(y, ts)
    ydd = np.gradient(yd, ts)
    d = ydd + second["two_xi_omega"] * yd + second["omega_m2"] * y - second["delta"] * u
    return float(np.max(np.abs(d)))


def design_backstepping(
    second: dict[str, float],
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
    k1: float | None = None,
) -> Design:
    """Backstepping gains k1, k2, β (see the module docstring)."""
    if "error" in second:
        raise FitError(f"backstepping needs the second-order reduction: {second['error']}")
    wm = second["omega_m"]
    k2 = 0.5 / ts
    k1 = ROBUSTNESS * wm**2 / k2 if k1 is None else k1
    bound = _model_error_bound(second, full_plant, ts, v_range)
    beta = 1.2 * bound
    g = {"k1": float(k1), "k2": float(k2), "beta": float(beta), "m_over_kd": 1.0 / second["delta"]}
    notes = [
        f"k2 = 0.5/Ts, k1 k2 = {ROBUSTNESS:g} omega_m^2; "
        f"beta = 1.2 x max|D| = 1.2 x {bound:.4g} um/s^2 "
        "(second-order model error on the full plant, full-range 5 Hz sine)"
    ]
    # error dynamics of the model: (s + k1)(s + k2); no fixed linear controller block
    model = ([second["delta"]], [1.0, second["two_xi_omega"], second["omega_m2"]])
    return Design(
        "backstepping",
        g,
        {},
        "none",
        model,
        notes,
        {"second_order": second, "D_bound": bound, "v_range": list(v_range)},
    )
