"""Closed-loop simulation at the log's sample period.

    reference r -> [inverse-hysteresis feedforward u_ff] -> u = sat(u_ff + u_fb)
      -> forward hysteresis model h = H[u] -> plant dynamics -> y -> + sensor noise
      -> controller (any ``controller`` artifact) -> u_fb

With a hysteresis model the plant's dynamics are normalised to unit DC gain (the
hysteresis model carries the static gain from volts to micrometres); without one the
identified plant is used as it is. The plant is discretised by ZOH; the controller runs
its stored difference equations (PAVPF, PVPF) or its discrete law (PID with
back-calculation, RC around the PID, SMC, backstepping).

A multirate controller with a feedforward runs as Zareinejad et al. 2009 (Zareinejad et al. 2009)
describes it: the plant (or stage) and the inverse-hysteresis feedforward at Ts / N,
the feedback law sampled at Ts and its output held; the drive at each fast step is
``sat(u_ff(fast) + u_fb(held))``. The returned signals are those at the feedback
instants.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid.design.discrete_plant import DiscretePlant
from piezoid.design.laws import controller_law
from piezoid.errors import ParameterError

__all__ = ["LoopResult", "loop_limits", "simulate_loop"]


@dataclass(frozen=True)
class LoopResult:
    """One closed-loop run.

    Attributes
    ----------
    t, r, y, u, u_ff : ndarray
        Time [s], reference [µm], true displacement [µm], drive [V], feedforward part [V].
    bounded : bool
        The output stayed finite and within ten strokes.
    """

    t: np.ndarray
    r: np.ndarray
    y: np.ndarray
    u: np.ndarray
    u_ff: np.ndarray
    bounded: bool


def loop_limits(
    controller: dict[str, Any] | None,
    v_range: tuple[float, float] | None = None,
    max_slew_v_per_s: float | None = None,
) -> tuple[tuple[float, float], float | None]:
    """Amplifier range [V] and slew limit [V/s] of a loop: given, else the controller's.

    A controller artifact records the range it was designed for (``extra.v_range``) and,
    from an excitation plan, the bench's slew limit (``extra.max_slew_v_per_s``).

    Raises
    ------
    ParameterError
        A slew limit on a multirate loop (its fast feedforward steps are not slew-limited).
    """
    extra = (controller or {}).get("extra", {}) or {}
    if v_range is None:
        lo, hi = extra.get("v_range", (0.0, 150.0))
        v_range = (float(lo), float(hi))
    if max_slew_v_per_s is None and extra.get("max_slew_v_per_s") is not None:
        max_slew_v_per_s = float(extra["max_slew_v_per_s"])
    if max_slew_v_per_s is not None and (controller or {}).get("method") == "multirate":
        raise ParameterError(
            "a slew limit is not implemented for multirate controllers (the feedforward steps "
            "between feedback samples are not slew-limited); design pid instead"
        )
    return v_range, max_slew_v_per_s


def _fast_factor(controller: dict[str, Any] | None, feedforward: object | None) -> int:
    """Fast steps per feedback sample: the multirate design's N (with a feedforward), else 1."""
    if controller is None or feedforward is None or controller.get("method") != "multirate":
        return 1
    return max(int(controller["gains"].get("N", 1)), 1)


def _feedforward(
    feedforward: object | None, r: np.ndarray, ts: float, nf: int, v_range: tuple[float, float]
) -> np.ndarray:
    """The feedforward drive [V] at Ts / nf, on the reference interpolated linearly."""
    if feedforward is None:
        return np.zeros(r.size * nf)
    if nf == 1:
        return np.clip(feedforward.predict(r, ts), *v_range)
    t = np.arange(r.size) * ts
    t_f = np.arange(r.size * nf) * (ts / nf)
    return np.clip(feedforward.predict(np.interp(t_f, t, r), ts / nf), *v_range)


def _packed_loop(dp, delayed, h_step, bench, law) -> tuple[np.ndarray, ...] | None:
    """Plant, hysteresis and law packed for :func:`piezoid.kernels.simulate_loop`.

    None when the compiled path is off (``PIEZOID_JIT=0``, no numba) or a part brings no
    kernel (a plug-in law or model): the loop then runs in Python.
    """
    from piezoid._jit import enabled
    from piezoid.design.bumpless import law_pack

    if not enabled():
        return None
    packed = (np.zeros(0), np.zeros(9)) if law is None else law_pack(law)
    if packed is None:
        return None
    lv, wv = packed
    if bench is not None:
        return bench.pack(), np.zeros(1), lv, wv
    hv = np.zeros(1)
    if h_step is not None:
        pack = getattr(h_step, "pack", None)
        if pack is None:
            return None
        hv = np.asarray(pack(), dtype=np.float64)
    n = dp.a.shape[0]
    if delayed is None:
        mats, fifo, has = [dp.a, dp.b, np.zeros(n), dp.c], [], 0.0
        d = 0
    else:
        mats, has = [delayed.a, delayed.b0, delayed.b1, dp.c], 1.0
        d = delayed.samples
        fifo = list(delayed._fifo)
    head = [0.0, n, d, has]
    pv = np.concatenate([head, *(np.ravel(m) for m in mats), np.zeros(n), fifo])
    return pv, hv, lv, wv


