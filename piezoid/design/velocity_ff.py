"""Hybrid control of integrating (walking) stages: routing, closed-loop runs and checks.

Li et al. (Mech. Syst. Signal Process. 2019, 128, 141-152) control a stage driven by a
walking piezo actuator, whose plant has a pole at s = 0, with

    u = kf ẋd + C(z) e (+ G_RC(z) e),   e = x_d - H(z) x

C a PI(D) feedback, kf a velocity feedforward, H the sensor low-pass and G_RC the
repetitive controller (Eq. 14-19) for periodic references; point-to-point moves are
shaped by the tracking differentiator fhan (Eq. 12-13), which also gives ẋd.

This module designs those pieces for a type-1 plant (the methods that need a finite DC
gain are refused with the reason) and simulates the loop on the plant as identified,
integrator kept, starting at rest at x = 0. No I/O.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from piezoid.design.common import Design
from piezoid.errors import FitError, ParameterError

__all__ = [
    "HybridRun",
    "LinearStepper",
    "design_type1_method",
    "hybrid_law",
    "run_hybrid",
    "simulate_type1_design",
]

#: Methods designed on a reduction that keeps the DC gain (impossible with an integrator).
NEEDS_DC_GAIN = {
    "pavpf": "third-order",
    "pvpf": "second-order",
    "smc": "first-order",
    "backstepping": "second-order",
    "multirate": "inverse-hysteresis feedforward of a",
}

#: The design checks' references (the scale of Li et al. 2019): a 100 µm point-to-point
#: move and the 2.5 Hz, 50 µm-amplitude sine of their tracking test.
CHECK_MOVE_UM = 100.0
CHECK_SINE_HZ = 2.5
CHECK_SINE_AMP_UM = 50.0


def design_type1_method(
    full: tuple[list[float], list[float]],
    method: str,
    ts: float,
    *,
    period_s: float,
    v_range: tuple[float, float],
    sensor_hz: float | None = None,
    max_accel: float | None = None,
    max_velocity: float | None = None,
    delay_s: float = 0.0,
) -> Design:
    """Design ``pid``, ``rc`` or ``fhan`` on a type-1 plant; refuse the others with the reason.

    ``delay_s`` [s]: the plant's dead time, in the PI's sampled-loop margins.
    """
    from piezoid.design.type1 import check_type1, with_exact_integrator

    if method in NEEDS_DC_GAIN:
        raise FitError(
            f"{method} needs a plant with a finite DC gain (it is designed on the "
            f"{NEEDS_DC_GAIN[method]} reduction, which keeps the DC gain); this plant has an "
            "integrator (type 1, e.g. a walking drive): use --method pid, rc or fhan"
        )
    check_type1(*full)
    full = ([float(v) for v in full[0]], with_exact_integrator(full[1]))
    if method == "fhan":
        from piezoid.design.fhan import design_fhan_type1

        return design_fhan_type1(
            full, ts, v_range=v_range, max_accel=max_accel, max_velocity=max_velocity
        )
    from piezoid.design.pid import design_pid_type1

    pid = design_pid_type1(full, ts, v_range=v_range, sensor_hz=sensor_hz, delay_s=delay_s)
    if method == "pid":
        return pid
    if method != "rc":
        raise ParameterError(f"method {method!r} is not available for a type-1 plant")
    from piezoid.design.repetitive import design_rc

    # the RC bound needs T̄ = G C H / (1 + G C H): give it the feedback with H in series
    fb = pid.blocks["C"]
    if "H" in pid.blocks:
        h = pid.blocks["H"]
        fb = (np.polymul(fb[0], h[0]).tolist(), np.polymul(fb[1], h[1]).tolist())
    rc = design_rc(full, fb, ts, period_s, k_r=0.8, q_order=0)  # Li et al. 2019: Gf, kR = 0.8
    extra = {**pid.extra, **rc.extra, "pid_gains": pid.gains}
    return Design(rc.method, rc.gains, pid.blocks, pid.loop, rc.model, rc.notes + pid.notes, extra)


class Stepper(Protocol):
    """A plant advanced one sample at a time."""

    def output(self) -> float: ...

    def advance(self, u: float) -> None: ...


class LinearStepper:
    """The identified plant by ZOH, at rest at x = 0 (an integrator keeps its position)."""

    def __init__(self, num: list[float], den: list[float], ts: float) -> None:
        from scipy.signal import cont2discrete, tf2ss

        a, b, c, d = tf2ss(np.asarray(num, float), np.asarray(den, float))
        ad, bd, cd, _, _ = cont2discrete((a, b, c, d), ts, method="zoh")
        self.a, self.b, self.c = ad, bd[:, 0], cd[0]
        self.x = np.zeros(ad.shape[0])

    def output(self) -> float:
        """Displacement now [µm] (strictly proper plant)."""
        return float(self.c @ self.x)

    def advance(self, u: float) -> None:
        """Apply this sample's drive [V]."""
        self.x = self.a @ self.x + self.b * u

    def pack(self) -> np.ndarray:
        """Matrices and state in the layout of :mod:`piezoid.kernels` (linear plant)."""
        n = self.a.shape[0]
        head = [0.0, n, 0.0, 0.0]
        return np.concatenate([head, self.a.ravel(), self.b, np.zeros(n), self.c, self.x])


