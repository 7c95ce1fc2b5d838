"""Margins of the sampled loop: frequency responses at z = e^(jωT), crossovers, encirclements.

The loop a real-time target runs is the sampled controller ``C(z)`` (the discretised
blocks) times the ZOH-sampled plant with its dead time ``P(z)``
(:mod:`piezoid.plant.delay`, exact). Its margins are read on ``z = e^(jωT)`` for
``0 < ω < π/T``: gain margin at the phase crossovers (phase -180° mod 360°), phase
margin at the gain crossovers (|L| = 1), the sensitivity peak ``max |1/(1 + L)|``, and
the closed loop's stability by the argument principle (Nyquist): with ``P`` open-loop
poles outside the unit circle and ``n`` at z = 1 (integrators, the contour indented
around them), the number of closed-loop poles outside is

    Z = P + n/2 - Δ/π,      Δ = change of arg(1 + L(e^(jωT))) for ω from 0+ to π/T,

so the loop is stable when Z = 0. These functions take any complex response on a grid,
so the same code reads the model's loop and the loop on measured points
(:mod:`piezoid.design.measured`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "LoopFigures",
    "MarginCriteria",
    "ModelLoop",
    "block_response",
    "controller_response",
    "loop_figures",
    "loop_pole_counts",
    "model_grid",
    "plant_response",
]


@dataclass(frozen=True)
class MarginCriteria:
    """Acceptance limits: GM >= ``min_gain_margin_db`` [dB], PM >= ``min_phase_margin_deg`` [°]."""

    min_gain_margin_db: float = 6.0
    min_phase_margin_deg: float = 45.0

    def as_dict(self) -> dict[str, float]:
        """The limits as artifact fields."""
        return {
            "min_gain_margin_db": float(self.min_gain_margin_db),
            "min_phase_margin_deg": float(self.min_phase_margin_deg),
        }


@dataclass(frozen=True)
class LoopFigures:
    """Margins of a loop response.

    Attributes
    ----------
    gain_margin_db : float
        At the phase crossover whose |L| is nearest 1 (negative when |L| > 1 there);
        ``inf`` without a phase crossover.
    phase_crossover_hz : float or None
    phase_margin_deg : float
        The smallest over the gain crossovers of the angle between L and -1 there
        (0..180°, whichever side of -1 L passes; :attr:`stable` says whether the loop
        is stable); ``inf`` without a gain crossover.
    gain_crossover_hz : float or None
    sensitivity_peak_db : float
        ``max 20 log10 |1/(1 + L)|`` on the grid.
    sensitivity_peak_hz : float
    unstable_poles : int
        Closed-loop poles outside the unit circle by the argument principle.
    encirclements : int
        Counter-clockwise encirclements of -1 by L over the whole contour.
    """

    gain_margin_db: float
    phase_crossover_hz: float | None
    phase_margin_deg: float
    gain_crossover_hz: float | None
    sensitivity_peak_db: float
    sensitivity_peak_hz: float
    unstable_poles: int
    encirclements: int

    @property
    def stable(self) -> bool:
        """No closed-loop pole outside the unit circle."""
        return self.unstable_poles == 0

    def meets(self, criteria: MarginCriteria) -> bool:
        """Stable with both margins at or above the limits."""
        return bool(
            self.stable
            and self.gain_margin_db >= criteria.min_gain_margin_db
            and self.phase_margin_deg >= criteria.min_phase_margin_deg
        )

    def shortfalls(self, criteria: MarginCriteria) -> list[str]:
        """What fails the criteria, one phrase each (empty when :meth:`meets`)."""
        out = []
        if not self.stable:
            out.append(f"unstable ({self.unstable_poles} closed-loop poles outside |z| = 1)")
        if self.gain_margin_db < criteria.min_gain_margin_db:
            out.append(f"GM {self.gain_margin_db:.3g} dB < {criteria.min_gain_margin_db:g} dB")
        if self.phase_margin_deg < criteria.min_phase_margin_deg:
            out.append(
                f"PM {self.phase_margin_deg:.3g} deg < {criteria.min_phase_margin_deg:g} deg"
            )
        return out

    def as_dict(self) -> dict[str, Any]:
        """Artifact fields (``None`` for an absent crossover instead of ``inf``)."""

        def fin(v: float) -> float | None:
            return float(v) if np.isfinite(v) else None

        return {
            "gain_margin_db": fin(self.gain_margin_db),
            "phase_crossover_hz": self.phase_crossover_hz,
            "phase_margin_deg": fin(self.phase_margin_deg),
            "gain_crossover_hz": self.gain_crossover_hz,
            "sensitivity_peak_db": fin(self.sensitivity_peak_db),
            "sensitivity_peak_hz": self.sensitivity_peak_hz,
            "unstable_poles": int(self.unstable_poles),
            "encirclements": int(self.encirclements),
            "stable": self.stable,
        }


def block_response(num: Any, den: Any, ts: float, method: str, omega: np.ndarray) -> np.ndarray:
    """A continuous block discretised by ``method`` (tustin, zoh), at z = e^(jωT).

    Tustin maps s to (2/T)(z - 1)/(z + 1), so on the unit circle it is the continuous
    block at the warped frequency ``s = j (2/T) tan(ωT/2)``: no coefficients needed.
    """
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    if method == "tustin":
        s = 1j * (2.0 / ts) * np.tan(0.5 * omega * ts)
        return np.polyval(num, s) / np.polyval(den, s)
    import control

    d = control.sample_system(control.tf(num.tolist(), den.tolist()), ts, method=method)
    z = np.exp(1j * omega * ts)
    b = np.atleast_1d(np.squeeze(d.num[0][0])).astype(float)
    a = np.atleast_1d(np.squeeze(d.den[0][0])).astype(float)
    return np.polyval(b, z) / np.polyval(a, z)


def controller_response(
    loop: str,
    blocks: dict[str, tuple[list[float], list[float]]],
    ts: float,
    method: str,
    omega: np.ndarray,
) -> np.ndarray:
    """``K(z)`` with ``L = P K``: C (unity), C H (filtered) or Ct - Cd (damping)."""
    names = list(blocks)

    def r(name: str) -> np.ndarray:
        return block_response(*blocks[name], ts, method, omega)

    if loop == "unity":
        return r("C")
    if loop == "filtered":
        return r("C") * r("H")
    cd_name, ct_name = names[:2]
    return r(ct_name) - r(cd_name)


def plant_response(num: Any, den: Any, ts: float, delay_s: float, omega: np.ndarray) -> np.ndarray:
    """``num/den · e^(-sτ)`` sampled exactly by ZOH, at z = e^(jωT) [output per input]."""
    from piezoid.plant.delay import DelayedPlant

    dp = DelayedPlant(num, den, ts, delay_s)
    z = np.exp(1j * np.asarray(omega, dtype=float) * ts)
    n = dp.a.shape[0]
    if n == 0:
        return dp.d_feed * z ** (-dp.samples)
    zi = z[:, None, None] * np.eye(n)[None] - dp.a[None]
    rhs = dp.b0[None, :] + dp.b1[None, :] / z[:, None]
    x = np.linalg.solve(zi, rhs[..., None])[..., 0]
    return (x @ dp.c + dp.d_feed) * z ** (-dp.samples)


def loop_pole_counts(
    blocks: dict[str, tuple[list[float], list[float]]], plant_den: Any
) -> tuple[int, int]:
    """(poles with Re > 0, poles at s = 0) of the loop's blocks and plant.

    Tustin and ZOH both map Re s > 0 outside the unit circle and s = 0 to z = 1, so the
    continuous poles give the sampled loop's counts.
    """
    outside = at_one = 0
    dens = [np.asarray(d, dtype=float) for _, d in blocks.values()] + [
        np.asarray(plant_den, dtype=float)
    ]
    for d in dens:
        roots = np.roots(d) if d.size > 1 else np.array([])
        scale = max(1.0, float(np.max(np.abs(roots)))) if roots.size else 1.0
        for p in roots:
            if abs(p) <= 1e-9 * scale:
                at_one += 1
            elif p.real > 0:
                outside += 1
    return outside, at_one


def model_grid(ts: float, poles: Any, n: int = 1500) -> np.ndarray:
    """Frequencies [rad/s] for a sampled loop: log grid to π/T, dense near light poles."""
    nyq = np.pi / ts
    roots = np.asarray(poles, dtype=complex)
    mags = np.abs(roots[np.abs(roots) > 0])
    lo = min(1e-4 * nyq, 1e-2 * float(mags.min())) if mags.size else 1e-4 * nyq
    parts = [np.geomspace(lo, nyq * (1 - 1e-9), n)]
    for p in roots:
        wn = abs(p)
        if wn <= 0 or p.imag <= 0:
            continue
        zeta = -p.real / wn
        if 0 < zeta < 0.3:
            parts.append(wn * (1 + zeta * np.linspace(-10, 10, 41)))
    w = np.unique(np.concatenate(parts))
    return w[(w > 0) & (w < nyq)]


def _crossings(x: np.ndarray, level: float) -> np.ndarray:
    """Fractional indices where x crosses ``level`` (linear between samples)."""
    d = x - level
    k = np.flatnonzero((d[:-1] == 0) | (np.sign(d[:-1]) != np.sign(d[1:])))
    k = k[d[k] != d[k + 1]] if k.size else k
    return k + d[k] / (d[k] - d[k + 1])


def _at(x: np.ndarray, fi: float) -> float:
    k = min(int(np.floor(fi)), x.size - 2)
    t = fi - k
    return float((1 - t) * x[k] + t * x[k + 1])


def loop_figures(
    omega: np.ndarray, loop: np.ndarray, *, outside: int = 0, at_one: int = 0
) -> LoopFigures:
    """Margins, sensitivity peak and stability of a loop response on an increasing grid.

    Parameters
    ----------
    omega : ndarray
        Frequencies [rad/s], increasing, in (0, π/T).
    loop : ndarray of complex
        L(e^(jωT)) on that grid (dense enough that its phase moves little between points).
    outside, at_one : int
        Open-loop poles outside the unit circle and at z = 1 (:func:`loop_pole_counts`).
    """
    logw = np.log(omega)
    mag_db = 20 * np.log10(np.maximum(np.abs(loop), 1e-300))
    ph = np.degrees(np.unwrap(np.angle(loop)))
    # phase crossovers: ph = -180 - 360 k
    gm, f_gm = np.inf, None
    q = (ph + 180.0) / 360.0
    for k in np.flatnonzero(np.diff(np.floor(q)) != 0):
        level = 360.0 * max(np.floor(q[k]), np.floor(q[k + 1])) - 180.0
        t = (level - ph[k]) / (ph[k + 1] - ph[k])
        g = -float((1 - t) * mag_db[k] + t * mag_db[k + 1])
        if abs(g) < abs(gm):
            gm = g
            f_gm = float(np.exp((1 - t) * logw[k] + t * logw[k + 1]) / (2 * np.pi))
    pm, f_pm = np.inf, None
    for fi in _crossings(mag_db, 0.0):
        # the angle between L and -1 at |L| = 1, whichever side L passes
        p = 180.0 - abs((_at(ph, fi) + 180.0) % 360.0 - 180.0)
        if p < pm:
            pm = float(p)
            f_pm = float(np.exp(_at(logw, fi)) / (2 * np.pi))
    sens = -20 * np.log10(np.maximum(np.abs(1 + loop), 1e-300))
    ks = int(np.argmax(sens))
    delta = float(np.diff(np.unwrap(np.angle(1 + loop))).sum())
    z = outside + 0.5 * at_one - delta / np.pi
    unstable = max(0, round(z))
    enc = round((2 * delta + np.pi * at_one) / (2 * np.pi))
    return LoopFigures(
        gain_margin_db=gm,
        phase_crossover_hz=f_gm,
        phase_margin_deg=pm,
        gain_crossover_hz=f_pm,
        sensitivity_peak_db=float(sens[ks]),
        sensitivity_peak_hz=float(omega[ks] / (2 * np.pi)),
        unstable_poles=int(unstable),
        encirclements=int(enc),
    )


class ModelLoop:
    """The sampled full plant with its dead time, prepared once for checking many designs.

    Parameters
    ----------
    plant : (num, den)
        Identified rational part (s in rad/s).
    delay_s : float
        Dead time [s], sampled exactly.
    ts : float
        Sample period [s].
    """

    def __init__(self, plant: tuple[list[float], list[float]], delay_s: float, ts: float) -> None:
        num, den = plant
        self.omega = model_grid(ts, np.roots(den))
        self.response = plant_response(num, den, ts, delay_s, self.omega)
        self.ts, self.plant_den, self.delay_s = ts, den, float(delay_s)

    def figures(
        self, design_loop: str, blocks: dict[str, tuple[list[float], list[float]]], method: str
    ) -> LoopFigures:
        """Margins, sensitivity peak and stability of the sampled loop of a design."""
        k = controller_response(design_loop, blocks, self.ts, method, self.omega)
        outside, at_one = loop_pole_counts(blocks, self.plant_den)
        return loop_figures(self.omega, k * self.response, outside=outside, at_one=at_one)