def simulate_loop(
    reference: np.ndarray,
    ts: float,
    plant: tuple[list[float], list[float]],
    *,
    hysteresis: object | None = None,
    feedforward: object | None = None,
    controller: dict[str, Any] | None = None,
    v_range: tuple[float, float] | None = None,
    max_slew_v_per_s: float | None = None,
    noise_rms: float = 0.0,
    seed: int = 0,
    stage: object | None = None,
    channel: int = 0,
    period_samples: int | None = None,
    delay_s: float = 0.0,
) -> LoopResult:
    """Run one configuration (see the module docstring).

    Parameters
    ----------
    reference : ndarray
        Desired displacement [µm], one value per sample.
    ts : float
        Sample period [s].
    plant : (num, den)
        Identified plant (V -> µm).
    hysteresis : model, optional
        Forward hysteresis model placed before the dynamics.
    feedforward : model, optional
        Inverse model (µm -> V) run on the reference.
    controller : dict, optional
        A ``controller`` artifact; without one the loop is open (feedforward only).
    v_range : (float, float), optional
        Amplifier range [V]; default the controller's (``extra.v_range``), else 0-150 V.
    max_slew_v_per_s : float, optional
        Largest |du/dt| of the drive [V/s]; default the controller's
        (``extra.max_slew_v_per_s``), else none. The law saturates to the slew-limited
        rails, as the exported controller does.
    noise_rms : float
        Sensor noise [µm].
    seed : int
    stage : StageSpec, optional
        Run the loop on this virtual stage (its own hysteresis, creep and dynamics)
        instead of the models: the closest a simulation gets to the bench.
    channel : int
        The stage's actuator.
    period_samples : int, optional
        The reference's period in samples, for repetitive control (its N).
    delay_s : float
        Dead time of the plant [s] (``tf.delay_s``): whole samples of delay line plus
        the exact ZOH sampling of the fractional part (see :mod:`piezoid.plant.delay`).
    """
    from piezoid.hysteresis.stepper import stepper

    v_range, max_slew_v_per_s = loop_limits(controller, v_range, max_slew_v_per_s)
    r = np.asarray(reference, dtype=np.float64).ravel()
    num, den = [float(v) for v in plant[0]], [float(v) for v in plant[1]]
    if hysteresis is not None:
        dc = num[-1] / den[-1]
        num = [v / dc for v in num]
    h_step = None
    # multirate (Zareinejad et al. 2009): plant and feedforward at Ts / nf, the feedback
    # sampled and held
    nf = _fast_factor(controller, feedforward)
    ts_f = ts / nf
    dp = DiscretePlant.from_tf(num, den, ts_f)
    if hysteresis is not None:
        h_step = stepper(hysteresis, ts_f)
    delayed = None
    if delay_s:
        from piezoid.plant.delay import DelayedPlant

        delayed = DelayedPlant(num, den, ts_f, delay_s)
    u_ff_fast = _feedforward(feedforward, r, ts, nf, v_range)
    u_ff = u_ff_fast[::nf]
    law = (
        None
        if controller is None
        else controller_law(
            controller,
            ts,
            v_range,
            with_feedforward=feedforward is not None,
            period_samples=period_samples,
            max_slew_v_per_s=max_slew_v_per_s,
        )
    )
    rdot = np.gradient(r, ts)
    rddot = np.gradient(rdot, ts)
    noise = np.random.default_rng(seed).standard_normal(r.size) * noise_rms
    x = np.zeros(dp.a.shape[0])
    y = np.empty_like(r)
    u = np.empty_like(r)
    a, b, c = dp.a, dp.b, dp.c
    lo, hi = v_range
    bench = None
    if stage is not None:
        from piezoid.stage import StageStepper

        bench = StageStepper(stage, 1.0 / ts_f, channel=channel, u0=v_range[0])
    stroke = 10.0 * max(float(np.ptp(r)), float(np.max(np.abs(r))), 1.0)
    if law is not None:
        # switched on as the exported controller is: bumpless from the stage at rest at
        # the amplifier minimum, its first output that drive
        law.start(bench.output() if bench is not None else float(c @ x), lo)
    packed = _packed_loop(dp, delayed, h_step, bench, law)
    if packed is not None:
        from piezoid._jit import kernels

        pv, hv, lv, wv = packed
        ff = np.ascontiguousarray(u_ff, dtype=np.float64)
        ff_fast = np.ascontiguousarray(u_ff_fast, dtype=np.float64)
        ok = kernels().simulate_loop(
            r, rdot, rddot, noise, ff, ff_fast, int(nf), float(lo), float(hi),
            pv, hv, lv, wv, float(stroke), y, u,
        )  # fmt: skip
        return LoopResult(np.arange(r.size) * ts, r, y, u, u_ff, bool(ok))
    bounded = True
    for k in range(r.size):
        # 1. measure (the dynamics are strictly proper: y does not depend on this sample's u)
        yk = bench.output() if bench is not None else float(c @ x)
        y[k] = yk
        # 2. the control law at Ts
        if law is None:
            uk = float(u_ff[k])
        else:
            uk = law(r[k], rdot[k], rddot[k], yk + noise[k], float(u_ff[k]))
        u[k] = uk
        # 3. the plant over one Ts: nf fast steps, feedback part held, feedforward updated
        u_fb = uk - float(u_ff[k])
        for j in range(k * nf, (k + 1) * nf):
            uj = uk if nf == 1 else min(max(float(u_ff_fast[j]) + u_fb, lo), hi)
            if bench is not None:
                bench.advance(uj)
            else:
                drive = h_step(uj) if h_step is not None else uj
                x = a @ x + b * drive if delayed is None else delayed.step(x, drive)
        if not np.isfinite(yk) or abs(yk) > stroke:
            bounded = False
            y[k:], u[k:] = np.nan, np.nan
            break
    return LoopResult(np.arange(r.size) * ts, r, y, u, u_ff, bounded)
