"""Closed-loop simulation at the log's sample period.

    reference r -> [inverse-hysteresis feedforward u_ff] -> u = sat(u_ff + u_fb)
      -> forward hysteresis model h = H[u] -> plant dynamics -> y -> + sensor noise
      -> controller (any ``controller`` artifact) -> u_fb

With a hysteresis model the plant's dynamics are normalised to unit DC gain (the
hysteresis model carries the static gain from volts to micrometres); without one the
identified plant is used as it is. The plant is discretised by ZOH; the controller runs
its stored difference equations (PAVPF, PVPF) or its discrete law (PID with
back-calculation, RC around the PID, SMC, backstepping).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid.design.discrete_plant import DiscretePlant
from piezoid.design.laws import controller_law

__all__ = ["LoopResult", "simulate_loop"]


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


def simulate_loop(
    reference: np.ndarray,
    ts: float,
    plant: tuple[list[float], list[float]],
    *,
    hysteresis: object | None = None,
    feedforward: object | None = None,
    controller: dict[str, Any] | None = None,
    v_range: tuple[float, float] = (0.0, 150.0),
    noise_rms: float = 0.0,
    seed: int = 0,
    stage: object | None = None,
    channel: int = 0,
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
    v_range : (float, float)
        Amplifier range [V].
    noise_rms : float
        Sensor noise [µm].
    seed : int
    stage : StageSpec, optional
        Run the loop on this virtual stage (its own hysteresis, creep and dynamics)
        instead of the models: the closest a simulation gets to the bench.
    delay_s : float
        Dead time of the plant [s] (``tf.delay_s``): whole samples of delay line plus
        the exact ZOH sampling of the fractional part (see :mod:`piezoid.plant.delay`).
    """
    from piezoid.hysteresis.stepper import stepper

    r = np.asarray(reference, dtype=np.float64).ravel()
    num, den = [float(v) for v in plant[0]], [float(v) for v in plant[1]]
    if hysteresis is not None:
        dc = num[-1] / den[-1]
        num = [v / dc for v in num]
        h_step = stepper(hysteresis, ts)
    else:
        h_step = None
    dp = DiscretePlant.from_tf(num, den, ts)
    delayed = None
    if delay_s:
        from piezoid.plant.delay import DelayedPlant

        delayed = DelayedPlant(num, den, ts, delay_s)
    u_ff = (
        np.zeros_like(r) if feedforward is None else np.clip(feedforward.predict(r, ts), *v_range)
    )
    law = None if controller is None else controller_law(controller, ts, v_range)
    rdot = np.gradient(r, ts)
    rddot = np.gradient(rdot, ts)
    noise = np.random.default_rng(seed).standard_normal(r.size) * noise_rms
    x = np.zeros(dp.a.shape[0])
    y = np.empty_like(r)
    u = np.empty_like(r)
    a, b, c = dp.a, dp.b, dp.c
    bench = None
    if stage is not None:
        from piezoid.stage import StageStepper

        bench = StageStepper(stage, 1.0 / ts, channel=channel, u0=v_range[0])
    stroke = 10.0 * max(float(np.ptp(r)), float(np.max(np.abs(r))), 1.0)
    bounded = True
    for k in range(r.size):
        yk = bench.output() if bench is not None else float(c @ x)
        y[k] = yk
        if law is None:
            uk = float(u_ff[k])
        else:
            uk = law(r[k], rdot[k], rddot[k], yk + noise[k], float(u_ff[k]))
        u[k] = uk
        if bench is not None:
            bench.advance(uk)
        else:
            drive = h_step(uk) if h_step is not None else uk
            x = a @ x + b * drive if delayed is None else delayed.step(x, drive)
        if not np.isfinite(yk) or abs(yk) > stroke:
            bounded = False
            y[k:], u[k:] = np.nan, np.nan
            break
    return LoopResult(np.arange(r.size) * ts, r, y, u, u_ff, bounded)
