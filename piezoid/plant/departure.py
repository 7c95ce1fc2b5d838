"""Where a fitted transfer function departs from the measured frequency response.

The fit's RMS errors (magnitude dB, phase deg) say how far the model is from the data on
average; an engineer needs to know *where*: a model that matches below its resonance and
misses the phase by 45° above it is fine for a 100 Hz loop and wrong for a 500 Hz one.
:func:`model_departures` lists the contiguous bands where the model is off by more than
a tolerance, with the largest error in each.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Departure", "model_departures", "model_errors"]

#: A band is named where the magnitude is off by more than this [dB] ...
MAG_TOL_DB = 1.0
#: ... or the phase by more than this [deg] (a phase error of 10° moves a 45° margin by
#: a fifth; a 1 dB magnitude error moves the crossover by about 12 %).
PHASE_TOL_DEG = 10.0


@dataclass(frozen=True)
class Departure:
    """One band where the model is off: ``f_low_hz``..``f_high_hz`` [Hz], largest errors."""

    f_low_hz: float
    f_high_hz: float
    #: Largest |model - measured| magnitude in the band [dB], and its sign (+: model above).
    mag_db: float
    #: Largest |model - measured| phase in the band [deg], signed (+: model leads).
    phase_deg: float
    #: Measured points in the band.
    n_points: int


def model_errors(
    freq_hz: np.ndarray, h: np.ndarray, num: list[float], den: list[float], delay_s: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Model minus measurement at each measured frequency: magnitude [dB], phase [deg].

    The phase difference is wrapped into (-180, 180] deg, so an unwrapping ambiguity of
    the measured phase does not count as an error.
    """
    from piezoid.plant.invfreqs import freqresp

    f = np.asarray(freq_hz, dtype=np.float64)
    h = np.asarray(h, dtype=np.complex128)
    model = freqresp(num, den, 2 * np.pi * f) * np.exp(-2j * np.pi * f * delay_s)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = model / h
    mag = 20 * np.log10(np.abs(ratio))
    phase = np.degrees(np.angle(ratio))
    return mag, phase


def model_departures(
    freq_hz: np.ndarray,
    h: np.ndarray,
    num: list[float],
    den: list[float],
    delay_s: float = 0.0,
    *,
    mag_tol_db: float = MAG_TOL_DB,
    phase_tol_deg: float = PHASE_TOL_DEG,
) -> list[Departure]:
    """The bands where the model is off by more than either tolerance (see module doc).

    Parameters
    ----------
    freq_hz : ndarray
        Measured frequencies [Hz], ascending.
    h : ndarray
        Measured complex response [µm/V].
    num, den : list of float
        Transfer function coefficients (s-domain, descending powers).
    delay_s : float
        The model's dead time [s].
    mag_tol_db, phase_tol_deg : float
        Tolerances [dB], [deg].

    Returns
    -------
    list of Departure
        In ascending frequency; empty when the model is within both tolerances everywhere.
    """
    f = np.asarray(freq_hz, dtype=np.float64)
    mag, phase = model_errors(f, h, num, den, delay_s)
    finite = np.isfinite(mag) & np.isfinite(phase)
    off = finite & ((np.abs(mag) > mag_tol_db) | (np.abs(phase) > phase_tol_deg))
    out: list[Departure] = []
    idx = np.flatnonzero(off)
    if idx.size == 0:
        return out
    breaks = np.flatnonzero(np.diff(idx) > 1)
    for seg in np.split(idx, breaks + 1):
        m, p = mag[seg], phase[seg]
        out.append(
            Departure(
                float(f[seg[0]]),
                float(f[seg[-1]]),
                float(m[np.argmax(np.abs(m))]),
                float(p[np.argmax(np.abs(p))]),
                int(seg.size),
            )
        )
    return out
