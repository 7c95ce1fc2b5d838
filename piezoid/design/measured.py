"""A design checked on the measured frequency response, not only on the fitted model.

The loop on the data is the sampled controller ``K(e^(jωT))`` (:mod:`piezoid.design.sampled`)
times the measured response ``h(jω)``, times the hold ``(1 - e^(-jωT))/(jωT)`` and the
plant's dead time ``e^(-jωτ)`` only where the measurement does not already carry them
(``carries``: an FRF measured through the loop's own converters carries both). Aliasing
of the sampled plant is neglected (the plant rolls off well below π/T).

Between two measured points the loop is read on the model, corrected by the measured /
model ratio interpolated in log-magnitude and phase over log-frequency; below the first
and above the last point, the ratio is held at its end value. The margins then come
from :func:`piezoid.design.sampled.loop_figures`. Where the loop's phase moves by more
than :data:`PHASE_STEP_DEG` between the two measured points around a crossover, the
margin there is interpolated, and the points either side bound what it could be.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid.design.sampled import (
    LoopFigures,
    controller_response,
    loop_figures,
    loop_pole_counts,
    model_grid,
)
from piezoid.errors import ParameterError

__all__ = ["CARRIES", "PHASE_STEP_DEG", "MeasuredCheck", "MeasuredLoop", "frf_of_plant"]

#: What an FRF already contains of the sampled loop: the hold, the dead time, both, none.
CARRIES = ("both", "hold", "delay", "none")
#: A crossover between measured points whose loop phase differs by more is interpolated.
PHASE_STEP_DEG = 30.0
#: Sub-points per interval between measured points.
_SUB = 12


@dataclass(frozen=True)
class MeasuredCheck:
    """The loop on measured points.

    Attributes
    ----------
    figures : LoopFigures
    n_points : int
        Measured points used (those below the Nyquist frequency).
    band_hz : (float, float)
        First and last measured frequency used [Hz].
    carries : str
        One of :data:`CARRIES`.
    added_delay_s : float
        Dead time added to the measured points [s].
    notes : list of str
        Interpolated margins with their bounds; crossovers outside the measured band.
    bounds : dict
        ``gain_margin_db`` / ``phase_margin_deg`` -> [low, high] from the measured
        points either side of an interpolated crossover.
    """

    figures: LoopFigures
    n_points: int
    band_hz: tuple[float, float]
    carries: str
    added_delay_s: float
    notes: tuple[str, ...]
    bounds: dict[str, list[float]]

    def as_dict(self) -> dict[str, Any]:
        """Artifact fields."""
        return {
            **self.figures.as_dict(),
            "n_points": self.n_points,
            "band_hz": list(self.band_hz),
            "frf_carries": self.carries,
            "added_delay_s": self.added_delay_s,
            "notes": list(self.notes),
            "bounds": self.bounds,
        }


def frf_of_plant(doc: dict[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """(freq_hz, h) measured: the whole measured range when stored, else the fitted FRF."""
    src = doc.get("measured_frf") or doc.get("frf")
    if not isinstance(src, dict) or len(src.get("freq_hz", [])) < 2:
        return None
    f = np.asarray(src["freq_hz"], dtype=float)
    h = np.asarray(src["re"], dtype=float) + 1j * np.asarray(src["im"], dtype=float)
    return f, h


def _interp_ratio(logw: np.ndarray, logw_pts: np.ndarray, ratio: np.ndarray) -> np.ndarray:
    lm = np.interp(logw, logw_pts, np.log(np.abs(ratio)))
    ph = np.interp(logw, logw_pts, np.unwrap(np.angle(ratio)))
    return np.exp(lm + 1j * ph)


class MeasuredLoop:
    """The measured points of a plant, prepared once for checking many designs.

    Parameters
    ----------
    plant : (num, den)
        The fitted rational part (interpolation between points, extension beyond them).
    delay_s : float
        The fitted dead time [s]; added to the points when they do not carry it.
    freq_hz, h : ndarray
        Measured frequencies [Hz] and response (output per input).
    ts : float
        Sample period [s].
    carries : str
        What the measurement carries of the sampled loop (:data:`CARRIES`).

    Raises
    ------
    ParameterError
        ``carries`` unknown, or fewer than two measured points below the Nyquist frequency.
    """

    def __init__(
        self,
        plant: tuple[list[float], list[float]],
        delay_s: float,
        freq_hz: np.ndarray,
        h: np.ndarray,
        ts: float,
        *,
        carries: str = "both",
    ) -> None:
        if carries not in CARRIES:
            raise ParameterError(
                f"--frf-carries must be one of {', '.join(CARRIES)}, got {carries!r}"
            )
        nyq = np.pi / ts
        w_pts = 2 * np.pi * np.asarray(freq_hz, dtype=float)
        h = np.asarray(h, dtype=complex)
        keep = (w_pts > 0) & (w_pts < nyq) & np.isfinite(h) & (np.abs(h) > 0)
        w_pts, h = w_pts[keep], h[keep]
        order = np.argsort(w_pts)
        w_pts, h = w_pts[order], h[order]
        w_pts, first = np.unique(w_pts, return_index=True)
        h = h[first]
        if w_pts.size < 2:
            raise ParameterError(
                "the measured FRF has fewer than two points below the Nyquist frequency "
                f"({nyq / (2 * np.pi):.4g} Hz)"
            )
        num, den = plant
        inner = [
            np.exp(np.linspace(a, b, _SUB + 1)[1:-1])
            for a, b in zip(np.log(w_pts[:-1]), np.log(w_pts[1:]), strict=True)
        ]
        grid = model_grid(ts, np.roots(den))
        w = np.unique(
            np.concatenate([grid[grid < w_pts[0]], w_pts, *inner, grid[grid > w_pts[-1]]])
        )

        def model(om: np.ndarray) -> np.ndarray:
            s = 1j * om
            return np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * delay_s)

        g = model(w) * _interp_ratio(np.log(w), np.log(w_pts), h / model(w_pts))
        idx = np.searchsorted(w, w_pts)
        g[idx] = h  # exactly the measured values at the points
        if carries in ("delay", "none"):  # the hold is not in the data
            x = 1j * w * ts
            g = g * (1 - np.exp(-x)) / x
        self.added_delay_s = 0.0
        if carries in ("hold", "none") and delay_s:
            g = g * np.exp(-1j * w * delay_s)
            self.added_delay_s = float(delay_s)
        self.omega, self.response, self.points, self.index = w, g, w_pts, idx
        self.ts, self.carries, self.plant_den = ts, carries, den

    def check(
        self, design_loop: str, blocks: dict[str, tuple[list[float], list[float]]], method: str
    ) -> MeasuredCheck:
        """Margins, sensitivity peak and Nyquist stability of a design on these points.

        ``design_loop`` and ``blocks`` as in :class:`~piezoid.design.common.Design`;
        ``method`` the blocks' discretisation (tustin, zoh).
        """
        w = self.omega
        loop = controller_response(design_loop, blocks, self.ts, method, w) * self.response
        outside, at_one = loop_pole_counts(blocks, self.plant_den)
        fig = loop_figures(w, loop, outside=outside, at_one=at_one)
        notes, bounds = _interpolation_notes(fig, w, loop, self.points, self.index)
        return MeasuredCheck(
            figures=fig,
            n_points=int(self.points.size),
            band_hz=(
                float(self.points[0] / (2 * np.pi)),
                float(self.points[-1] / (2 * np.pi)),
            ),
            carries=self.carries,
            added_delay_s=self.added_delay_s,
            notes=tuple(notes),
            bounds=bounds,
        )


def _interpolation_notes(
    fig: LoopFigures, w: np.ndarray, loop: np.ndarray, w_pts: np.ndarray, idx: np.ndarray
) -> tuple[list[str], dict[str, list[float]]]:
    notes: list[str] = []
    bounds: dict[str, list[float]] = {}
    ph = np.degrees(np.unwrap(np.angle(loop)))
    mag_db = 20 * np.log10(np.maximum(np.abs(loop), 1e-300))
    for key, f_hz, value, unit in (
        ("phase_margin_deg", fig.gain_crossover_hz, fig.phase_margin_deg, "deg"),
        ("gain_margin_db", fig.phase_crossover_hz, fig.gain_margin_db, "dB"),
    ):
        if f_hz is None:
            continue
        wc = 2 * np.pi * f_hz
        what = "phase margin" if key == "phase_margin_deg" else "gain margin"
        if wc < w_pts[0] or wc > w_pts[-1]:
            notes.append(
                f"{what} {value:.3g} {unit} at {f_hz:.4g} Hz lies outside the measured band "
                f"({w_pts[0] / (2 * np.pi):.4g}-{w_pts[-1] / (2 * np.pi):.4g} Hz): read on "
                "the model"
            )
            continue
        k = int(np.clip(np.searchsorted(w_pts, wc) - 1, 0, w_pts.size - 2))
        a, b = idx[k], idx[k + 1]
        step = abs(ph[b] - ph[a])
        if step <= PHASE_STEP_DEG:
            continue
        if key == "phase_margin_deg":
            ends = [180.0 - abs((ph[i] + 180.0) % 360.0 - 180.0) for i in (a, b)]
        else:
            ends = [-float(mag_db[i]) for i in (a, b)]
        lo, hi = min(*ends, value), max(*ends, value)
        bounds[key] = [float(lo), float(hi)]
        notes.append(
            f"{what} {value:.3g} {unit} at {f_hz:.4g} Hz is interpolated: the loop's phase "
            f"moves {step:.0f} deg between the measured points at {w_pts[k] / (2 * np.pi):.4g} "
            f"and {w_pts[k + 1] / (2 * np.pi):.4g} Hz; those points give {lo:.3g} to {hi:.3g} "
            f"{unit} (it could differ by up to {max(value - lo, hi - value):.3g} {unit})"
        )
    return notes, bounds
