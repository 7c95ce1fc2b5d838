"""Backstepping on the second-order model (del Rio et al. 2025, Eq. 12-17).

Model ``m ẍ + b ẋ + k x = k (d u - h)``; from ``δ / (s² + 2ξω s + ω²)``:
``b/m = 2ξω``, ``k/m = ω²``, ``d = δ / ω²``. With ``e1 = x - x_ref``,
``v = ẋ_ref - k1 e1`` and ``e2 = ẋ - v``:

    u = (m / (k d)) (b/m ẋ + k/m x + k/m h + v̇ - k2 e2 - β sign(e2))

stable when ``β >= |D|`` (the model inaccuracy in ẍ units). Integral action is added
through ``v = ẋ_ref - k1 e1 - ki ∫e1`` (no steady error under creep or a feedforward
offset). With an inverse-hysteresis feedforward the law's own static inverse of the
reference ``x_ref / K`` (K = δ/ω²) is replaced by it (:mod:`piezoid.design.laws`).
k2 Ts in {0.25, 0.5} (about the largest the sampled law tolerates); k1 around ``k1 k2 = 3 ωm²``
(the law cancels the model's stiffness with ``ω² x / δ``; when the real gain exceeds the
model's that term becomes positive feedback, which the error feedback ``k1 k2 e1 / δ``
must outweigh), ki and β are chosen among a few candidates by simulated tracking on the
full plant (:mod:`piezoid.design.tracking`), with β relative to max|D| estimated on the
full plant's response to a full-range 5 Hz sine. Del Rio et al. 2025: k1 = 500,
k2 = 30000, β = 1000.

A disturbance observer on the full identified plant (bandwidth ω_o = 0.3 ωm, else 0.1 ωm;
:class:`piezoid.design.laws.DisturbanceObserver`) estimates the drive error that the
feedforward's residual and creep amount to, and the law subtracts it; β = 0 is then a candidate
(the observer carries the disturbance, and the pure sign of a noisy velocity error
chatters: on a stage at 560 Hz with damping 0.015 it locked into a limit cycle when the
resonance was 10 % above the identified one). The law already uses the reference's rate
and acceleration and the model's inversion (``v̇``, ``a1 ẋ + a0 x``). Velocity: a low-passed
difference of the measurement (the observer's velocity estimate was tried and tracked
worse with these gains).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.design.common import Design
from piezoid.design.discrete_plant import sine_test
from piezoid.design.laws import BacksteppingLaw
from piezoid.errors import FitError

__all__ = ["BacksteppingLaw", "design_backstepping"]

#: k1 k2 / ωm²: how much the error feedback outweighs the model-cancellation term.
ROBUSTNESS = 3.0
#: k2 Ts (about the largest the sampled law tolerates) and the candidate grids.
K2_TS_GRID = (0.25, 0.5)
K1_GRID = (0.15, 0.5)
KI_GRID = (0.1, 0.3)
#: beta / max|D|: 0 leaves the disturbance to the observer (the pure sign of a noisy
#: velocity error chatters and, on a lightly damped stage, can lock into a limit cycle).
BETA_GRID = (0.0, 0.1)
#: Disturbance-observer bandwidths omega_o / omega_m, tried in turn (the second a fallback).
OMEGA_O_GRID = (0.3, 0.1)


def model_error_bound(second: dict[str, float], full_plant, ts: float, v_range) -> float:
    """max |D| = |x'' + a1 x' + a0 x - delta u| of the full plant's full-range 5 Hz sine [µm/s²]."""
    _, u, y = sine_test(full_plant, ts, v_range)
    yd = np.gradient(y, ts)
    ydd = np.gradient(yd, ts)
    d = ydd + second["two_xi_omega"] * yd + second["omega_m2"] * y - second["delta"] * u
    return float(np.max(np.abs(d)))


def _bs_doc(second: dict[str, float], g: dict[str, float], full_plant) -> dict[str, Any]:
    fp = {"num": list(full_plant[0]), "den": list(full_plant[1])}
    return {
        "method": "backstepping",
        "gains": g,
        "extra": {"second_order": second, "full_plant": fp},
    }


def design_backstepping(
    second: dict[str, float],
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
    k1: float | None = None,
) -> Design:
    """Backstepping gains k1, k2, ki, β (see the module docstring).

    Parameters
    ----------
    second : dict
        Second-order reduction (``delta``, ``two_xi_omega``, ``omega_m2``, ``omega_m``).
    full_plant : (num, den)
        The full identified plant (V -> µm), on which the gains are tuned.
    ts : float
        Sample period [s].
    v_range : (float, float)
        Amplifier range [V].
    k1 : float, optional
        Fix k1 [1/s]; the others are still tuned.
    """
    from piezoid.design.tracking import tune_with_observer

    if "error" in second:
        raise FitError(f"backstepping needs the second-order reduction: {second['error']}")
    wm = second["omega_m"]
    bound = model_error_bound(second, full_plant, ts, v_range)

    def cands(o: float) -> list[dict[str, float]]:
        return [
            {
                "k1": float(a),
                "k2": float(k2),
                "ki": float(c * a * a),
                "beta": float(b * bound),
                "omega_o": float(o * wm),
            }
            for k2 in (h / ts for h in K2_TS_GRID)
            for a in ([k1] if k1 is not None else [f * ROBUSTNESS * wm**2 / k2 for f in K1_GRID])
            for c in KI_GRID
            for b in BETA_GRID
        ]

    g, cost, n = tune_with_observer(
        lambda g: _bs_doc(second, g, full_plant), cands, OMEGA_O_GRID, full_plant, ts, v_range
    )
    if g is None:
        raise FitError(
            "no candidate gains (k1, ki, beta) keep the loop on the full plant bounded "
            "with 3.5 dB of gain margin"
        )
    g["m_over_kd"] = 1.0 / second["delta"]
    notes = [
        f"k2, k1, ki, beta, omega_o chosen among {n} candidates (k2 Ts in {list(K2_TS_GRID)}, "
        "k1 k2 / omega_m^2 in "
        f"{[ROBUSTNESS * f for f in K1_GRID]}, ki / k1^2 in {list(KI_GRID)}, beta / max|D| in "
        f"{list(BETA_GRID)}, omega_o / omega_m {OMEGA_O_GRID[0]}, else {OMEGA_O_GRID[1]}) by "
        f"simulated tracking on the full plant: worst RMSE {cost:.3g} um "
        "on a 5 Hz triangle (20-80 % stroke) with the plant gain off by -20 % / +25 % and the "
        "resonance by -10 % / +10 %, bounded at 1.5 x the gain",
        f"max|D| = {bound:.4g} um/s^2 (second-order model error on the full plant, full-range "
        "5 Hz sine)",
        "integral action: v = xr' - k1 e1 - ki int(e1) (no steady error)",
        f"disturbance observer on the full identified plant, omega_o = {g['omega_o']:.4g} rad/s: "
        "its estimate of the drive error the feedforward leaves is subtracted",
    ]
    model = ([second["delta"]], [1.0, second["two_xi_omega"], second["omega_m2"]])
    return Design(
        "backstepping",
        g,
        {},
        "none",
        model,
        notes,
        {
            "second_order": second,
            "full_plant": {"num": list(full_plant[0]), "den": list(full_plant[1])},
            "D_bound": bound,
            "v_range": list(v_range),
            "tracking_cost_um": cost,
        },
    )
