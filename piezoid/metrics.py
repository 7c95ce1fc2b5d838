"""Error metrics of fits and of tracking, and the hysteresis-loop width.

Tracking metrics as Li et al. 2019 and del Rio et al. 2025 define them.

``e = reference - output`` throughout (002: ``e_i = x_d(i) - x(i)``). All metrics are
in the unit of the signals (µm for displacement) unless stated otherwise.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fit_metrics", "loop_width", "tracking_metrics"]


def _pair(reference: np.ndarray, output: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = np.asarray(reference, dtype=np.float64).ravel()
    y = np.asarray(output, dtype=np.float64).ravel()
    if r.shape != y.shape or r.size == 0:
        raise ValueError(
            f"reference and output must have the same nonzero length, got {r.size}, {y.size}"
        )
    return r, y


def fit_metrics(measured: np.ndarray, model: np.ndarray) -> dict[str, float]:
    """How well a model output matches a measured signal.

    Returns
    -------
    dict
        ``rmse``, ``max_error`` (absolute, unit of the signal), ``rmse_pct`` and
        ``max_error_pct`` (in % of the measured span max - min), ``r2`` (coefficient of
        determination) and ``n``.
    """
    m, y = _pair(measured, model)
    e = m - y
    span = float(m.max() - m.min())
    rmse = float(np.sqrt(np.mean(e**2)))
    emax = float(np.max(np.abs(e)))
    ss_tot = float(np.sum((m - m.mean()) ** 2))
    return {
        "rmse": rmse,
        "max_error": emax,
        "rmse_pct": 100.0 * rmse / span if span > 0 else float("nan"),
        "max_error_pct": 100.0 * emax / span if span > 0 else float("nan"),
        "r2": 1.0 - float(np.sum(e**2)) / ss_tot if ss_tot > 0 else float("nan"),
        "n": int(m.size),
    }


def tracking_metrics(
    reference: np.ndarray, output: np.ndarray, control: np.ndarray | None = None
) -> dict[str, float]:
    """Tracking-error metrics of Li et al. 2019 and del Rio et al. 2025.

    Returns
    -------
    dict
        ``e_ma`` = max|e|; ``rmse``; ``e_MA`` = mean(e) (signed); ``e_MSD`` = standard
        deviation of e; ``e_mr`` = e_ma / max|reference| (a fraction); ``IAE`` = mean|e|
        (del Rio et al. 2025 Eq. 18 divides by n, so it is a mean, not a time integral);
        ``RRMSE`` = 100 sqrt(Σe² / Σref²) [%]; ``IAU`` = mean|u| when ``control`` is given.
    """
    r, y = _pair(reference, output)
    e = r - y
    e_ma = float(np.max(np.abs(e)))
    e_mean = float(np.mean(e))
    ref_max = float(np.max(np.abs(r)))
    ref_ss = float(np.sum(r**2))
    out = {
        "e_ma": e_ma,
        "rmse": float(np.sqrt(np.mean(e**2))),
        "e_MA": e_mean,
        "e_MSD": float(np.sqrt(np.mean((e - e_mean) ** 2))),
        "e_mr": e_ma / ref_max if ref_max > 0 else float("nan"),
        "IAE": float(np.mean(np.abs(e))),
        "RRMSE": 100.0 * float(np.sqrt(np.sum(e**2) / ref_ss)) if ref_ss > 0 else float("nan"),
    }
    if control is not None:
        out["IAU"] = float(np.mean(np.abs(np.asarray(control, dtype=np.float64))))
    return out


def loop_width(x: np.ndarray, y: np.ndarray, n_levels: int = 50) -> float:
    """Largest vertical width of a hysteresis loop, max over x of (y on one branch - other).

    The samples are split into rising and falling branches of ``x``; each branch is
    interpolated on ``n_levels`` levels inside the range both branches cover and the
    largest |difference| is returned (unit of y). Returns 0 for a single-valued curve
    and NaN when there is no reversal.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    dx = np.diff(x)
    up, down = dx > 0, dx < 0
    if not up.any() or not down.any():
        return float("nan")
    xm = 0.5 * (x[1:] + x[:-1])
    lo = max(xm[up].min(), xm[down].min())
    hi = min(xm[up].max(), xm[down].max())
    if not hi > lo:
        return float("nan")
    levels = np.linspace(lo, hi, n_levels + 2)[1:-1]
    lo_x, hi_x = np.minimum(x[:-1], x[1:]), np.maximum(x[:-1], x[1:])
    widths = []
    for lv in levels:
        # mean displacement of every crossing of the level on each branch
        branch = []
        for mask in (up, down):
            k = np.flatnonzero(mask & (lo_x <= lv) & (hi_x > lv))
            if k.size == 0:
                break
            frac = (lv - x[k]) / (x[k + 1] - x[k])
            branch.append(np.mean(y[k] + frac * (y[k + 1] - y[k])))
        if len(branch) == 2:
            widths.append(abs(branch[1] - branch[0]))
    return float(max(widths)) if widths else float("nan")
