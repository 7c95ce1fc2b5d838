"""Time-domain identification: step-response time constants and log-decrement damping."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezoid.errors import DataError

__all__ = ["StepInfo", "log_decrement", "step_responses"]


@dataclass(frozen=True)
class StepInfo:
    """One step of the input and the response to it.

    Attributes
    ----------
    t_step : float
        Time of the step [s].
    u_from, u_to : float
        Input before and after [V].
    y_from, y_to : float
        Output before the step and settled after it (mean of the last fifth of the hold).
    time_constant : float
        Time to cover 63.2 % of the output change [s] (the first crossing).
    overshoot_pct : float
        Peak beyond the settled value, in % of the change.
    """

    t_step: float
    u_from: float
    u_to: float
    y_from: float
    y_to: float
    time_constant: float
    overshoot_pct: float


def step_responses(
    t: np.ndarray, u: np.ndarray, y: np.ndarray, *, min_jump: float | None = None
) -> list[StepInfo]:
    """Time constant and overshoot of every input step (one per working point).

    Parameters
    ----------
    t, u, y : ndarray, shape (n,)
        Time [s], input [V], output [µm] of a step log.
    min_jump : float, optional
        Smallest input jump counted as a step (default 5 % of the input span).

    Raises
    ------
    DataError
        When the input has no step.
    """
    t, u, y = (np.asarray(a, dtype=np.float64).ravel() for a in (t, u, y))
    jump = np.abs(np.diff(u))
    thr = 0.05 * float(np.ptp(u)) if min_jump is None else min_jump
    idx = np.flatnonzero(jump > thr) + 1
    if idx.size == 0:
        raise DataError("the input has no step larger than the threshold")
    bounds = np.concatenate([idx, [u.size]])
    out = []
    for k, start in enumerate(idx):
        stop = int(bounds[k + 1])
        seg_y = y[start:stop]
        if seg_y.size < 10:
            continue
        tail = seg_y[-max(seg_y.size // 5, 1) :]
        y0 = float(np.mean(y[max(start - 10, 0) : start]))
        y1 = float(np.mean(tail))
        change = y1 - y0
        if change == 0:
            continue
        frac = (seg_y - y0) / change
        hit = np.flatnonzero(frac >= 1 - np.exp(-1))
        tau = float(t[start + hit[0]] - t[start - 1]) if hit.size else float("nan")
        over = 100.0 * float(np.max(frac) - 1.0)
        out.append(
            StepInfo(float(t[start]), float(u[start - 1]), float(u[start]), y0, y1, tau, over)
        )
    return out


def log_decrement(x: np.ndarray, dt: float) -> dict[str, float]:
    """Damping and frequency of a decaying oscillation by the logarithmic decrement.

    ``x`` is the ringing about its final value (e.g. a step response minus the settled
    value). With the ratio r of successive positive peaks (the mean of ln r over the
    peaks found) and their period T_im: ``ξ = ln r / sqrt(4π² + ln² r)`` (Li et al. 2019,
    appendix); the damped frequency is ``1 / T_im`` and the natural frequency
    ``1 / (T_im sqrt(1 - ξ²))``. Li et al. 2019 writes ``1 / (T_im sqrt(1 - 2ξ²))``, the
    resonance-peak frequency; both are returned.

    Raises
    ------
    DataError
        When fewer than two decaying peaks are found.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    peaks = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]) & (x[1:-1] > 0)) + 1
    if peaks.size < 2:
        raise DataError("fewer than two oscillation peaks: cannot estimate a decrement")
    # keep the peaks while they decay and stand clear of the noise
    vals = x[peaks]
    keep = [0]
    for k in range(1, peaks.size):
        if vals[k] < vals[keep[-1]] and vals[k] > 0.05 * vals[0]:
            keep.append(k)
        else:
            break
    if len(keep) < 2:
        raise DataError("the oscillation does not decay over two peaks")
    pk, pv = peaks[keep], vals[keep]
    delta = float(np.mean(np.log(pv[:-1] / pv[1:])))
    period = float(np.mean(np.diff(pk))) * dt
    xi = delta / np.sqrt(4 * np.pi**2 + delta**2)
    return {
        "xi": xi,
        "period_s": period,
        "damped_freq_hz": 1.0 / period,
        "natural_freq_hz": 1.0 / (period * np.sqrt(1 - xi**2)),
        "li2019_freq_hz": 1.0 / (period * np.sqrt(1 - 2 * xi**2)),
        "n_peaks": len(keep),
    }
