"""From a log or an FRF to a plant model: the layer ``fit-plant`` calls.

No I/O: the command reads the log or FRF file and writes the artifact.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piezoid.data import Log
from piezoid.errors import FitError, ParameterError
from piezoid.plant.frf import FRF, frf_correlation, frf_h1, frf_lockin
from piezoid.plant.invfreqs import TFFit, fit_tf, freqresp
from piezoid.plant.reduce import (
    dc_gain,
    first_order,
    gain_limit,
    pole_table,
    second_order,
    third_order,
)
from piezoid.plant.support import check_fit_support, fast_pole_problem, resolution_warnings

__all__ = [
    "METHODS",
    "WEIGHTS",
    "PlantFit",
    "check_delay",
    "fit_plant",
    "frf_and_full_range",
    "frf_from_log",
    "plant_body",
    "plant_delay",
    "to_control",
]

METHODS = ("stepped-sine", "correlation", "broadband", "frf")
WEIGHTS = ("ones", "coherence", "inv-mag2")


def frf_from_log(
    log: Log,
    method: str,
    *,
    settle_cycles: float = 2.0,
    band_hz: tuple[float | None, float | None] = (None, None),
) -> FRF:
    """The FRF of a log: ``stepped-sine`` (lock-in), ``correlation`` or ``broadband`` (H1)."""
    if method == "stepped-sine":
        frf = frf_lockin(log, settle_cycles=settle_cycles)
    elif method == "correlation":
        frf = frf_correlation(log, settle_cycles=settle_cycles)
    elif method == "broadband":
        return frf_h1(log, band_hz=band_hz)
    else:
        raise ParameterError(
            f"method must be stepped-sine, correlation or broadband, got {method!r}"
        )
    return frf.band(*band_hz) if band_hz != (None, None) else frf


def frf_and_full_range(
    log: Log,
    method: str,
    *,
    settle_cycles: float = 2.0,
    band_hz: tuple[float | None, float | None] = (None, None),
) -> tuple[FRF, FRF | None]:
    """The FRF in ``band_hz`` [Hz] and, when a band is given, the full-range FRF too.

    The full range seeds a band fit (a band fit must not be worse than the full-range
    optimum scored on the band). Stepped-sine and correlation estimates are per
    frequency, so the band is a selection of the full-range estimate (one estimate);
    broadband H1 depends on the band, so it is estimated twice.
    """
    if band_hz == (None, None):
        return frf_from_log(log, method, settle_cycles=settle_cycles), None
    full = frf_from_log(log, method, settle_cycles=settle_cycles)
    if method == "broadband":
        return frf_from_log(log, method, band_hz=band_hz), full
    return full.band(*band_hz), full


def _weights(frf: FRF, kind: str) -> np.ndarray:
    if kind == "ones":
        return np.ones(frf.freq_hz.size)
    if kind == "coherence":
        if frf.coherence is None:
            raise ParameterError(
                "--weights coherence needs a coherence estimate "
                "(broadband H1, or an FRF file with a coherence column)"
            )
        return frf.coherence
    if kind == "inv-mag2":
        return 1.0 / np.abs(frf.h) ** 2
    raise ParameterError(f"weights must be one of {', '.join(WEIGHTS)}, got {kind!r}")


@dataclass(frozen=True)
class PlantFit:
    """A fitted plant.

    Attributes
    ----------
    frf : FRF
        The response that was fitted.
    fit : TFFit
        The transfer function and its fit statistics.
    weights : ndarray
        Weights used.
    reduced : dict
        ``third_order``, ``second_order``, ``first_order`` (each a dict, or
        ``{"error": "..."}`` when the reduction does not apply).
    warnings : tuple of str
    """

    frf: FRF
    fit: TFFit
    weights: np.ndarray
    reduced: dict[str, dict[str, Any]]
    warnings: tuple[str, ...] = field(default_factory=tuple)


def fit_plant(
    frf: FRF,
    nb: int = 2,
    na: int = 3,
    *,
    weights: str = "ones",
    max_iter: int = 50,
    tol: float = 1e-8,
    allow_unstable: bool = False,
    delay: float | str | None = None,
    full: FRF | None = None,
    allow_fast_poles: bool = False,
) -> PlantFit:
    """Fit ``B(s)/A(s)·e^(-sτ)`` to an FRF and derive the reduced models.

    Parameters
    ----------
    frf : FRF
        The response to fit (already cut to the band of interest).
    nb, na : int
        Numerator and denominator degrees.
    weights : str
        One of :data:`WEIGHTS`.
    max_iter, tol : optional
        Gauss-Newton settings of :func:`~piezoid.plant.invfreqs.fit_tf`.
    allow_unstable : bool
        Keep right-half-plane poles instead of raising.
    delay : None, float or "auto"
        Dead time τ [s]: none, fixed, or fitted jointly with B and A.
    full : FRF, optional
        The whole measured response when ``frf`` is a band of it: the fit over ``full``
        is one more start, so the band fit is never worse on the band than the
        full-range fit scored there.
    allow_fast_poles : bool
        Keep poles above ten times the highest fitted frequency instead of raising
        (see :mod:`piezoid.plant.support`).

    Raises
    ------
    TooFewPointsError
        Fewer independent frequency points than parameters (before any fitting).
    FitError
        When the fitted model is unstable and ``allow_unstable`` is False, or has a pole
        the data do not determine and ``allow_fast_poles`` is False.
    ParameterError
        Bad delay: negative, not finite, or not shorter than the period of the lowest
        fitted frequency (such a delay turns the phase by more than a full turn before
        the first point and cannot be told from the data).
    """
    w = _weights(frf, weights)
    check_delay(delay, frf)
    check_fit_support(frf.freq_hz, frf.h, nb, na, delay)
    start = None
    if full is not None and full.freq_hz.size != frf.freq_hz.size:
        start = fit_tf(
            full.omega,
            full.h,
            nb,
            na,
            weights=_weights(full, weights),
            max_iter=max_iter,
            tol=tol,
            stable=not allow_unstable,
            delay=delay,
        )
    fit = fit_tf(
        frf.omega,
        frf.h,
        nb,
        na,
        weights=w,
        max_iter=max_iter,
        tol=tol,
        stable=not allow_unstable,
        delay=delay,
        start=start,
    )
    warnings: list[str] = list(frf.notes)
    if delay == "auto" and fit.delay_s >= 1.0 / frf.freq_hz.min():
        warnings.append(
            f"the fitted delay {fit.delay_s:.4g} s exceeds the period of the lowest "
            "frequency: it is not determined by these data"
        )
    if not fit.stable:
        msg = "the fitted model has right-half-plane poles"
        if not allow_unstable:
            raise FitError(f"{msg}; pass --allow-unstable to keep it")
        warnings.append(msg + " (kept: --allow-unstable)")
    fast = fast_pole_problem(fit.den, float(frf.freq_hz.max()))
    if fast:
        if not allow_fast_poles:
            raise FitError(fast)
        warnings.append(fast.split(" (")[0] + " (kept on request)")
    warnings.extend(resolution_warnings(frf.freq_hz, fit.den))
    reduced: dict[str, dict[str, Any]] = {}
    poles = np.roots(fit.den)
    # a fitted integrator sits near, not at, s = 0: its "DC gain" would be meaningless
    near_integrator = bool(len(poles) and (np.abs(poles) < 1e-6 * np.abs(poles).max()).any())
    for name, f in (
        ("third_order", third_order),
        ("second_order", second_order),
        ("first_order", first_order),
    ):
        if near_integrator:
            reduced[name] = {
                "error": f"{name.replace('_', '-')} reduction needs a finite DC gain "
                "(the plant has an integrator)"
            }
            continue
        try:
            reduced[name] = f(fit.num, fit.den)
        except FitError as exc:
            reduced[name] = {"error": str(exc)}
    return PlantFit(frf, fit, w, reduced, tuple(warnings))


def check_delay(delay: float | str | None, frf: FRF) -> None:
    """Raise :class:`ParameterError` unless ``delay`` is None, ``"auto"`` or a valid τ [s]."""
    if delay is None or delay == "auto":
        return
    if isinstance(delay, str):
        raise ParameterError(f"--delay must be none, auto or a number of seconds, got {delay!r}")
    tau = float(delay)
    if not np.isfinite(tau) or tau < 0:
        raise ParameterError(f"--delay must be a finite number >= 0 s, got {delay}")
    period = 1.0 / float(frf.freq_hz.min())
    if tau >= period:
        raise ParameterError(
            f"--delay {tau:g} s is not shorter than the period of the lowest fitted frequency "
            f"({period:.4g} s at {frf.freq_hz.min():.4g} Hz)"
        )


def _roots_json(roots: np.ndarray) -> list[dict[str, float]]:
    return [
        {
            "re": p.value.real,
            "im": p.value.imag,
            "omega_n": p.omega_n,
            "zeta": p.zeta,
            "freq_hz": p.freq_hz,
        }
        for p in pole_table(roots)
    ]


def plant_body(pf: PlantFit) -> dict[str, Any]:
    """The fields of a ``plant-model`` artifact (see the README for the fixed ones)."""
    num, den = pf.fit.num, pf.fit.den
    tau = pf.fit.delay_s
    model = freqresp(num, den, pf.frf.omega) * np.exp(-1j * pf.frf.omega * tau)
    rel = np.abs(pf.frf.h - model) / np.abs(pf.frf.h)
    mag_err = 20 * np.log10(np.abs(model) / np.abs(pf.frf.h))
    ph_err = np.degrees(np.angle(model / pf.frf.h))
    poles = np.roots(den)
    zeros = np.roots(num) if len(num) > 1 else np.array([])
    dc = dc_gain(num, den)
    resonances = [p for p in _roots_json(poles) if abs(p["im"]) > 0]
    frf = {
        "freq_hz": pf.frf.freq_hz,
        "re": pf.frf.h.real,
        "im": pf.frf.h.imag,
        "method": pf.frf.method,
    }
    if pf.frf.coherence is not None:
        frf["coherence"] = pf.frf.coherence
    return {
        "tf": {
            "num": num,
            "den": den,
            "nb": len(num) - 1,
            "na": len(den) - 1,
            "delay_s": float(tau),
        },
        "frf": frf,
        "reduced": pf.reduced,
        "poles": _roots_json(poles),
        "zeros": _roots_json(zeros),
        "resonances": resonances,
        "dc_gain": dc if np.isfinite(dc) else None,
        "integrator": bool(den[-1] == 0 or (np.abs(poles) < 1e-6 * np.abs(poles).max()).any()),
        "gain_limit": _finite_or_none(gain_limit(num, den)),
        "diagnostics": {
            "cost": pf.fit.cost,
            "rel_error": pf.fit.rel_error,
            "iterations": pf.fit.iterations,
            "stop_reason": pf.fit.stop_reason,
            "omega0_rad_s": pf.fit.omega0,
            "stable": pf.fit.stable,
            "weights": pf.weights,
            "rel_error_per_point": rel,
            "mag_db_error_per_point": mag_err,
            "phase_deg_error_per_point": ph_err,
            "mag_db_rms": float(np.sqrt(np.mean(mag_err**2))),
            "phase_deg_rms": float(np.sqrt(np.mean(ph_err**2))),
        },
        "warnings": list(pf.warnings),
    }


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def plant_delay(doc: dict[str, Any]) -> float:
    """The dead time ``tf.delay_s`` [s] of a ``plant-model`` artifact (0 when absent)."""
    try:
        tau = float(doc.get("tf", {}).get("delay_s", 0.0) or 0.0)
    except (TypeError, ValueError):
        raise ParameterError("plant-model tf.delay_s is not a number") from None
    if not np.isfinite(tau) or tau < 0:
        raise ParameterError(f"plant-model tf.delay_s must be >= 0, got {tau}")
    return tau


def to_control(doc: dict[str, Any], *, pade_order: int | None = None) -> tuple[Any, float]:
    """The plant of a ``plant-model`` artifact for python-control (s in rad/s).

    Parameters
    ----------
    doc : dict
        A loaded ``plant-model`` artifact.
    pade_order : int, optional
        Without it, the rational part ``B/A`` and the delay are returned separately.
        With it, the delay is replaced by a Padé approximant of that order and folded
        into the transfer function (the returned delay is then 0).

    Returns
    -------
    (control.TransferFunction, float)
        The transfer function and the delay [s] not included in it.
    """
    import control

    try:
        num = [float(v) for v in doc["tf"]["num"]]
        den = [float(v) for v in doc["tf"]["den"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise ParameterError(f"plant-model tf is malformed: {exc}") from None
    if not den or den[0] == 0:
        raise FitError("plant-model tf.den must have a nonzero leading coefficient")
    g = control.tf(num, den)
    tau = plant_delay(doc)
    if pade_order is None:
        return g, tau
    if tau == 0:
        return g, 0.0
    pn, pd = control.pade(tau, int(pade_order))
    return g * control.tf(pn, pd), 0.0
