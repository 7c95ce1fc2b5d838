"""Headline figures of an artifact, as the database stores them (name, value, unit, interval).

Pure functions of the artifact documents; no database here. Names are dotted and
stable (queries and ``piezoid history`` use them); a multi-actuator artifact's figures
carry its channel as a prefix (``PEA2.plant.resonance_1_hz``).

======================================  =====  ===========================================
name                                    unit   from
======================================  =====  ===========================================
plant.resonance_N_hz, _zeta             Hz, 1  ``resonances`` (interval: bootstrap)
plant.dc_gain                           um/V   ``dc_gain`` (interval: bootstrap)
plant.delay_s                           s      ``tf.delay_s`` (interval: bootstrap)
plant.fit_rel_error                     1      ``diagnostics.rel_error``
hysteresis[.inverse].width_pct          %      loop width of the model on a slow triangle
hysteresis[.inverse].weights_sum, _max  1      operator weights
hysteresis[.inverse].creep_tau_N_s      s      creep time constants
hysteresis[.inverse].rmse, val_rmse     out    training RMSE, mean held-out RMSE
METHOD.gain.SYMBOL                      *      controller gains (* piezoid.design.gain_units)
METHOD.gain_margin_db, phase_margin_deg dB, °  predicted on the full plant
METHOD.bandwidth_hz                     Hz     predicted on the full plant
validation.rmse_um, max_error_um        um     best configuration on the 5 Hz triangle
validation.pass                         1      1 when the report passed, else 0
======================================  =====  ===========================================
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

__all__ = ["Figure", "artifact_figures", "hysteresis_width_pct"]


class Figure(NamedTuple):
    """One headline figure: value [unit] and, where known, its interval at ``level``.

    A named tuple: a history of a thousand runs holds ~10⁵ of them.
    """

    name: str
    value: float | None
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    level: float | None = None


def _num(v: Any) -> float | None:
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)) and math.isfinite(float(v)):
        return float(v)
    return None


def _interval(unc: dict[str, Any] | None, key: str, index: int | None = None) -> tuple:
    """(lo, hi, level) of a bootstrap interval, or Nones."""
    if not unc:
        return None, None, None
    p = unc.get("params", {}).get(key)
    if not isinstance(p, dict):
        return None, None, None
    lo, hi = p.get("low"), p.get("high")
    if index is not None:
        if not isinstance(lo, list) or index >= len(lo):
            return None, None, None
        lo, hi = lo[index], hi[index]
    lo, hi = _num(lo), _num(hi)
    if lo is None or hi is None:
        return None, None, None
    return lo, hi, _num(unc.get("level"))


def _plant(doc: dict[str, Any]) -> list[Figure]:
    unc = doc.get("uncertainty")
    out = []
    for i, r in enumerate(doc.get("resonances", [])):
        out.append(
            Figure(
                f"plant.resonance_{i + 1}_hz",
                _num(r.get("freq_hz")),
                "Hz",
                *_interval(unc, "resonances.freq_hz", i),
            )
        )
        out.append(
            Figure(
                f"plant.resonance_{i + 1}_zeta",
                _num(r.get("zeta")),
                "",
                *_interval(unc, "resonances.zeta", i),
            )
        )
    units = doc.get("units", {})
    gain_unit = f"{units.get('output', 'um')}/{units.get('input', 'V')}"
    out.append(
        Figure("plant.dc_gain", _num(doc.get("dc_gain")), gain_unit, *_interval(unc, "dc_gain"))
    )
    out.append(
        Figure(
            "plant.delay_s",
            _num(doc.get("tf", {}).get("delay_s", 0.0)),
            "s",
            *_interval(unc, "tf.delay_s"),
        )
    )
    out.append(Figure("plant.fit_rel_error", _num(doc.get("diagnostics", {}).get("rel_error")), ""))
    return out


def _weights(params: dict[str, Any]) -> list[float]:
    for key in ("d", "weights"):
        w = params.get(key)
        if isinstance(w, list) and w and all(isinstance(v, (int, float)) for v in w):
            return [float(v) for v in w]
    return []


def hysteresis_width_pct(doc: dict[str, Any]) -> float | None:
    """Loop width of a hysteresis model [% of its output span] on a slow full-range triangle.

    The model runs two periods of a 1 Hz triangle over the identification input range
    (``fit.input_range``) at the artifact's sample period; on the second period the
    largest gap between the falling and the rising branch at equal input, divided by
    the output span, is the width. None when the model cannot be loaded.
    """
    import numpy as np

    from piezoid.errors import ParameterError
    from piezoid.hysteresis.fitting import model_from_artifact

    rng = doc.get("fit", {}).get("input_range")
    dt = doc.get("provenance", {}).get("dt_s")
    if not (isinstance(rng, list) and len(rng) == 2 and _num(dt)):
        return None
    lo, hi = float(rng[0]), float(rng[1])
    if not hi > lo:
        return None
    try:
        model = model_from_artifact(doc)
    except (ParameterError, KeyError, TypeError, ValueError, IndexError, ArithmeticError):
        return None  # a model this piezoid cannot run has no such figure
    n = max(round(0.5 / dt), 50)  # samples per half period of a 1 Hz triangle
    up = np.linspace(lo, hi, n, endpoint=False)
    down = np.linspace(hi, lo, n, endpoint=False)
    x = np.concatenate([up, down, up, down])
    with np.errstate(all="ignore"):
        y = np.asarray(model.predict(x, dt), dtype=np.float64)
    if not np.all(np.isfinite(y)):
        return None
    y_up, y_down = y[2 * n : 3 * n], y[3 * n :]
    grid = np.linspace(lo, hi, 200)[1:-1]
    a = np.interp(grid, up, y_up)
    b = np.interp(grid, down[::-1], y_down[::-1])
    span = float(np.ptp(y[2 * n :]))
    if span <= 0:
        return None
    return float(100.0 * np.max(np.abs(b - a)) / span)


def _hysteresis(doc: dict[str, Any]) -> list[Figure]:
    base = "hysteresis" if doc.get("direction") == "forward" else "hysteresis.inverse"
    out_unit = doc.get("units", {}).get("output", "")
    out = [Figure(f"{base}.width_pct", hysteresis_width_pct(doc), "%")]
    w = _weights(doc.get("params", {}))
    if w:
        out.append(Figure(f"{base}.weights_sum", sum(w), ""))
        out.append(Figure(f"{base}.weights_max", max(w, key=abs), ""))
    taus = doc.get("fit", {}).get("creep", {}).get("time_constants_s", [])
    for i, tau in enumerate(taus):
        out.append(Figure(f"{base}.creep_tau_{i + 1}_s", _num(tau), "s"))
    metrics = doc.get("metrics", {})
    out.append(Figure(f"{base}.rmse", _num(metrics.get("train", {}).get("rmse")), out_unit))
    vals = [
        _num(v.get("metrics", {}).get("rmse"))
        for v in metrics.get("validation", [])
        if isinstance(v, dict)
    ]
    vals = [v for v in vals if v is not None]
    if vals:
        out.append(Figure(f"{base}.val_rmse", sum(vals) / len(vals), out_unit))
    return out


def _controller(doc: dict[str, Any]) -> list[Figure]:
    from piezoid.design.gain_units import gain_unit

    m = doc.get("method", "controller")
    unc = doc.get("uncertainty")
    out = []
    for k, v in doc.get("gains", {}).items():
        if _num(v) is not None and not isinstance(v, bool):
            unit = gain_unit(str(m), k)
            out.append(Figure(f"{m}.gain.{k}", _num(v), unit, *_interval(unc, f"gains.{k}")))
    full = (doc.get("predicted") or {}).get("full") or {}
    for key, unit in (
        ("gain_margin_db", "dB"),
        ("phase_margin_deg", "deg"),
        ("bandwidth_hz", "Hz"),
    ):
        if key in full:
            out.append(Figure(f"{m}.{key}", _num(full[key]), unit, *_interval(unc, key)))
    return out


def _report(doc: dict[str, Any]) -> list[Figure]:
    s = doc.get("summary", {})
    items = s.get("items", {})
    out = [Figure("validation.pass", 1.0 if s.get("pass") else 0.0, "")]
    for key, name in (("its RMSE [um]", "rmse_um"), ("its max error [um]", "max_error_um")):
        if key in items:
            out.append(Figure(f"validation.{name}", _num(items[key]), "um"))
    return out


_BY_KIND = {
    "plant-model": _plant,
    "hysteresis-model": _hysteresis,
    "controller": _controller,
    "report": _report,
}


def artifact_figures(doc: dict[str, Any], channel: str | None = None) -> list[Figure]:
    """The headline figures of one artifact (empty for a kind without any).

    Parameters
    ----------
    doc : dict
        A loaded artifact.
    channel : str, optional
        Actuator channel, prefixed to every name.
    """
    fn = _BY_KIND.get(doc.get("piezoid", ""))
    if fn is None:
        return []
    figs = fn(doc)
    if channel:
        figs = [Figure(f"{channel}.{f.name}", f.value, f.unit, f.lo, f.hi, f.level) for f in figs]
    return figs
