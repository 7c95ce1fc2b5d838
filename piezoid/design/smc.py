"""Integral sliding-mode control on the first-order model (seed 001).

Model ``ẏ = -y/T + K u/T + φ``; sliding variable ``S = e + λ ∫e`` (e = y_d - y);
law ``u = (T (ẏ_d + λ e) + y_d + T ψ_av) / K`` with the switching term
``ψ = η sat(S/φ_b)`` averaged by ``τ ψ̇_av + ψ_av = ψ`` (the low-pass that removes
chattering; the boundary layer φ_b keeps sensor noise from toggling the switch). With an
inverse-hysteresis feedforward the law's static inverse ``y_d / K`` is replaced by it
(:mod:`piezoid.design.laws`). λ, η and φ_b are chosen among a few candidates by
simulated tracking on the full plant (:mod:`piezoid.design.tracking`), not capped from
the reduced model; the candidates whose linear part (inside the layer) does not close a
stable loop on the full plant are left out. Seed 001: λ = 550, η = 20, τ = 1.8 ms.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.design.common import Design
from piezoid.design.discrete_plant import sine_test
from piezoid.design.laws import SMCLaw
from piezoid.errors import FitError

__all__ = ["SMCLaw", "design_smc", "disturbance_bound"]

#: Candidate λT (seed 001: λT = 550 x 2.28 ms = 1.25) and η / max|φ|.
LAMBDA_GRID = (0.03, 0.1)
ETA_GRID = (0.01, 0.03)
#: Candidate averaging time constants τ / T.
TAU_GRID = (30.0, 100.0)
#: Candidate boundary-layer widths φ / stroke of the switching term (0: the pure sign).
PHI_GRID = (0.01,)


def disturbance_bound(
    first: dict[str, float],
    full_plant: tuple[list[float], list[float]],
    ts: float,
    v_range: tuple[float, float],
) -> float:
    """max |φ| = |ẏ + y/T - K u/T| of the full plant's response to a full-range 5 Hz sine [µm/s]."""
    _, u, y = sine_test(full_plant, ts, v_range)
    ydot = np.gradient(y, ts)
    phi = ydot + y / first["T"] - first["K"] * u / first["T"]
    return float(np.max(np.abs(phi)))


def _smc_doc(first: dict[str, float], g: dict[str, float]) -> dict[str, Any]:
    return {"method": "smc", "gains": g, "extra": {"first_order": first}}


def _gains(lam: float, eta: float, phi: float, ts: float, tau: float) -> dict[str, float]:
    return {
        "lam": float(lam),
        "eta": float(eta),
        "tau": float(max(tau, 2 * ts)),
        "phi": float(phi),
    }


def _linear_stable(
    g: dict[str, float], first: dict[str, float], full: tuple[list[float], list[float]]
) -> bool:
    """The law's linear part inside the boundary layer closes a stable loop on the full plant.

    Inside the layer the law is ``(T/K) [lam e + (eta/phi)(e + lam int e) / (tau s + 1)]``;
    the loop with the full plant must be stable at 1 and 1.5 times that gain.
    """
    import control

    t_k = first["T"] / first["K"]
    kl = g["eta"] / g["phi"] if g["phi"] > 0 else 0.0
    c = control.tf([t_k * g["lam"]], [1.0]) + control.tf(
        [t_k * kl, t_k * kl * g["lam"]], [g["tau"], 1.0, 0.0]
    )
    plant = control.tf(*full)
    return all(np.all(np.real((f * plant * c).feedback(1).poles()) < 0) for f in (1.0, 1.5))


def design_smc(
    first: dict[str, float],
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    omega_m: float | None = None,
    lam: float | None = None,
    v_range: tuple[float, float] = (0.0, 150.0),
) -> Design:
    """Integral sliding-mode gains λ, η, τ (see the module docstring).

    Parameters
    ----------
    first : dict
        First-order reduction (``K`` [µm/V], ``T`` [s]).
    full_plant : (num, den)
        The full identified plant (V -> µm), on which the gains are tuned.
    ts : float
        Sample period [s].
    omega_m : float, optional
        First resonance [rad/s] (reported only).
    lam : float, optional
        Fix λ [1/s]; η is still tuned.
    v_range : (float, float)
        Amplifier range [V].
    """
    from piezoid.design.tracking import tune_by_tracking

    if "error" in first:
        raise FitError(f"sliding mode needs the first-order reduction: {first['error']}")
    bound = disturbance_bound(first, full_plant, ts, v_range)
    lams = [lam] if lam is not None else [f / first["T"] for f in LAMBDA_GRID]
    stroke = first["K"] * (v_range[1] - v_range[0])
    cands = [
        g
        for lm in lams
        for f in ETA_GRID
        for p in PHI_GRID
        for tf in TAU_GRID
        if _linear_stable(
            g := _gains(lm, f * stroke / first["T"], p * stroke, ts, tf * first["T"]),
            first,
            full_plant,
        )
    ]
    g, cost, n = (
        tune_by_tracking(lambda g: _smc_doc(first, g), cands, full_plant, ts, v_range)
        if cands
        else (None, float("inf"), 0)
    )
    if g is None or not cands:
        raise FitError(
            "sliding mode: no candidate (lam, eta) keeps the loop on the full plant bounded "
            "with 3.5 dB of gain margin"
        )
    notes = [
        f"lam, eta chosen among {n} candidates (lam T in {list(LAMBDA_GRID)}, eta T / stroke in "
        f"{list(ETA_GRID)}, phi / stroke in {list(PHI_GRID)}, tau / T in {list(TAU_GRID)}) "
        "by simulated tracking on the "
        f"full plant: worst RMSE {cost:.3g} um on "
        "a 5 Hz triangle (20-80 % stroke) with the plant gain off by -20 % / +25 %, bounded at "
        "1.5 x the gain, linear part stable on the full plant",
        f"max|phi| = {bound:.4g} um/s (first-order model residual on the full plant, "
        "full-range 5 Hz sine)",
        "predicted closed-loop figures are those of the law's linear feedback part T lam / K; "
        "the feedforward and the averaged switching term are checked by simulation",
    ]
    if omega_m is not None and g["lam"] > omega_m:
        notes.append(f"lam is above the first resonance ({omega_m:.4g} rad/s)")
    blocks = {"C": ([first["T"] * g["lam"] / first["K"]], [1.0])}
    return Design(
        "smc",
        g,
        blocks,
        "unity",
        (list(first["num"]), list(first["den"])),
        notes,
        {
            "first_order": first,
            "phi_bound": bound,
            "v_range": list(v_range),
            "tracking_cost_um": cost,
        },
    )
