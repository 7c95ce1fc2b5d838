"""A small discrete-time plant simulator for the designs' own checks.

The plant (num, den) is discretised by ZOH at the sample period and stepped one
sample at a time, so any control law (saturation, switching terms) can close the loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from piezoid.design.bumpless import law_pack

__all__ = ["DiscretePlant", "run_law_loop", "run_loop", "sine_test"]


@dataclass
class DiscretePlant:
    """State-space ZOH discretisation of a proper transfer function."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: float
    dc: float

    @classmethod
    def from_tf(cls, num: list[float], den: list[float], ts: float) -> DiscretePlant:
        from scipy.signal import cont2discrete, tf2ss

        a, b, c, d = tf2ss(np.asarray(num, float), np.asarray(den, float))
        ad, bd, cd, dd, _ = cont2discrete((a, b, c, d), ts, method="zoh")
        den0 = float(den[-1])
        dc = float(num[-1]) / den0 if den0 != 0 else float("inf")
        return cls(ad, bd[:, 0], cd[0], float(dd[0, 0]), dc)

    @classmethod
    def from_tf_delayed(
        cls, num: list[float], den: list[float], ts: float, delay_s: float
    ) -> DiscretePlant:
        """The exact ZOH sampling of ``num/den · e^(-sτ)``, the delay line as extra states.

        See :class:`piezoid.plant.delay.DelayedPlant`; without a delay, :meth:`from_tf`.
        """
        if not delay_s:
            return cls.from_tf(num, den, ts)
        from piezoid.plant.delay import DelayedPlant

        a, b, c, d = DelayedPlant(num, den, ts, delay_s).as_state_space()
        den0 = float(den[-1])
        dc = float(num[-1]) / den0 if den0 != 0 else float("inf")
        return cls(a, b[:, 0], c[0], float(d[0, 0]), dc)

    def steady_state(self, u0: float) -> np.ndarray:
        """The state at rest under a constant input."""
        n = self.a.shape[0]
        return np.linalg.solve(np.eye(n) - self.a, self.b * u0)


def run_loop(
    plant: DiscretePlant,
    law: Callable[[int, float], float],
    n: int,
    *,
    u0: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Close a loop for n samples: at sample k, ``u = law(k, y)``, then the plant moves.

    Returns the measured outputs y and the inputs u (both length n). The plant starts
    at rest under ``u0``.
    """
    x = plant.steady_state(u0)
    ys = np.empty(n)
    us = np.empty(n)
    a, b, c = plant.a, plant.b, plant.c
    for k in range(n):
        y = float(c @ x)
        u = law(k, y)
        y += plant.d * u
        ys[k], us[k] = y, u
        x = a @ x + b * u
        if not np.isfinite(y) or abs(y) > 1e12:
            ys[k:], us[k:] = np.inf, np.inf
            break
    return ys, us


def run_law_loop(
    plant: DiscretePlant,
    law: Callable[..., float],
    r: np.ndarray,
    rdot: np.ndarray,
    rddot: np.ndarray,
    *,
    noise: np.ndarray | None = None,
    u_ff: np.ndarray | None = None,
    offset: float = 0.0,
    u0: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`run_loop` with ``u = offset + law(r, rdot, rddot, y + noise, u_ff)`` at sample k.

    ``law`` is a per-sample law of :func:`piezoid.design.laws.controller_law`; it runs
    compiled (:mod:`piezoid.kernels`) when it can, else in Python with the same numbers.
    ``noise`` [µm] and ``u_ff`` [V] default to zeros; ``offset`` [V] is added after the
    law's saturation. Returns (y, u), as :func:`run_loop`.
    """
    from piezoid._jit import enabled

    n = r.size
    nz = np.zeros(n) if noise is None else np.ascontiguousarray(noise, dtype=np.float64)
    ff = np.zeros(n) if u_ff is None else np.ascontiguousarray(u_ff, dtype=np.float64)
    packed = law_pack(law) if enabled() else None
    if packed is None:
        return run_loop(
            plant,
            lambda k, y: offset + law(r[k], rdot[k], rddot[k], y + nz[k], ff[k]),
            n,
            u0=u0,
        )
    from piezoid._jit import kernels

    m = plant.a.shape[0]
    pv = np.concatenate(
        [[0.0, m, 0.0, 0.0], plant.a.ravel(), plant.b, np.zeros(m), plant.c, plant.steady_state(u0)]
    )
    ys, us = np.empty(n), np.empty(n)
    refs = [np.ascontiguousarray(v, dtype=np.float64) for v in (r, rdot, rddot)]
    lv, wv = packed
    kernels().run_loop(pv, float(plant.d), lv, wv, *refs, nz, ff, float(offset), ys, us)
    return ys, us


def sine_test(
    full_plant: tuple[list[float], list[float]], ts: float, v_range: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Open-loop response of the plant to a full-range 5 Hz sine over 0.6 s.

    Used to bound what a reduced model leaves out. Returns t [s], u [V] and y [µm]
    with the first 0.2 s (the start-up transient) dropped.
    """
    plant = DiscretePlant.from_tf(*full_plant, ts)
    t = np.arange(int(0.6 / ts)) * ts
    mid, half = 0.5 * (v_range[0] + v_range[1]), 0.5 * (v_range[1] - v_range[0])
    u = mid - half * np.cos(2 * np.pi * 5 * t)
    x = plant.steady_state(u[0])
    y = np.empty_like(u)
    for k, uk in enumerate(u):
        y[k] = plant.c @ x + plant.d * uk
        x = plant.a @ x + plant.b * uk
    keep = t > 0.2
    return t[keep], u[keep], y[keep]
