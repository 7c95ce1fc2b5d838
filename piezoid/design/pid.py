"""PID with back-calculation anti-windup (seed 004), tuned by minimising simulated IAE.

Law: ``v = Kp e + Ki ∫(e + b) + Kd ė_f``, ``u = sat(v)`` with the amplifier range, and
the back-calculation ``b = Kb (sat(v) - v)`` bleeding the integrator while saturated.
The derivative is filtered, ``Kd s / (τf s + 1)``. The gains minimise the IAE of a
simulated reference step on the full plant (ZOH at the sample period, saturation
included) subject to stability of the linear loop, gain margin >= 6 dB and phase
margin >= 45° (penalties), by Nelder-Mead in log-gains.
"""

from __future__ import annotations

import numpy as np

from piezoid.design.common import Design
from piezoid.design.discrete_plant import DiscretePlant, run_loop
from piezoid.errors import FitError

__all__ = ["PIDLaw", "design_pid", "pid_block"]

#: Margin constraints of the tuning.
MIN_GAIN_MARGIN_DB = 6.0
MIN_PHASE_MARGIN_DEG = 45.0


def pid_block(kp: float, ki: float, kd: float, tau_f: float) -> tuple[list[float], list[float]]:
    """``Kp + Ki/s + Kd s/(τf s + 1)`` as one transfer function."""
    num = np.polyadd(
        np.polymul([kp], [tau_f, 1.0, 0.0]), np.polyadd([ki * tau_f, ki], [kd, 0.0, 0.0])
    )
    return num.tolist(), [tau_f, 1.0, 0.0]


class PIDLaw:
    """The discrete PID law (backward-Euler integrator and filtered derivative)."""

    def __init__(
        self, g: dict[str, float], ts: float, v_range: tuple[float, float], u0: float
    ) -> None:
        self.kp, self.ki, self.kd, self.kb, self.tau = (
            g["kp"],
            g["ki"],
            g["kd"],
            g["kb"],
            g["tau_f"],
        )
        self.ts, self.lo, self.hi = ts, v_range[0], v_range[1]
        self.i = u0  # integrator starts at the operating point
        self.d = 0.0
        self.e_prev: float | None = None

    def __call__(self, r: float, y: float, u_ff: float = 0.0) -> float:
        """Saturated drive for reference r and measurement y, with feedforward u_ff added."""
        e = r - y
        de = 0.0 if self.e_prev is None else e - self.e_prev
        self.e_prev = e
        self.d = (self.tau * self.d + self.kd * de) / (self.tau + self.ts)
        v = u_ff + self.kp * e + self.i + self.d
        u = min(max(v, self.lo), self.hi)
        self.i += self.ts * (self.ki * e + self.kb * (u - v))
        return u


def _step_iae(
    plant: DiscretePlant,
    g: dict[str, float],
    ts: float,
    v_range: tuple[float, float],
    y0: float,
    y1: float,
    n: int,
) -> float:
    u0 = y0 / plant.dc
    law = PIDLaw(g, ts, v_range, u0)
    ys, _ = run_loop(plant, lambda k, y: law(y1, y), n, u0=u0)
    if not np.all(np.isfinite(ys)):
        return np.inf
    return float(np.sum(np.abs(y1 - ys)) * ts)


def design_pid(
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
    omega_m: float | None = None,
    step_fraction: float = 0.2,
    horizon_s: float = 0.1,
    max_eval: int = 150,
) -> Design:
    """Tune the PID on the full plant (see the module docstring).

    Parameters
    ----------
    full_plant : (num, den)
        Identified plant, V -> µm.
    ts : float
        Sample period [s].
    v_range : (float, float)
        Amplifier range [V] (seed 004: 0-150 V).
    omega_m : float, optional
        First resonance [rad/s]; sets the derivative filter and the starting gains.
    step_fraction : float
        Reference step for the IAE, as a fraction of the full stroke, from 40 % of it.
    horizon_s : float
        Simulated time after the step [s].
    """
    import control
    from scipy.optimize import minimize

    num, den = full_plant
    plant = DiscretePlant.from_tf(num, den, ts)
    if not np.isfinite(plant.dc) or plant.dc <= 0:
        raise FitError("PID tuning needs a plant with a finite positive DC gain")
    wm = omega_m if omega_m is not None else float(np.abs(np.roots(den)).min())
    tau_f = 1.0 / min(10 * wm, 0.5 / ts)
    stroke = plant.dc * (v_range[1] - v_range[0])
    y0 = 0.4 * stroke
    y1 = y0 + step_fraction * stroke
    n = int(horizon_s / ts)
    g_tf = control.tf(num, den)

    def gains(p: np.ndarray) -> dict[str, float]:
        kp, ki, kd = np.exp(p)
        return {
            "kp": kp,
            "ki": ki,
            "kd": kd,
            "kb": 1.0 / max(ts, np.sqrt(kd / ki) if ki > 0 else ts),
            "tau_f": tau_f,
        }

    def margins_ok(g: dict[str, float]) -> float:
        c = control.tf(*pid_block(g["kp"], g["ki"], g["kd"], tau_f))
        loop = g_tf * c
        cl = loop.feedback(1)
        if np.any(np.real(cl.poles()) >= 0):
            return 1e3
        gm, pm, _, _ = control.margin(loop)
        pen = 0.0
        gm_db = 20 * np.log10(gm) if np.isfinite(gm) and gm > 0 else 100.0
        pen += max(0.0, MIN_GAIN_MARGIN_DB - gm_db)
        if np.isfinite(pm):
            pen += max(0.0, MIN_PHASE_MARGIN_DEG - pm) / 5.0
        return pen

    scale = (y1 - y0) * horizon_s

    def cost(p: np.ndarray) -> float:
        g = gains(p)
        pen = margins_ok(g)
        if pen >= 1e3:
            return 1e3 + float(np.sum(p**2)) * 1e-6
        iae = _step_iae(plant, g, ts, v_range, y0, y1, n)
        return iae / scale + 10.0 * pen

    # start: integral action at a tenth of the resonance, small P and D
    ki0 = 0.1 * wm / plant.dc * 0.3
    start = np.log([0.05 / plant.dc, ki0, 1e-5 / plant.dc])
    res = minimize(
        cost,
        start,
        method="Nelder-Mead",
        options={"maxfev": max_eval, "xatol": 1e-3, "fatol": 1e-6},
    )
    g = gains(res.x)
    if margins_ok(g) >= 1e3:
        raise FitError("PID tuning found no stable gains on the full plant")
    g["iae_step"] = _step_iae(plant, g, ts, v_range, y0, y1, n)
    blocks = {"C": pid_block(g["kp"], g["ki"], g["kd"], tau_f)}
    notes = [
        f"tuned by Nelder-Mead ({res.nfev} simulations): IAE of a {step_fraction:.0%}-stroke step "
        f"over {horizon_s:g} s, gain margin >= {MIN_GAIN_MARGIN_DB:g} dB, phase margin >= "
        f"{MIN_PHASE_MARGIN_DEG:g} deg (penalties); derivative filter tau_f = {tau_f:.3g} s; "
        f"back-calculation kb = 1/sqrt(Td Ti)"
    ]
    return Design(
        "pid", g, blocks, "unity", (list(num), list(den)), notes, {"v_range": list(v_range)}
    )