def hybrid_law(
    controller: dict[str, Any],
    ts: float,
    *,
    use_feedforward: bool = True,
    use_rc: bool = True,
) -> Callable[[float, float, float, float], float]:
    """``law(r, rdot, rddot, y) -> u`` from a type-1 ``pid`` or ``rc`` controller document.

    ``use_feedforward=False`` drops kf ẋd + ka ẍd, ``use_rc=False`` runs an ``rc``
    design's PID alone: the configurations "feedback", "feedback + velocity feedforward",
    "+ RC".
    """
    from piezoid.design.laws import controller_law

    doc = controller
    if not use_rc and controller["method"] == "rc":
        doc = {**controller, "method": "pid", "gains": controller["extra"]["pid_gains"]}
    if not use_feedforward:
        key = "pid_gains" if doc["method"] == "rc" else None
        if key:
            no_ff = {**doc["extra"][key], "kf": 0.0, "ka": 0.0}
            doc = {**doc, "extra": {**doc["extra"], key: no_ff}}
        else:
            doc = {**doc, "gains": {**doc["gains"], "kf": 0.0, "ka": 0.0}}
    v_range = tuple(controller["extra"].get("v_range", (-10.0, 10.0)))
    law = controller_law(doc, ts, v_range)
    fn = lambda r, rdot, rddot, y: law(r, rdot, rddot, y, 0.0)  # noqa: E731
    if hasattr(law, "pack"):
        fn.pack = law.pack  # type: ignore[attr-defined]
    return fn


@dataclass(frozen=True)
class HybridRun:
    """One closed-loop run: time [s], reference [µm], true position [µm], drive [V]."""

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    u: np.ndarray
    bounded: bool


def run_hybrid(
    law: Callable[[float, float, float, float], float],
    plant: Stepper,
    r: np.ndarray,
    rdot: np.ndarray,
    ts: float,
    *,
    rddot: np.ndarray | None = None,
    noise_rms: float = 0.0,
    quantum: float = 0.0,
    seed: int = 0,
) -> HybridRun:
    """Close the loop for ``len(r)`` samples; the controller sees y + noise, quantised.

    ``rddot`` defaults to the forward difference of ``rdot`` (exact for fhan's profile).
    """
    r = np.asarray(r, dtype=np.float64)
    rdot = np.asarray(rdot, dtype=np.float64)
    if rddot is None:
        rddot = np.append(np.diff(rdot), 0.0) / ts
    n = r.size
    noise = np.random.default_rng(seed).standard_normal(n) * noise_rms
    y = np.empty(n)
    u = np.empty(n)
    limit = 10.0 * max(float(np.max(np.abs(r))), 1.0)
    from piezoid._jit import enabled
    from piezoid.design.bumpless import law_pack

    packed = law_pack(law) if enabled() else None
    pack = getattr(plant, "pack", None)
    if packed is not None and pack is not None:
        from piezoid._jit import kernels

        pv = pack()
        refs = [np.ascontiguousarray(v, dtype=np.float64) for v in (r, rdot, rddot)]
        ok = kernels().hybrid_loop(pv, *packed, *refs, noise, float(quantum), limit, y, u)
        if hasattr(plant, "unpack"):
            plant.unpack(pv)
        return HybridRun(np.arange(n) * ts, r, y, u, bool(ok))
    bounded = True
    for k in range(n):
        yk = plant.output()
        ym = yk + noise[k]
        if quantum:
            ym = round(ym / quantum) * quantum
        uk = law(float(r[k]), float(rdot[k]), float(rddot[k]), ym)
        y[k], u[k] = yk, uk
        plant.advance(uk)
        if not np.isfinite(yk) or abs(yk) > limit:
            bounded = False
            y[k:], u[k:] = np.nan, np.nan
            break
    return HybridRun(np.arange(n) * ts, r, y, u, bounded)


