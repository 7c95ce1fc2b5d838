"""Frequency responses from logs: stepped-sine lock-in and correlation, broadband H1.

All estimators return an :class:`FRF`: frequencies [Hz], the complex response
(output units per input unit, e.g. µm/V), an optional coherence, and notes that say
what the numbers can and cannot mean.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from piezoid.data import Log
from piezoid.errors import DataError, ParameterError

#: Frequencies whose input PSD is below this fraction of its peak are not excited (-30 dB).
EXCITED_DB_FLOOR = 1e-3

__all__ = ["FRF", "frf_correlation", "frf_h1", "frf_lockin", "segments"]


@dataclass(frozen=True)
class FRF:
    """A measured frequency response.

    Attributes
    ----------
    freq_hz : ndarray, shape (m,)
        Frequencies [Hz], increasing.
    h : ndarray of complex, shape (m,)
        Response (output unit per input unit).
    coherence : ndarray, shape (m,), or None
        Magnitude-squared coherence (H1 only).
    method : str
        ``lockin``, ``correlation``, ``h1`` or ``file``.
    notes : tuple of str
        Caveats of the estimate.
    """

    freq_hz: np.ndarray
    h: np.ndarray
    coherence: np.ndarray | None = None
    method: str = "file"
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def omega(self) -> np.ndarray:
        """Angular frequencies [rad/s]."""
        return 2 * np.pi * self.freq_hz

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase [deg], unwrapped across frequency."""
        return np.degrees(np.unwrap(np.angle(self.h)))

    @property
    def mag_db(self) -> np.ndarray:
        """Magnitude [dB]."""
        return 20 * np.log10(np.abs(self.h))

    def band(self, f0: float | None, f1: float | None) -> FRF:
        """The points with ``f0 <= f <= f1`` [Hz]."""
        lo = -np.inf if f0 is None else f0
        hi = np.inf if f1 is None else f1
        keep = (self.freq_hz >= lo) & (self.freq_hz <= hi)
        if not keep.any():
            raise ParameterError(f"no frequency points in the band {f0}:{f1} Hz")
        coh = None if self.coherence is None else self.coherence[keep]
        return FRF(self.freq_hz[keep], self.h[keep], coh, self.method, self.notes)


def segments(freq: np.ndarray) -> list[tuple[float, int, int]]:
    """Contiguous runs of constant ``frequency_hz > 0``: (frequency, start, stop)."""
    f = np.asarray(freq, dtype=np.float64)
    change = np.flatnonzero(np.diff(f) != 0) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [f.size]])
    return [(float(f[a]), int(a), int(b)) for a, b in zip(starts, stops, strict=True) if f[a] > 0]


def _single_channel(log: Log) -> tuple[np.ndarray, np.ndarray]:
    if log.y.ndim != 1 or log.u.ndim != 1:
        raise ParameterError(
            f"{log.source}: has channels {', '.join(log.channels)}; pick one with --channel"
        )
    return log.u, log.y


def _usable_segments(
    log: Log, settle_cycles: float
) -> list[tuple[float, np.ndarray, np.ndarray, np.ndarray]]:
    if log.frequency_hz is None:
        raise DataError(
            f"{log.source}: a stepped-sine log needs a frequency_hz column marking its segments"
        )
    u, y = _single_channel(log)
    out = []
    for f, a, b in segments(log.frequency_hz):
        per = 1.0 / (f * log.dt)  # samples per period
        n_periods = (b - a) / per
        skip = int(np.ceil(settle_cycles * per))
        whole = int(np.floor((b - a - skip) / per))
        if whole < 2:
            raise DataError(
                f"{log.source}: segment at {f:g} Hz (rows {a + 1}-{b}) holds {n_periods:.3g} "
                f"periods; need at least 2 after dropping {settle_cycles:g} settling periods"
            )
        n = round(whole * per)
        sl = slice(a + skip, a + skip + n)
        out.append((f, log.t[sl], u[sl], y[sl]))
    if not out:
        raise DataError(f"{log.source}: no stepped-sine segments (frequency_hz is never > 0)")
    return out


def _lockin_phasor(t: np.ndarray, x: np.ndarray, f: float) -> complex:
    """Complex amplitude of the component at f: x ≈ Re(X e^{jωt}) + c.

    A least-squares fit of cos, sin and a constant (the three-parameter sine fit): the
    same as the single-bin DFT ``(2/n) Σ x e^{-jωt}`` over whole periods, and free of
    leakage when the period is not a whole number of samples.
    """
    w = 2 * np.pi * f * (t - t[0])
    m = np.column_stack([np.cos(w), np.sin(w), np.ones_like(w)])
    (a, b, _), *_ = np.linalg.lstsq(m, x, rcond=None)
    return complex(a, -b) * np.exp(-2j * np.pi * f * t[0])


