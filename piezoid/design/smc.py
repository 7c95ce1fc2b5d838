"""Integral sliding-mode control: the PI + ISMC paper's first-order law, and its second-order form.

The design used when the plant has a second-order reduction is
:func:`design_smc_second_order`: the surface ``S = (d/dt + λ)² ∫e`` of the second-order model
(relative degree two: the surface carries the error's rate, which damps the resonance the
first-order law cannot see), the equivalent control of that model (the reference's
acceleration and rate, the model's damping and stiffness: its dynamic inversion), the
paper's averaged switching term with a boundary layer, and a disturbance observer on the
full plant (:class:`piezoid.design.laws.DisturbanceObserver`). Why: on the sample stage the
first-order law tracked 2.4-3.7 times worse than PID + feedforward; the resonance at
207 Hz, not modelled by ``K / (T s + 1)``, caps its gains (the start-up excites it and the
loop rings for half a second), and the feedforward's residual error is below 30 Hz, where
only loop gain helps. The first-order law below stays for plants without a resonance
(and for artifacts that use it).

Model ``ẏ = -y/T + K u/T + φ``; sliding variable ``S = e + λ ∫e`` (e = y_d - y);
law ``u = (T (ẏ_d + λ e) + y_d + T ψ_av) / K + k_i ∫e`` with the switching term
``ψ = η sat(S/φ_b)`` averaged by ``τ ψ̇_av + ψ_av = ψ`` (the low-pass that removes
chattering; the boundary layer φ_b keeps sensor noise from toggling the switch). With an
inverse-hysteresis feedforward the law's static inverse ``y_d / K`` is replaced by it
(:mod:`piezoid.design.laws`). λ, η and φ_b are chosen among a few candidates by
simulated tracking on the full plant (:mod:`piezoid.design.tracking`), not capped from
the reduced model; the candidates whose linear part (inside the layer) does not close a
stable loop on the full plant with PID's margins are left out. The PI + ISMC paper: λ = 550, η = 20,
τ = 1.8 ms.

The integral term ``k_i ∫e`` is an addition of ours: in the PI + ISMC paper's law the only integral
action is the averaged switch acting on ``λ ∫e``, tied to the proportional gain ``T λ / K``
through λ; on a lightly damped plant keeping that loop stable leaves almost no integral
action (about 1/60 of PID's on stack-a), so creep and the feedforward's error stay. k_i is
set apart: for each (λ, η, φ_b, τ) the largest k_i with which the linear part keeps 6 dB
and 45° on the full plant is found by bisection, and 0.7 and 1 times it are candidates.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.design.common import Design
from piezoid.design.discrete_plant import sine_test
from piezoid.design.laws import SMCLaw
from piezoid.design.pid import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG
from piezoid.errors import FitError

__all__ = ["SMCLaw", "design_smc", "disturbance_bound"]

#: Candidate λT (the PI + ISMC paper: λT = 550 x 2.28 ms = 1.25) and η / max|φ|.
LAMBDA_GRID = (0.003, 0.01, 0.03)
ETA_GRID = (0.003,)
#: Candidate averaging time constants τ / T.
TAU_GRID = (30.0,)
#: Candidate integral gains, as fractions of the largest with which the linear part keeps
#: PID's margins (6 dB, 45 deg) on the full plant.
KI_FRACTIONS = (0.0, 1.0)
#: Candidate boundary-layer widths φ / stroke of the switching term (0: the pure sign).
PHI_GRID = (0.03, 0.1)
#: Candidate disturbance-observer bandwidths omega_o / omega_m (the first resonance).
OMEGA_O_GRID = (0.1, 0.3)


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


def _smc_doc(first: dict[str, float], g: dict[str, float], full_plant) -> dict[str, Any]:
    fp = {"num": list(full_plant[0]), "den": list(full_plant[1])}
    return {"method": "smc", "gains": g, "extra": {"first_order": first, "full_plant": fp}}


def _gains(
    lam: float, eta: float, phi: float, ts: float, tau: float, ki: float
) -> dict[str, float]:
    return {
        "lam": float(lam),
        "eta": float(eta),
        "tau": float(max(tau, 2 * ts)),
        "phi": float(phi),
        "ki": float(ki),
    }


def _linear_stable(
    g: dict[str, float], first: dict[str, float], full: tuple[list[float], list[float]]
) -> bool:
    """The law's linear part inside the boundary layer closes a stable loop on the full plant.

    Inside the layer the law is
    ``(T/K) [lam e + (eta/phi)(e + lam int e) / (tau s + 1)] + ki int e``; the loop with
    the full plant must be stable at 1 and 1.5 times that gain and have PID's margins
    (gain margin >= 6 dB, phase margin >= 45 deg), so the integral term does not buy
    tracking with a lightly damped loop that rings after every transient.
    """
    import control

    t_k = first["T"] / first["K"]
    kl = g["eta"] / g["phi"] if g["phi"] > 0 else 0.0
    ki = g.get("ki", 0.0)
    # one fraction over s (tau s + 1): summing the integrator and the switch's term as
    # separate transfer functions would leave a spurious closed-loop pole at s = 0
    c = control.tf([t_k * g["lam"]], [1.0]) + control.tf(
        [t_k * kl + ki * g["tau"], t_k * kl * g["lam"] + ki], [g["tau"], 1.0, 0.0]
    )
    loop = control.tf(*full) * c
    if not all(np.all(np.real((f * loop).feedback(1).poles()) < 0) for f in (1.0, 1.5)):
        return False
    gm, pm, _, _ = control.margin(loop)
    gm_ok = not np.isfinite(gm) or 20 * np.log10(gm) >= MIN_GAIN_MARGIN_DB
    return bool(gm_ok and (not np.isfinite(pm) or pm >= MIN_PHASE_MARGIN_DEG))


def _max_ki(
    g: dict[str, float], first: dict[str, float], full: tuple[list[float], list[float]]
) -> float:
    """The largest integral gain ki [V/(µm s)] with which the linear part keeps its margins.

    Bisection on ``ki K T`` in [0, 1] (to 1/128); 0 when even a small ki fails.
    """
    lo, hi = 0.0, 1.0
    scale = 1.0 / (first["K"] * first["T"])
    for _ in range(7):
        mid = 0.5 * (lo + hi)
        if _linear_stable({**g, "ki": mid * scale}, first, full):
            lo = mid
        else:
            hi = mid
    return lo * scale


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
    w_o = omega_m if omega_m is not None else 1.0 / first["T"]
    cands = []
    for lm in lams:
        for f in ETA_GRID:
            for p in PHI_GRID:
                for tf in TAU_GRID:
                    base = _gains(lm, f * stroke / first["T"], p * stroke, ts, tf * first["T"], 0.0)
                    if not _linear_stable(base, first, full_plant):
                        continue
                    top = _max_ki(base, first, full_plant)
                    cands += [
                        {**base, "ki": float(c * top), "omega_o": float(o * w_o)}
                        for c in KI_FRACTIONS
                        for o in OMEGA_O_GRID
                        if top > 0 or c == 0
                    ]
    g, cost, n = (
        tune_by_tracking(lambda g: _smc_doc(first, g, full_plant), cands, full_plant, ts, v_range)
        if cands
        else (None, float("inf"), 0)
    )
    if g is None or not cands:
        raise FitError(
            "no candidate gains (lam, eta) keep the loop on the full plant bounded "
            "with 3.5 dB of gain margin"
        )
    notes = [
        f"lam, eta, ki chosen among {n} candidates (lam T in {list(LAMBDA_GRID)}, eta T / "
        f"stroke in {list(ETA_GRID)}, phi / stroke in {list(PHI_GRID)}, tau / T in "
        f"{list(TAU_GRID)}, ki in {list(KI_FRACTIONS)} x the largest keeping 6 dB / 45 deg, "
        f"disturbance observer omega_o / omega_m in {list(OMEGA_O_GRID)}) "
        "by simulated tracking on the "
        f"full plant: worst RMSE {cost:.3g} um on "
        "a 5 Hz triangle (20-80 % stroke) with the plant gain off by -20 % / +25 % and the "
        "resonance by -10 % / +10 %, bounded at 1.5 x the gain, linear part (without the "
        "disturbance observer) stable on the full plant with 6 dB / 45 deg",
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
            "full_plant": {"num": list(full_plant[0]), "den": list(full_plant[1])},
            "phi_bound": bound,
            "v_range": list(v_range),
            "tracking_cost_um": cost,
        },
    )


#: Second-order surface: candidate lam / omega_m, reaching gains (eta / phi) Ts, eta / max|D|.
LAMBDA2_GRID = (0.2, 0.4, 0.7)
REACH_TS_GRID = (0.25, 0.5)
ETA2_GRID = (1.0,)
#: Disturbance-observer bandwidths omega_o / omega_m, tried in turn (the second a fallback).
OMEGA_O2_GRID = (0.3, 0.1)


def design_smc_second_order(
    second: dict[str, float],
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
) -> Design:
    """Integral sliding mode on the second-order model (:class:`piezoid.design.laws.SMC2Law`).

    The surface ``S = (d/dt + lam)^2 int(e)``, the equivalent control of
    ``delta / (s^2 + 2 xi omega s + omega^2)`` (the reference's rate and acceleration and
    the model's damping and stiffness), the averaged switching term of the PI + ISMC
    paper (``tau`` two samples, boundary layer ``phi``) and the disturbance observer are
    chosen among candidates by simulated tracking on the full plant
    (:mod:`piezoid.design.tracking`), as backstepping's are.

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
    """
    from piezoid.design.backstepping import model_error_bound
    from piezoid.design.tracking import tune_with_observer

    if "error" in second:
        raise FitError(f"sliding mode needs the second-order reduction: {second['error']}")
    wm = second["omega_m"]
    bound = model_error_bound(second, full_plant, ts, v_range)
    fp = {"num": list(full_plant[0]), "den": list(full_plant[1])}
    extra = {"second_order": second, "full_plant": fp, "sliding_surface": "second_order"}

    def cands(o: float) -> list[dict[str, float]]:
        return [
            {
                "lam": float(lf * wm),
                "eta": float(ef * bound),
                "tau": float(2 * ts),
                "phi": float(ef * bound / (kr / ts)),
                "omega_o": float(o * wm),
            }
            for lf in LAMBDA2_GRID
            for kr in REACH_TS_GRID
            for ef in ETA2_GRID
        ]

    g, cost, n = tune_with_observer(
        lambda g: {"method": "smc", "gains": g, "extra": extra},
        cands,
        OMEGA_O2_GRID,
        full_plant,
        ts,
        v_range,
    )
    if g is None:
        raise FitError(
            "no candidate gains (lam, eta, phi, omega_o) keep the loop on the full "
            "plant bounded with 3.5 dB of gain margin"
        )
    notes = [
        "integral sliding surface S = (d/dt + lam)^2 int(e) on the second-order model, "
        "equivalent control = the model's inversion of the reference (r'', r', r) and of its "
        "damping and stiffness; the PI + ISMC paper's averaged switching term eta sat(S / phi)",
        f"lam, eta, phi, omega_o chosen among {n} candidates (lam / omega_m in "
        f"{list(LAMBDA2_GRID)}, (eta / phi) Ts in {list(REACH_TS_GRID)}, eta / max|D| in "
        f"{list(ETA2_GRID)}, omega_o / omega_m {OMEGA_O2_GRID[0]}, else {OMEGA_O2_GRID[1]}) by "
        "simulated tracking "
        f"on the full plant: worst RMSE {cost:.3g} um on a 5 Hz triangle (20-80 % stroke) with "
        "the plant gain off by -20 % / +25 % and the resonance by -10 % / +10 %, bounded at "
        "1.5 x the gain",
        f"max|D| = {bound:.4g} um/s^2 (second-order model error on the full plant, full-range "
        "5 Hz sine)",
        "disturbance observer on the full identified plant (bandwidth omega_o): its estimate of "
        "the input disturbance (what the feedforward and the model leave) is subtracted",
    ]
    model = ([second["delta"]], [1.0, second["two_xi_omega"], second["omega_m2"]])
    return Design(
        "smc",
        g,
        {},
        "none",
        model,
        notes,
        {**extra, "D_bound": bound, "v_range": list(v_range), "tracking_cost_um": cost},
    )
