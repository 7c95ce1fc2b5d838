"""Open-loop check of a feedforward drive on a virtual stage."""

from __future__ import annotations

import numpy as np

from piezoid.metrics import loop_width, tracking_metrics
from piezoid.stage import StageSpec, simulate

__all__ = ["open_loop_check", "pose_open_loop"]


def open_loop_check(
    stage: StageSpec, reference: np.ndarray, drive: np.ndarray, fs_hz: float, *, seed: int = 0
) -> dict[str, float]:
    """Run a compensated drive and an uncompensated one through a stage and compare loops.

    The uncompensated drive maps the reference linearly onto the compensated drive's
    voltage range. Loop widths are relative to the output span (so the two runs compare
    even when their spans differ): ``width_before`` of displacement against the linear
    drive, ``width_after`` of displacement against the reference.

    Returns
    -------
    dict
        ``width_before_pct``, ``width_after_pct`` (% of span), ``loop_reduction_pct``,
        and the tracking metrics of the compensated run (µm).
    """
    r = np.asarray(reference, dtype=np.float64).ravel()
    u = np.asarray(drive, dtype=np.float64).ravel()
    span_r = float(np.ptp(r))
    if span_r > 0:
        u_lin = u.min() + (r - r.min()) * (float(np.ptp(u)) / span_r)
    else:
        u_lin = np.full_like(r, u.mean())
    # the first actuator of the stage (every actuator gets the same drive)
    y_comp = simulate(stage, u, fs_hz, seed=seed).y[:, 0]
    y_lin = simulate(stage, u_lin, fs_hz, seed=seed).y[:, 0]
    before = 100.0 * loop_width(u_lin, y_lin) / max(float(np.ptp(y_lin)), 1e-300)
    after = 100.0 * loop_width(r, y_comp) / max(float(np.ptp(y_comp)), 1e-300)
    reduction = 100.0 * (1.0 - after / before) if before > 0 else float("nan")
    # a reference without reversals has no loop: the widths are undefined (None, "n/a")
    out = {
        "width_before_pct": _defined(before),
        "width_after_pct": _defined(after),
        "loop_reduction_pct": _defined(reduction),
    }
    out.update(tracking_metrics(r, y_comp, u))
    return out


def _defined(value: float) -> float | None:
    """``value`` when it is finite, else None (a loop width of a reference without reversals)."""
    return float(value) if np.isfinite(value) else None


def pose_open_loop(
    stage: StageSpec,
    strokes: np.ndarray,
    drives: list[np.ndarray],
    fs_hz: float,
    names: list[str],
    *,
    l_mm: float,
    h_mm: float,
    seed: int = 0,
) -> dict[str, dict[str, float]]:
    """Run three feedforward drives through a three-actuator stage; errors per actuator and pose.

    Returns ``actuators_rmse_um`` (per actuator name) and ``pose_rmse`` (``dz_um``,
    ``theta_x_mrad``, ``theta_y_mrad``), after the first tenth of the run.
    """
    from piezoid.validate.pose import pose_errors

    res = simulate(stage, np.column_stack(drives), fs_hz, seed=seed)
    e = strokes - res.y
    skip = max(1, e.shape[0] // 10)
    per = {
        n: tracking_metrics(strokes[skip:, i], res.y[skip:, i])["rmse"] for i, n in enumerate(names)
    }
    ep = pose_errors(e, l_mm=l_mm, h_mm=h_mm)[skip:]
    rms = np.sqrt(np.mean(ep**2, axis=0))
    return {
        "actuators_rmse_um": per,
        "pose_rmse": {
            "dz_um": float(rms[0]),
            "theta_x_mrad": float(rms[1]),
            "theta_y_mrad": float(rms[2]),
        },
    }
