"""What a measured frequency response can support: point count, pole range, resolution.

A transfer-function fit ``B(s)/A(s)`` with ``deg B = nb`` and a monic ``A`` of degree
``na`` has ``nb + 1 + na`` free coefficients (one more with a fitted dead time). Three
rules keep a fit to what the data can show:

* **Enough points**: at least as many independent frequency points (distinct
  frequencies with a finite, nonzero response) as free parameters. Each point holds two
  real numbers, so fewer points leave the fit exactly or under-determined: it interpolates
  the data and its poles are whatever the algebra gives (a 3-point FRF fitted with
  ``(nb, na) = (2, 3)`` puts the resonance at 126 Hz for a true 955 Hz).
* **No pole far above the data**: a pole whose natural frequency exceeds
  :data:`FAST_POLE_FACTOR` (10) times the highest measured frequency shapes nothing
  that was measured; such poles appear when the model has more poles than the band
  needs (9e16 Hz from a 2-6 Hz log). Refused unless asked for
  (``--allow-fast-poles``). Slow poles and integrators are legal: a walking drive
  has a pole at 0 Hz (Li et al., Mech. Syst. Signal Process. 2019, Eq. 11).
* **Resolved resonances**: a lightly damped pole pair (ζ below
  :data:`RESONANCE_MAX_ZETA`) inside the measured range should have at least
  :data:`MIN_HALF_POWER_POINTS` (3) measured frequencies in its half-power band
  ``f_n (1 - ζ) .. f_n (1 + ζ)`` [Hz]; with fewer its damping is a guess between the
  points (50 log-spaced points over 5-1500 Hz fit ζ 0.034 to a true 0.015). A warning,
  not a refusal: the fit may still be good.

Pure numerics: no I/O, no click.
"""

from __future__ import annotations

import numpy as np

from piezoid.errors import FitError

__all__ = [
    "FAST_POLE_FACTOR",
    "MIN_HALF_POWER_POINTS",
    "RESONANCE_MAX_ZETA",
    "TooFewPointsError",
    "check_fit_support",
    "fast_pole_problem",
    "independent_points",
    "n_parameters",
    "resolution_warnings",
]

#: A pole above this many times the highest measured frequency is refused.
FAST_POLE_FACTOR = 10.0
#: A resonance needs at least this many measured frequencies in its half-power band.
MIN_HALF_POWER_POINTS = 3
#: Pole pairs with a lower damping ratio are resonances whose resolution is judged.
RESONANCE_MAX_ZETA = 0.1


class TooFewPointsError(FitError):
    """The FRF has fewer independent frequency points than the model has parameters (exit 2).

    The requested model cannot be determined by these data: a usage problem (lower
    ``--nb``/``--na`` or measure more frequencies), so the exit code is that of a bad option.
    """

    exit_code = 2


def n_parameters(nb: int, na: int, delay: float | str | None = None) -> int:
    """Free parameters of ``B(s)/A(s)`` (monic A), plus one for a fitted delay (``"auto"``)."""
    return int(nb) + 1 + int(na) + (1 if delay == "auto" else 0)


def independent_points(freq_hz: np.ndarray, h: np.ndarray) -> int:
    """Distinct frequencies [Hz] > 0 with a finite, nonzero response."""
    f = np.asarray(freq_hz, dtype=np.float64)
    hv = np.asarray(h)
    ok = np.isfinite(f) & (f > 0) & np.isfinite(hv) & (np.abs(hv) > 0)
    return int(np.unique(f[ok]).size)


def check_fit_support(
    freq_hz: np.ndarray, h: np.ndarray, nb: int, na: int, delay: float | str | None = None
) -> None:
    """Refuse a fit with fewer independent frequency points than parameters.

    Raises
    ------
    TooFewPointsError
        With both counts, the band and what to do (exit 2).
    """
    n = independent_points(freq_hz, h)
    k = n_parameters(nb, na, delay)
    if n >= k:
        return
    f = np.asarray(freq_hz, dtype=np.float64)
    band = f"{f.min():.4g}-{f.max():.4g} Hz" if f.size else "no frequencies"
    what = f"nb={nb}, na={na}" + (" and a fitted delay" if delay == "auto" else "")
    raise TooFewPointsError(
        f"{n} independent frequency point{'s' if n != 1 else ''} ({band}) for {k} parameters "
        f"({what}): the fit would only interpolate them; measure at least {k} frequencies "
        "(a stepped sine or broadband noise) or lower --nb/--na"
    )


def fast_pole_problem(
    den: np.ndarray, f_max_hz: float, factor: float = FAST_POLE_FACTOR
) -> str | None:
    """Why the poles of ``A(s)`` (s in rad/s) reach beyond the data (None when they do not).

    A pole is too fast when its natural frequency ``|p| / 2π`` [Hz] exceeds ``factor``
    times ``f_max_hz``, the highest measured frequency [Hz].
    """
    poles = np.roots(np.asarray(den, dtype=np.float64))
    if poles.size == 0:
        return None
    fn = np.abs(poles) / (2 * np.pi)
    limit = factor * float(f_max_hz)
    fast = np.sort(np.unique(np.round(fn[fn > limit], 12)))[::-1]
    if fast.size == 0:
        return None
    shown = ", ".join(f"{v:.3g}" for v in fast[:3])
    return (
        f"fitted pole{'s' if fast.size > 1 else ''} at {shown} Hz, above {factor:g} x the "
        f"highest measured frequency {f_max_hz:.4g} Hz: the data do not determine "
        f"{'them' if fast.size > 1 else 'it'} (the model has more poles than the band "
        "shows; lower --na, measure higher, or pass --allow-fast-poles)"
    )


def resolution_warnings(freq_hz: np.ndarray, den: np.ndarray) -> list[str]:
    """Warnings for resonances of ``A(s)`` the measured frequencies do not resolve.

    A pole pair with damping ``ζ < RESONANCE_MAX_ZETA`` and natural frequency ``f_n``
    inside the measured range needs :data:`MIN_HALF_POWER_POINTS` measured frequencies in
    ``f_n (1 - ζ) .. f_n (1 + ζ)`` [Hz] (its half-power band).
    """
    f = np.unique(np.asarray(freq_hz, dtype=np.float64))
    poles = np.roots(np.asarray(den, dtype=np.float64))
    out = []
    for p in poles:
        if p.imag <= 0:  # one of each conjugate pair
            continue
        wn = abs(p)
        zeta = -p.real / wn
        fn = wn / (2 * np.pi)
        if not (0 <= zeta < RESONANCE_MAX_ZETA) or not (f[0] <= fn <= f[-1]):
            continue
        lo, hi = fn * (1 - zeta), fn * (1 + zeta)
        n = int(np.count_nonzero((f >= lo) & (f <= hi)))
        if n < MIN_HALF_POWER_POINTS:
            out.append(
                f"resonance at {fn:.4g} Hz (zeta {zeta:.3g}) is under-resolved: {n} measured "
                f"point{'s' if n != 1 else ''} in its half-power band {lo:.4g}-{hi:.4g} Hz "
                f"(at least {MIN_HALF_POWER_POINTS} needed); its damping is not determined by "
                "the data: measure more frequencies around it (e.g. simulate --dense)"
            )
    return out