def frf_lockin(log: Log, *, settle_cycles: float = 2.0) -> FRF:
    """Stepped-sine FRF by lock-in (single-frequency DFT) over whole periods.

    For each segment of constant ``frequency_hz``, the first ``settle_cycles``
    periods are dropped and the largest whole number of periods is kept; then
    ``U = (2/n) Σ u(k) e^{-jωt_k}``, ``Y`` likewise (computed as a least-squares sine
    fit, which equals it over whole periods without the leakage of a fractional last
    sample) and ``H = Y / U``. The phase is full
    (any value) and unwrapped across frequency by :attr:`FRF.phase_deg`.
    """
    rows = []
    for f, t, u, y in _usable_segments(log, settle_cycles):
        uu = _lockin_phasor(t, u, f)
        if abs(uu) == 0:
            raise DataError(f"{log.source}: no input at {f:g} Hz")
        rows.append((f, _lockin_phasor(t, y, f) / uu))
    rows.sort()
    freq = np.array([r[0] for r in rows])
    if np.unique(freq).size != freq.size:
        raise DataError(f"{log.source}: a frequency appears in two segments")
    return FRF(freq, np.array([r[1] for r in rows]), None, "lockin")


def frf_correlation(log: Log, *, settle_cycles: float = 2.0) -> FRF:
    """Stepped-sine FRF by Li et al. 2019's correlation estimator (Li et al. 2019, Eq. 10).

    ``M = sqrt((Rxx(0) - x̄²) / (Ruu(0) - ū²))`` and
    ``cos φ = (Rux(0) - ū x̄) / sqrt((Ruu(0) - ū²)(Rxx(0) - x̄²))``. The arccos gives
    only |φ| <= 180°, so the sign of φ and its wraps are taken from the lock-in estimate
    of the same segment; the result says so in its notes.
    """
    rows = []
    for f, t, u, y in _usable_segments(log, settle_cycles):
        ru = np.mean(u * u) - u.mean() ** 2
        rx = np.mean(y * y) - y.mean() ** 2
        rux = np.mean(u * y) - u.mean() * y.mean()
        if ru <= 0:
            raise DataError(f"{log.source}: no input at {f:g} Hz")
        mag = np.sqrt(rx / ru)
        cos_phi = np.clip(rux / np.sqrt(ru * rx), -1.0, 1.0) if rx > 0 else 1.0
        phi_abs = float(np.arccos(cos_phi))
        ref = np.angle(_lockin_phasor(t, y, f) / _lockin_phasor(t, u, f))
        phi = np.copysign(phi_abs, ref) if ref != 0 else phi_abs
        rows.append((f, mag * np.exp(1j * phi)))
    rows.sort()
    note = (
        "correlation estimator (Li et al. 2019 Eq. 10): arccos gives only |phase| <= 180 deg; "
        "the sign and the wraps are taken from the lock-in estimate"
    )
    return FRF(
        np.array([r[0] for r in rows]), np.array([r[1] for r in rows]), None, "correlation", (note,)
    )


def frf_h1(
    log: Log,
    *,
    nperseg: int | None = None,
    band_hz: tuple[float | None, float | None] = (None, None),
) -> FRF:
    """Broadband FRF ``H1 = Puy / Puu`` by Welch averaging, with the coherence.

    Parameters
    ----------
    log : Log
        Band-limited noise excitation.
    nperseg : int, optional
        Welch segment length [samples]; default a quarter of the log (7 averages with
        50 % overlap), at most 2 s of data.
    band_hz : (float, float)
        Keep only frequencies in this band [Hz] (either side may be None); DC is always
        dropped, and so are frequencies where the input PSD is more than 30 dB below its
        peak (not excited: H1 there is noise over noise).
    """
    from scipy.signal import csd, welch

    u, y = _single_channel(log)
    n = u.size
    if nperseg is None:
        nperseg = int(min(max(n // 4, 64), round(2.0 / log.dt)))
    if nperseg < 16 or nperseg > n:
        raise ParameterError(f"nperseg must lie in [16, {n}], got {nperseg}")
    fs = 1.0 / log.dt
    f, puu = welch(u, fs=fs, nperseg=nperseg, detrend="constant")
    _, pyy = welch(y, fs=fs, nperseg=nperseg, detrend="constant")
    _, puy = csd(u, y, fs=fs, nperseg=nperseg, detrend="constant")
    keep = (f > 0) & (puu >= EXCITED_DB_FLOOR * puu.max())
    lo, hi = band_hz
    if lo is not None:
        keep &= f >= lo
    if hi is not None:
        keep &= f <= hi
    if not keep.any():
        raise DataError(f"{log.source}: no excited frequencies in the band")
    if not np.any(pyy[keep] > 0):
        raise DataError(f"{log.source}: the output does not respond (its spectrum is zero)")
    with np.errstate(divide="ignore", invalid="ignore"):
        coh = np.where(pyy[keep] > 0, np.abs(puy[keep]) ** 2 / (puu[keep] * pyy[keep]), 0.0)
    note = (
        f"H1 by Welch: {nperseg}-sample Hann segments, 50 % overlap, "
        f"{fs / nperseg:.3g} Hz resolution; frequencies with input PSD 30 dB below peak dropped"
    )
    return FRF(f[keep], puy[keep] / puu[keep], np.clip(coh, 0.0, 1.0), "h1", (note,))
