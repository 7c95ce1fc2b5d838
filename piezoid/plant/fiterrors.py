"""Fit errors a user can judge: pointwise, per band, at DC, and of the reduced models.

The fit's ``rel_error`` is ``‖h - ĥ‖ / ‖h‖`` over all points: dominated by the
resonance, it can rank a fit that is worse almost everywhere as the better one. These
figures read the error point by point instead: the relative error ``|h - ĥ| / |h|``
(RMS, max and where), the magnitude error [dB] and the phase error [deg] (RMS) per band,
the DC gain against the lowest measured points, and how far each reduced model departs
from the measured magnitude in the band a design acts in.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "PHASE_RMS_WARN_DEG",
    "REDUCTION_DEPARTURE_DB",
    "band_errors",
    "dc_check",
    "fit_error_warnings",
    "pointwise_errors",
    "reduction_departures",
    "reduction_warnings",
]

#: A fit whose phase error over the fitted band exceeds this RMS [deg] is warned about.
PHASE_RMS_WARN_DEG = 20.0
#: A reduced model whose magnitude departs from the measured one by more [dB] is warned about.
REDUCTION_DEPARTURE_DB = 6.0
#: The design band of a reduction: up to this factor times its resonance.
DESIGN_BAND_FACTOR = 1.5
#: Lowest measured points the DC gain is compared with.
DC_POINTS = 3


def _response(num: Any, den: Any, delay_s: float, freq_hz: np.ndarray) -> np.ndarray:
    s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * delay_s)


def pointwise_errors(freq_hz: np.ndarray, h: np.ndarray, model: np.ndarray) -> dict[str, Any]:
    """Relative error, magnitude [dB] and phase [deg] error of a model at measured points.

    Returns
    -------
    dict
        ``n``, ``rel_error_rms``, ``rel_error_max``, ``rel_error_max_hz`` [Hz],
        ``mag_db_rms``, ``phase_deg_rms``, ``phase_deg_max``, ``phase_deg_max_hz`` [Hz];
        an empty band gives ``{"n": 0}``.
    """
    f = np.asarray(freq_hz, dtype=float)
    if f.size == 0:
        return {"n": 0}
    rel = np.abs(h - model) / np.abs(h)
    mag = 20 * np.log10(np.abs(model) / np.abs(h))
    ph = np.degrees(np.angle(model / h))
    k, j = int(np.argmax(rel)), int(np.argmax(np.abs(ph)))
    return {
        "n": int(f.size),
        "rel_error_rms": float(np.sqrt(np.mean(rel**2))),
        "rel_error_max": float(rel[k]),
        "rel_error_max_hz": float(f[k]),
        "mag_db_rms": float(np.sqrt(np.mean(mag**2))),
        "phase_deg_rms": float(np.sqrt(np.mean(ph**2))),
        "phase_deg_max": float(ph[j]),
        "phase_deg_max_hz": float(f[j]),
    }


def band_errors(
    freq_hz: np.ndarray,
    h: np.ndarray,
    num: Any,
    den: Any,
    delay_s: float,
    fitted_hz: tuple[float, float],
) -> list[dict[str, Any]]:
    """:func:`pointwise_errors` in the fitted band, below and above it, and per decade.

    ``fitted_hz`` is the (first, last) fitted frequency [Hz]; each entry carries its
    ``band`` name and ``f_lo_hz``, ``f_hi_hz``.
    """
    f = np.asarray(freq_hz, dtype=float)
    model = _response(num, den, delay_s, f)
    lo, hi = fitted_hz
    bands = [("fitted", lo, hi)]
    if f.min() < lo * (1 - 1e-9):
        bands.append(("below the fitted band", float(f.min()), lo))
    if f.max() > hi * (1 + 1e-9):
        bands.append(("above the fitted band", hi, float(f.max())))
    d0, d1 = int(np.floor(np.log10(f.min()))), int(np.ceil(np.log10(f.max())))
    for d in range(d0, d1):
        bands.append((f"decade {10.0**d:g}-{10.0 ** (d + 1):g} Hz", 10.0**d, 10.0 ** (d + 1)))
    out = []
    for name, a, b in bands:
        sel = (f >= a * (1 - 1e-9)) & (f <= b * (1 + 1e-9))
        if name.startswith(("below", "above")):
            sel &= (f < lo) if name.startswith("below") else (f > hi)
        if not sel.any():
            continue
        out.append(
            {
                "band": name,
                "f_lo_hz": float(a),
                "f_hi_hz": float(b),
                **pointwise_errors(f[sel], h[sel], model[sel]),
            }
        )
    return out


def dc_check(
    freq_hz: np.ndarray, h: np.ndarray, num: Any, den: Any, delay_s: float
) -> dict[str, Any]:
    """The fitted DC gain against the magnitude of the :data:`DC_POINTS` lowest points.

    Returns
    -------
    dict
        ``dc_gain`` (the model's, None for an integrator), ``lowest_hz`` [Hz],
        ``measured_mag`` (mean |h| there), ``model_mag`` (mean |ĥ| there) and their
        ``ratio`` (model / measured).
    """
    f = np.asarray(freq_hz, dtype=float)
    k = np.argsort(f)[:DC_POINTS]
    meas = float(np.mean(np.abs(h[k])))
    mod = float(np.mean(np.abs(_response(num, den, delay_s, f[k]))))
    d0 = float(den[-1])
    dc = float(num[-1]) / d0 if d0 != 0 else None
    return {
        "dc_gain": dc,
        "lowest_hz": [float(v) for v in f[k]],
        "measured_mag": meas,
        "model_mag": mod,
        "ratio": mod / meas if meas > 0 else None,
    }


def reduction_departures(
    reduced: dict[str, dict[str, Any]], freq_hz: np.ndarray, h: np.ndarray
) -> dict[str, dict[str, Any]]:
    """How far each reduced model's magnitude departs from the measured one [dB].

    The band is the one a design on the reduction acts in: up to
    :data:`DESIGN_BAND_FACTOR` times the dominant resonance (the second-order
    reduction's), else the whole response. Returns, for the third- and second-order
    reductions (the first order stands for no resonance), ``max_db``, ``at_hz``, ``rms_db``
    and ``band_hz``; reductions that failed are left out.
    """
    f = np.asarray(freq_hz, dtype=float)
    second = reduced.get("second_order", {})
    top = (
        DESIGN_BAND_FACTOR * float(second["freq_hz"])
        if "freq_hz" in second and "error" not in second
        else float(f.max())
    )
    sel = f <= top
    if not sel.any():
        return {}
    out = {}
    for name in ("third_order", "second_order"):
        r = reduced.get(name)
        if not isinstance(r, dict) or "error" in r or "num" not in r:
            continue
        model = _response(r["num"], r["den"], 0.0, f[sel])
        err = 20 * np.log10(np.abs(model) / np.abs(h[sel]))
        k = int(np.argmax(np.abs(err)))
        out[name] = {
            "max_db": float(abs(err[k])),
            "at_hz": float(f[sel][k]),
            "rms_db": float(np.sqrt(np.mean(err**2))),
            "band_hz": [float(f[sel].min()), float(f[sel].max())],
        }
    return out


def fit_error_warnings(fitted: dict[str, Any], *, delay_auto: bool) -> list[str]:
    """The fit's warning: phase error over the fitted band above :data:`PHASE_RMS_WARN_DEG`."""
    out = []
    ph = fitted.get("phase_deg_rms")
    if ph is not None and ph > PHASE_RMS_WARN_DEG:
        hint = (
            "; the data likely carry a dead time: try --delay auto"
            if not delay_auto
            else "; the model's structure (--nb, --na) may be too small for the band"
        )
        out.append(
            f"phase error {ph:.3g} deg rms over the fitted band exceeds "
            f"{PHASE_RMS_WARN_DEG:g} deg{hint}"
        )
    return out


def reduction_warnings(departures: dict[str, dict[str, Any]]) -> dict[str, str]:
    """Reduction -> warning, for those departing by more than :data:`REDUCTION_DEPARTURE_DB`.

    Not a fault of the fit (a good fit of a plant with more than one mode has reductions
    that leave something out): a warning about the designs built on them.
    """
    out = {}
    users = {"third_order": "pavpf", "second_order": "pvpf, smc, backstepping, fhan"}
    for name, d in departures.items():
        if d["max_db"] > REDUCTION_DEPARTURE_DB:
            out[name] = (
                f"the {name.replace('_', '-')} reduction departs from the measured magnitude "
                f"by {d['max_db']:.3g} dB at {d['at_hz']:.4g} Hz in the design band "
                f"({d['band_hz'][0]:.4g}-{d['band_hz'][1]:.4g} Hz; limit "
                f"{REDUCTION_DEPARTURE_DB:g} dB): {users.get(name, 'designs')} built on it "
                "may not hold"
            )
    return out