#: Default shaping keeps the predicted following error |c2| a within this share of the move.
MOVE_ERROR_SHARE = 0.005


def ptp_reference(
    move_um: float, ts: float, a: float, v_max: float | None, duration_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """A set-point step of ``move_um`` at t = 0 shaped by fhan: (x1, v1) [µm, µm/s]."""
    from piezoid.design.fhan import td_profile

    n = round(duration_s / ts)
    return td_profile(np.full(n, float(move_um)), a, ts, v_max=v_max)


def move_accel(
    move_um: float, fhan: dict[str, Any], full: tuple[list[float], list[float]]
) -> float:
    """The a [µm/s²] a move is shaped with: fhan's a, capped for short moves by default.

    With the default a (``fhan["cap"]`` true) the cap is ``MOVE_ERROR_SHARE |D| / |c2|``,
    c2 the feedforward residual of the plant; a user's a is used as given.
    """
    from piezoid.design.type1 import feedforward_residual

    a = float(fhan["a"])
    if not fhan.get("cap"):
        return a
    c2 = abs(feedforward_residual(*full))
    return min(a, MOVE_ERROR_SHARE * abs(move_um) / c2) if c2 > 0 else a


def default_fhan_gains(
    full: tuple[list[float], list[float]], ts: float, v_range: tuple[float, float]
) -> dict[str, Any]:
    """fhan's default ``a``, ``v_max`` (see ``design_fhan_type1``), capped per move."""
    from piezoid.design.fhan import design_fhan_type1

    return {**design_fhan_type1(full, ts, v_range=v_range).gains, "cap": True}


def simulate_type1_design(
    controller: dict[str, Any], full: tuple[list[float], list[float]], ts: float
) -> dict[str, Any]:
    """Design check on the full type-1 plant: a fhan-shaped 100 µm move and a 2.5 Hz sine.

    Returns ``bounded``, the move's final error [µm] (mean |e| over its last 0.05 s, 0.3 s
    after the start) and the sine's RMS error [µm] after its first period.
    """
    v_range = tuple(controller["extra"].get("v_range", (-10.0, 10.0)))
    fg = default_fhan_gains(full, ts, v_range)
    out: dict[str, Any] = {}
    a = move_accel(CHECK_MOVE_UM, fg, full)
    x1, v1 = ptp_reference(CHECK_MOVE_UM, ts, a, fg["v_max"], 0.3)
    run = run_hybrid(hybrid_law(controller, ts), LinearStepper(*full, ts), x1, v1, ts)
    tail = run.t > 0.25
    out["step_bounded"] = run.bounded
    out["step_final_error_um"] = (
        float(np.mean(np.abs(CHECK_MOVE_UM - run.y[tail]))) if run.bounded else None
    )
    period = 1.0 / CHECK_SINE_HZ
    t = np.arange(round(3 * period / ts)) * ts
    w = 2 * np.pi * CHECK_SINE_HZ
    r = CHECK_SINE_AMP_UM * (1 - np.cos(w * t))
    rdot = CHECK_SINE_AMP_UM * w * np.sin(w * t)
    run = run_hybrid(hybrid_law(controller, ts), LinearStepper(*full, ts), r, rdot, ts)
    out["sine_bounded"] = run.bounded
    keep = t >= period
    out["sine_rmse_um"] = (
        float(np.sqrt(np.mean((r[keep] - run.y[keep]) ** 2))) if run.bounded else None
    )
    out["bounded"] = bool(out["step_bounded"] and out["sine_bounded"])
    out["references"] = (
        f"{CHECK_MOVE_UM:g} um move shaped by fhan (a = {a:.4g} um/s^2, "
        f"v_max = {fg['v_max']:.4g} um/s); {CHECK_SINE_HZ:g} Hz sine of "
        f"{CHECK_SINE_AMP_UM:g} um amplitude"
    )
    return out
