"""PID with back-calculation anti-windup (del Rio et al. 2025), tuned by minimising simulated IAE.

Law: ``v = Kp e + Ki ∫(e + b) + Kd ė_f``, ``u = sat(v)`` with the amplifier range, and
the back-calculation ``b = Kb (sat(v) - v)`` bleeding the integrator while saturated.
The derivative is filtered, ``Kd s / (τf s + 1)``. The gains minimise the IAE of a
simulated reference step on the full plant (ZOH at the sample period, saturation
included) subject to stability of the linear loop, gain margin >= 6 dB and phase
margin >= 45° (penalties), by Nelder-Mead in log-gains.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.design.bumpless import BumplessStart, bumpless_wrapper
from piezoid.design.common import Design
from piezoid.design.discrete_plant import DiscretePlant, run_law_loop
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


class PIDLaw(BumplessStart):
    """The discrete PID law (backward-Euler integrator and filtered derivative).

    ``start_at(y0, u0)`` makes the next output ``u0`` (:mod:`piezoid.design.bumpless`).
    """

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
        v = self._biased(u_ff + self.kp * e + self.i + self.d)
        u = min(max(v, self.lo), self.hi)
        self.i += self.ts * (self.ki * e + self.kb * (u - v))
        return u

    def pack(self) -> list[float]:
        """Gains and state in the layout of :mod:`piezoid.kernels` (after the law's kind)."""
        g = [self.kp, self.ki, self.kd, self.kb, self.tau, self.ts, self.lo, self.hi]
        prev = 0.0 if self.e_prev is None else self.e_prev
        return [*g, self.i, self.d, prev, float(self.e_prev is not None)]


def _pid_step_run(plant: DiscretePlant, law: PIDLaw, y1: float, n: int, u0: float) -> np.ndarray:
    """Outputs of the PID loop holding the reference at y1 (compiled when it can)."""

    def call(r: float, rdot: float, rddot: float, y: float, u_ff: float) -> float:
        return law(r, y)

    def pack() -> tuple[np.ndarray, np.ndarray]:
        lv = np.array([2.0, *law.pack(), 0.0, 0.0, 0.0, 0.0, 20.0, 20.0, 20.0])
        return lv, bumpless_wrapper(law, None, None, (law.lo, law.hi))

    call.pack = pack  # type: ignore[attr-defined]
    ref = np.full(n, y1)
    zero = np.zeros(n)
    return run_law_loop(plant, call, ref, zero, zero, u0=u0)[0]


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
    ys = _pid_step_run(plant, law, y1, n, u0)
    if not np.all(np.isfinite(ys)):
        return np.inf
    return float(np.sum(np.abs(y1 - ys)) * ts)


#: Tunings of this process by their inputs: pid, multirate and rc need the same one.
_TUNED: dict[tuple, Design] = {}
_TUNED_MAX = 32


def design_pid(
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
    omega_m: float | None = None,
    step_fraction: float = 0.2,
    horizon_s: float = 0.1,
    max_eval: int = 150,
    check: Any = None,
) -> Design:
    """Tune the PID on the full plant (see the module docstring).

    A tuning is kept for the rest of the process by its inputs (plant, ts and options):
    the ``pid``, ``multirate`` and ``rc`` designs of one plant share one, and each call
    gets its own copy.

    Parameters
    ----------
    full_plant : (num, den)
        Identified plant, V -> µm.
    ts : float
        Sample period [s].
    v_range : (float, float)
        Amplifier range [V] (del Rio et al. 2025: 0-150 V).
    omega_m : float, optional
        First resonance [rad/s]; sets the derivative filter and the starting gains.
    step_fraction : float
        Reference step for the IAE, as a fraction of the full stroke, from 40 % of it.
    horizon_s : float
        Simulated time after the step [s].
    check : LoopCheck, optional
        The acceptance test (:class:`piezoid.design.loopcheck.LoopCheck`): with it, the
        margins are those of the sampled loop with the plant's dead time (and of the loop
        on the measured points when the plant carries them), the step is simulated with
        the delay, and gains it refuses are scaled down until it accepts them; without
        it, the continuous delay-free margins.
    """
    import copy

    key = (
        tuple(float(v) for v in full_plant[0]),
        tuple(float(v) for v in full_plant[1]),
        float(ts),
        tuple(float(v) for v in v_range),
        None if omega_m is None else float(omega_m),
        float(step_fraction),
        float(horizon_s),
        int(max_eval),
        None if check is None else check.cache_key(),
    )
    if key not in _TUNED:
        if len(_TUNED) >= _TUNED_MAX:
            _TUNED.clear()
        _TUNED[key] = _tune_pid(
            full_plant, ts, v_range, omega_m, step_fraction, horizon_s, max_eval, check
        )
    return copy.deepcopy(_TUNED[key])


def _tune_pid(
    full_plant: tuple[list[float], list[float]],
    ts: float,
    v_range: tuple[float, float],
    omega_m: float | None,
    step_fraction: float,
    horizon_s: float,
    max_eval: int,
    check: Any = None,
) -> Design:
    import control
    from scipy.optimize import minimize

    num, den = full_plant
    delay_s = 0.0 if check is None else check.delay_s
    plant = DiscretePlant.from_tf_delayed(num, den, ts, delay_s)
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

    def as_design(g: dict[str, float]) -> Design:
        return Design(
            "pid", g, {"C": pid_block(g["kp"], g["ki"], g["kd"], tau_f)}, "unity", (num, den)
        )

    def margins_ok(g: dict[str, float]) -> float:
        if check is not None:
            return check.penalty(as_design(g))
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
    p = np.asarray(res.x, dtype=float)
    g = gains(p)
    scaled = 0
    if check is not None:
        # the penalties steer the search; the acceptance test decides: scale the gains
        # down (kb follows) until the loop on the plant with its delay, and on the data,
        # meets the margins
        while margins_ok(g) > 0 and scaled < 40:
            p = p + np.log(0.9)
            g = gains(p)
            scaled += 1
    if margins_ok(g) >= 1e3:
        raise FitError("PID tuning found no stable gains on the full plant")
    g["iae_step"] = _step_iae(plant, g, ts, v_range, y0, y1, n)
    blocks = {"C": pid_block(g["kp"], g["ki"], g["kd"], tau_f)}
    if check is None:
        promise = (
            f"gain margin >= {MIN_GAIN_MARGIN_DB:g} dB, phase margin >= "
            f"{MIN_PHASE_MARGIN_DEG:g} deg (penalties, continuous loop without delay)"
        )
    else:
        v = check.verdict(as_design(g))
        promise = f"{check.criteria_text()} on {check.where()} (penalties"
        promise += f", then gains x 0.9^{scaled} to meet them)" if scaled else ")"
        if not v.ok:
            promise += f"; NOT met: {'; '.join(v.reasons)}"
    notes = [
        f"tuned by Nelder-Mead ({res.nfev} simulations): IAE of a {step_fraction:.0%}-stroke step "
        f"over {horizon_s:g} s, {promise}; derivative filter tau_f = {tau_f:.3g} s; "
        f"back-calculation kb = 1/sqrt(Td Ti)"
    ]
    return Design(
        "pid", g, blocks, "unity", (list(num), list(den)), notes, {"v_range": list(v_range)}
    )


#: Margin targets of the type-1 tuning, on the sampled loop with the sensor filter.
TYPE1_MIN_GAIN_MARGIN_DB = 10.0
TYPE1_MIN_PHASE_MARGIN_DEG = 50.0
#: The PI zero sits this factor below the crossover (integral action for drift and friction).
TYPE1_INTEGRAL_CORNER = 10.0


def sampled_margins(
    loop_num: list[float], loop_den: list[float], ts: float, n_freq: int = 4000
) -> tuple[float, float, float]:
    """Gain margin [dB], phase margin [deg] and crossover [Hz] of a discrete loop L(z).

    Evaluated on a log grid from 1e-4 of Nyquist to Nyquist (no python-control fallbacks,
    so no warnings); ``inf`` where the loop has no phase or gain crossover.
    """
    w = np.geomspace(1e-4 * np.pi / ts, np.pi / ts, n_freq)
    z = np.exp(1j * w * ts)
    lv = np.polyval(loop_num, z) / np.polyval(loop_den, z)
    mag = np.abs(lv)
    ph = np.unwrap(np.angle(lv))
    # phase crossover: where the phase passes -180° (mod 360) with the loop gain below 1
    gm_db = np.inf
    k180 = np.flatnonzero(np.diff(np.floor((ph + np.pi) / (2 * np.pi))) != 0)
    for k in k180:
        gm_db = min(gm_db, float(-20 * np.log10(max(mag[k], 1e-300))))
    pm, wc = np.inf, np.inf
    kc = np.flatnonzero((mag[:-1] >= 1) & (mag[1:] < 1))
    if kc.size:
        k = int(kc[0])
        pm = float(np.degrees(np.angle(lv[k] * np.exp(1j * np.pi))))
        wc = float(w[k] / (2 * np.pi))
    return gm_db, pm, wc


def _plant_and_filter_z(
    num: list[float], den: list[float], ts: float, sensor_hz: float | None, delay_s: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """ZOH(G e^(-sτ)) · Tustin(H) as (num, den) in z (H = 1 without a sensor filter)."""
    import control

    if delay_s:
        from piezoid.plant.delay import sampled_delayed_tf

        g = sampled_delayed_tf(num, den, ts, delay_s)
    else:
        g = control.sample_system(control.tf(num, den), ts, method="zoh")
    if sensor_hz is not None:
        from piezoid.design.type1 import sensor_lowpass

        g = g * control.sample_system(control.tf(*sensor_lowpass(sensor_hz)), ts, "tustin")
    return (
        np.atleast_1d(np.squeeze(g.num[0][0])).astype(float),
        np.atleast_1d(np.squeeze(g.den[0][0])).astype(float),
    )


def _type1_loop(
    gh: tuple[np.ndarray, np.ndarray], kp: float, ki: float, ts: float
) -> tuple[np.ndarray, np.ndarray]:
    """L(z) = ZOH(G) Tustin(H) · Tustin(kp + ki/s); the PI is kp + ki Ts/2 (z+1)/(z-1)."""
    c_num = np.array([kp + 0.5 * ki * ts, -kp + 0.5 * ki * ts])
    return np.polymul(gh[0], c_num), np.polymul(gh[1], [1.0, -1.0])


def type1_loop_figures(
    num: list[float],
    den: list[float],
    kp: float,
    ki: float,
    ts: float,
    sensor_hz: float | None,
) -> dict[str, float | bool]:
    """Stability, margins and crossover of the sampled PI loop on a type-1 plant."""
    return _figures_z(_plant_and_filter_z(num, den, ts, sensor_hz), kp, ki, ts)


def _figures_z(
    gh: tuple[np.ndarray, np.ndarray], kp: float, ki: float, ts: float
) -> dict[str, float | bool]:
    ln, ld = _type1_loop(gh, kp, ki, ts)
    stable = bool(np.all(np.abs(np.roots(np.polyadd(ld, ln))) < 1))
    gm, pm, fc = sampled_margins(ln.tolist(), ld.tolist(), ts)
    return {"stable": stable, "gain_margin_db": gm, "phase_margin_deg": pm, "crossover_hz": fc}


def design_pid_type1(
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    v_range: tuple[float, float],
    sensor_hz: float | None = None,
    delay_s: float = 0.0,
) -> Design:
    """PI feedback plus velocity feedforward for an integrating (walking) stage.

    The hybrid controller of Li et al. (Mech. Syst. Signal Process. 2019): ``u = kf ẋd +
    kp e + ki ∫e`` with ``e = x_d - H[x]`` (H the sensor low-pass, when given). The
    proportional gain is the largest that keeps, on the sampled loop (plant by ZOH,
    controller and filter by Tustin), a gain margin of at least
    :data:`TYPE1_MIN_GAIN_MARGIN_DB` and a phase margin of at least
    :data:`TYPE1_MIN_PHASE_MARGIN_DEG`; it therefore stays below the root-locus gain
    limit. The PI zero is placed a decade below the crossover ``kp Kv``; ``kf = 1 / Kv``.

    Parameters
    ----------
    full_plant : (num, den)
        Identified plant, V -> µm, with one pole at s = 0.
    ts : float
        Sample period [s].
    v_range : (float, float)
        Drive range [V]; must include 0 (a walking drive moves both ways).
    sensor_hz : float, optional
        Cut-off of the first-order sensor low-pass [Hz].
    delay_s : float
        The plant's dead time [s], part of the sampled loop the margins are read on.

    Returns
    -------
    Design
        Gains ``kp`` [V/µm], ``ki`` [V/(µm·s)], ``kd`` = 0, ``kb`` [1/s], ``tau_f`` [s],
        ``kf`` [V per µm/s], ``ka`` [V per µm/s²]; loop ``filtered`` with the sensor
        block ``H`` when given.
    """
    from piezoid.design.type1 import (
        check_drive_around_zero,
        check_type1,
        sensor_lowpass,
        velocity_constant,
        velocity_lag,
    )

    num, den = [float(v) for v in full_plant[0]], [float(v) for v in full_plant[1]]
    check_type1(num, den)
    check_drive_around_zero(v_range)
    kv = velocity_constant(num, den)

    gh = _plant_and_filter_z(num, den, ts, sensor_hz, delay_s)

    def figures(kp: float) -> dict[str, float | bool]:
        return _figures_z(gh, kp, kp * kp * kv / TYPE1_INTEGRAL_CORNER, ts)

    def ok(kp: float) -> bool:
        f = figures(kp)
        return bool(
            f["stable"]
            and f["gain_margin_db"] >= TYPE1_MIN_GAIN_MARGIN_DB
            and f["phase_margin_deg"] >= TYPE1_MIN_PHASE_MARGIN_DEG
        )

    # bisection in log kp: from a crossover near 1e-3 of the sample rate to the sample rate
    lo, hi = 1e-3 / (kv * ts), 1.0 / (kv * ts)
    if not ok(lo):
        raise FitError("PI tuning found no gain meeting the margins on the full type-1 plant")
    for _ in range(60):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        if hi / lo < 1.005:
            break
    kp = lo
    ki = kp * kp * kv / TYPE1_INTEGRAL_CORNER
    f = figures(kp)
    kf = 1.0 / kv
    lag = velocity_lag(num, den)
    g = {
        "kp": kp,
        "ki": ki,
        "kd": 0.0,
        "kb": 1.0 / max(ts, kp / ki),
        "tau_f": ts,
        "kf": kf,
        "ka": kf * lag,
    }
    blocks = {"C": ([kp, ki], [1.0, 0.0])}
    loop = "unity"
    if sensor_hz is not None:
        blocks["H"] = sensor_lowpass(sensor_hz)
        loop = "filtered"
    notes = [
        f"type-1 plant (one integrator), velocity constant Kv = {kv:.5g} um/s per V",
        f"PI + velocity feedforward: kp = {kp:.4g} V/um (largest with GM >= "
        f"{TYPE1_MIN_GAIN_MARGIN_DB:g} dB and PM >= {TYPE1_MIN_PHASE_MARGIN_DEG:g} deg on the "
        f"sampled loop{' with the sensor filter' if sensor_hz else ''}), ki = {ki:.4g} V/(um s) "
        f"(zero a decade below the {f['crossover_hz']:.3g} Hz crossover), kf = 1/Kv = {kf:.4g} "
        "V per um/s",
        f"acceleration feedforward ka = kf x {1e3 * lag:.3g} ms (the lag of the stage's velocity "
        f"behind its drive) = {kf * lag:.4g} V per um/s^2: without it a move overshoots by "
        "about v_max x that lag",
    ]
    extra = {
        "v_range": list(v_range),
        "plant_type": 1,
        "velocity_constant": kv,
        "sensor_lowpass_hz": sensor_hz,
        "sampled_loop": f,
    }
    return Design("pid", g, blocks, loop, (num, den), notes, extra)
