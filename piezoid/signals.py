"""Excitation and reference signals used by the papers piezoid follows (REFERENCES.md).

All functions are pure: time in s, frequencies in Hz, amplitudes in the unit of the
signal (V for drive voltages, µm for displacement references). Each returns a float64
array sampled at the times given, or a :class:`SteppedSine` for segment signals.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from piezoid.errors import OptionError, ParameterError
from piezoid.registry import EXCITATIONS

__all__ = [
    "EXCITATIONS",
    "Excitation",
    "SteppedSine",
    "bandlimited_noise",
    "bursts",
    "check_nyquist",
    "decaying_triangle",
    "excitation",
    "grid_li2019",
    "linear_grid",
    "log_grid",
    "sawtooth",
    "signal_samples",
    "sine",
    "stepped_sine",
    "steps",
    "time_vector",
    "triangle",
    "two_tone",
]


def _positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ParameterError(f"{name} must be positive, got {value}")


#: The fixed tones of :func:`two_tone` [Hz]: cos(πt) and cos(3πt).
TWO_TONE_HZ = (0.5, 1.5)


def check_nyquist(name: str, freqs_hz: Sequence[float], fs_hz: float, option: str) -> None:
    """Refuse a frequency at or above the Nyquist frequency ``fs / 2`` [Hz].

    Sampled at ``fs``, a sine at ``f >= fs / 2`` is indistinguishable from one at
    ``|f - m fs|`` (at 5 kHz a 4999 Hz sine is a 1 Hz one), so the file would hold
    another signal than its label says.

    Raises
    ------
    OptionError
        Naming the signal, the option, the frequency and the limit (exit code 2).
    """
    _positive("fs", fs_hz)
    nyq = fs_hz / 2.0
    for f in freqs_hz:
        if np.isfinite(f) and f >= nyq:
            raise OptionError(
                f"{name}: {option} {f:g} Hz is at or above the Nyquist frequency fs/2 = "
                f"{nyq:g} Hz (--fs {fs_hz:g}); sampled, it would alias to another frequency. "
                "Lower the frequency or raise --fs"
            )


def time_vector(duration_s: float, fs_hz: float) -> np.ndarray:
    """Sample times ``k / fs`` for ``k = 0 .. round(duration * fs) - 1`` [s]."""
    _positive("duration", duration_s)
    _positive("fs", fs_hz)
    n = round(duration_s * fs_hz)
    if n < 2:
        raise ParameterError(f"duration {duration_s} s at {fs_hz} Hz gives fewer than 2 samples")
    return np.arange(n, dtype=np.float64) / fs_hz


def two_tone(t: np.ndarray, a: float, b: float) -> np.ndarray:
    """Zhu et al. 2024's identification signal ``a - b cos(3πt) - b cos(πt)``.

    It starts at ``a - 2b`` with zero slope, has a 2 s period and visits
    several reversal levels per period, so both major and minor loops are excited.
    """
    return a - b * np.cos(3 * np.pi * t) - b * np.cos(np.pi * t)


def sine(
    t: np.ndarray, freq_hz: float, amplitude: float, offset: float = 0.0, phase_rad: float = 0.0
) -> np.ndarray:
    """``offset + amplitude * sin(2π f t + phase)``."""
    _positive("freq", freq_hz)
    return offset + amplitude * np.sin(2 * np.pi * freq_hz * t + phase_rad)


def _unit_triangle(phase: np.ndarray) -> np.ndarray:
    """Triangle of period 1 in the phase, 0 at phase 0, 1 at phase 0.5."""
    frac = phase - np.floor(phase)
    return 1.0 - np.abs(2.0 * frac - 1.0)


def triangle(t: np.ndarray, freq_hz: float, amplitude: float, offset: float = 0.0) -> np.ndarray:
    """Symmetric triangle from ``offset`` up to ``offset + amplitude`` and back [unit of amplitude].

    Starting at its minimum keeps a unipolar piezo drive (0-150 V) inside its range.
    """
    _positive("freq", freq_hz)
    return offset + amplitude * _unit_triangle(freq_hz * t)


def sawtooth(
    t: np.ndarray, freq_hz: float, amplitude: float, offset: float = 0.0, rise: float = 0.9
) -> np.ndarray:
    """Sawtooth rising over ``rise`` of each period and falling over the rest.

    ``rise = 1`` is a pure ramp with an instantaneous return; ``rise = 0.5`` is the
    triangle. Zareinejad et al. 2009 identifies on a 0.5 Hz sawtooth-like ramp.
    """
    _positive("freq", freq_hz)
    if not 0.0 < rise <= 1.0:
        raise ParameterError(f"rise must be in (0, 1], got {rise}")
    frac = freq_hz * t - np.floor(freq_hz * t)
    up = frac / rise
    down = (1.0 - frac) / (1.0 - rise) if rise < 1.0 else np.zeros_like(frac)
    return offset + amplitude * np.where(frac < rise, up, down)


def decaying_triangle(
    t: np.ndarray, freq_hz: float, amplitude: float, offset: float = 0.0, decay: float = 0.8
) -> np.ndarray:
    """Triangle whose peak shrinks by ``decay`` each period: nested minor loops.

    Every period starts at ``offset`` and peaks at ``offset + amplitude * decay**k``.
    """
    _positive("freq", freq_hz)
    if not 0.0 < decay <= 1.0:
        raise ParameterError(f"decay must be in (0, 1], got {decay}")
    k = np.floor(freq_hz * t)
    return offset + amplitude * decay**k * _unit_triangle(freq_hz * t)


def bursts(
    t: np.ndarray,
    freqs_hz: Sequence[float],
    amplitude: float,
    offset: float = 0.0,
) -> np.ndarray:
    """Full-range sine bursts, one per frequency, of equal length in time.

    Each burst is ``offset + amplitude * (1 - cos(2π f τ)) / 2`` over whole periods of
    its frequency (τ from the burst's start), so it starts and ends at ``offset`` with zero slope
    and sweeps the whole range: a multi-rate identification log.
    """
    freqs = [float(f) for f in freqs_hz]
    if not freqs:
        raise ParameterError("bursts need at least one frequency")
    for f in freqs:
        _positive("burst frequency", f)
    span = (t[-1] - t[0]) + (t[1] - t[0])
    seg = span / len(freqs)
    out = np.full_like(t, offset, dtype=np.float64)
    for k, f in enumerate(freqs):
        t0 = t[0] + k * seg
        periods = np.floor(seg * f)
        if periods < 1:
            raise ParameterError(f"burst of {seg:.3g} s is shorter than one period at {f} Hz")
        tau = t - t0
        inside = (tau >= 0) & (tau < periods / f)
        out[inside] = offset + amplitude * 0.5 * (1.0 - np.cos(2 * np.pi * f * tau[inside]))
    return out


def steps(t: np.ndarray, levels: Sequence[float], hold_s: float) -> np.ndarray:
    """Staircase: ``levels[k]`` for ``k * hold <= t < (k + 1) * hold``, last level held."""
    _positive("hold", hold_s)
    lv = np.asarray(levels, dtype=np.float64)
    if lv.size == 0:
        raise ParameterError("steps need at least one level")
    idx = np.minimum(np.floor((t - t[0]) / hold_s + 1e-9).astype(int), lv.size - 1)
    return lv[idx]


def bandlimited_noise(
    n: int,
    fs_hz: float,
    band_hz: tuple[float, float],
    rms: float,
    offset: float = 0.0,
    seed: int = 0,
) -> np.ndarray:
    """Gaussian noise with a flat spectrum inside ``band_hz`` and none outside.

    The band is cut exactly in the DFT domain, then the signal is scaled to the
    requested RMS about ``offset``. Deterministic for a given seed.
    """
    _positive("fs", fs_hz)
    _positive("rms", rms)
    lo, hi = band_hz
    if not 0 <= lo < hi <= fs_hz / 2:
        raise ParameterError(f"band must satisfy 0 <= f0 < f1 <= fs/2, got {lo}:{hi}")
    rng = np.random.default_rng(seed)
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1.0 / fs_hz)
    spec[(f < lo) | (f > hi)] = 0.0
    x = np.fft.irfft(spec, n)
    x -= x.mean()
    return offset + x * (rms / np.sqrt(np.mean(x**2)))


def log_grid(f0_hz: float, f1_hz: float, n: int) -> np.ndarray:
    """``n`` log-spaced frequencies from ``f0`` to ``f1`` [Hz]."""
    _positive("f0", f0_hz)
    if not f1_hz > f0_hz or n < 2:
        raise ParameterError(f"need f1 > f0 and n >= 2, got {f0_hz}:{f1_hz}, n={n}")
    return np.geomspace(f0_hz, f1_hz, n)


def linear_grid(f0_hz: float, f1_hz: float, step_hz: float) -> np.ndarray:
    """Frequencies ``f0, f0 + step, ..., f1`` [Hz] (f1 included when it falls on the grid)."""
    if not (0 < f0_hz < f1_hz and step_hz > 0):
        raise ParameterError(f"need 0 < f0 < f1 and step > 0, got {f0_hz}:{f1_hz}:{step_hz}")
    return np.arange(f0_hz, f1_hz + 0.5 * step_hz, step_hz)


def grid_li2019() -> np.ndarray:
    """Li et al. 2019's 76 stepped-sine frequencies [Hz].

    0.5, 1, then 2-54 in steps of 2, 55-60 in steps of 1, 62-100 in steps of 2,
    125-500 in steps of 25 and 600-1000 in steps of 100 (Li et al. 2019, section 4).
    """
    parts = [
        [0.5, 1.0],
        np.arange(2, 55, 2),
        np.arange(55, 61, 1),
        np.arange(62, 101, 2),
        np.arange(125, 501, 25),
        np.arange(600, 1001, 100),
    ]
    return np.concatenate([np.asarray(p, dtype=np.float64) for p in parts])


@dataclass(frozen=True)
class SteppedSine:
    """A stepped-sine excitation.

    Attributes
    ----------
    t : ndarray
        Time [s].
    u : ndarray
        Signal.
    frequency_hz : ndarray
        Frequency of the segment each sample belongs to [Hz].
    """

    t: np.ndarray
    u: np.ndarray
    frequency_hz: np.ndarray


def _segment_samples(f: float, fs_hz: float, periods: int, min_segment_s: float) -> int:
    """Samples of one stepped-sine segment: whole periods, at least ``min_segment_s`` long."""
    periods = max(periods, int(np.ceil(min_segment_s * f)))
    return round(periods * fs_hz / f)


def signal_samples(
    name: str, fs_hz: float, duration_s: float, freqs_hz: Sequence[float] = ()
) -> int:
    """How many samples :func:`excitation` would generate, without generating them.

    ``stepped-sine`` sums its segments (as :func:`stepped_sine` with its defaults);
    every other signal is ``duration_s`` long.
    """
    if name == "stepped-sine":
        f = np.asarray(freqs_hz, dtype=np.float64)
        f = f[np.isfinite(f) & (f > 0)]
        # stepped_sine's defaults: 2 settling + 6 scored periods, segments >= 0.05 s
        return sum(_segment_samples(float(x), fs_hz, 8, 0.05) for x in f)
    return round(float(duration_s) * float(fs_hz))


def stepped_sine(
    freqs_hz: Sequence[float],
    fs_hz: float,
    amplitude: float,
    offset: float = 0.0,
    *,
    cycles: int = 6,
    settle_cycles: int = 2,
    min_segment_s: float = 0.05,
) -> SteppedSine:
    """Sine segments at each frequency, back to back, with a ``frequency_hz`` label.

    Each segment holds ``settle_cycles + cycles`` whole periods (stretched to at least
    ``min_segment_s`` by adding whole periods) and starts at phase 0, so a lock-in
    estimator can drop the settling periods and integrate over whole periods.
    """
    _positive("fs", fs_hz)
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    if freqs.size == 0 or (freqs <= 0).any() or (freqs >= fs_hz / 2).any():
        raise ParameterError(f"frequencies must lie in (0, fs/2) = (0, {fs_hz / 2:g}) Hz")
    if cycles < 1 or settle_cycles < 0:
        raise ParameterError("cycles must be >= 1 and settle_cycles >= 0")
    us, fl = [], []
    for f in freqs:
        n = _segment_samples(f, fs_hz, settle_cycles + cycles, min_segment_s)
        tau = np.arange(n) / fs_hz
        us.append(offset + amplitude * np.sin(2 * np.pi * f * tau))
        fl.append(np.full(n, f))
    u = np.concatenate(us)
    return SteppedSine(t=np.arange(u.size) / fs_hz, u=u, frequency_hz=np.concatenate(fl))


@dataclass(frozen=True)
class Excitation:
    """A generated excitation.

    Attributes
    ----------
    t : ndarray
        Time [s].
    u : ndarray
        Signal [unit of ``low``/``high``].
    frequency_hz : ndarray or None
        Segment frequency of stepped sines [Hz].
    params : dict
        The signal's parameters in the paper's symbols (for the log's comments).
    """

    t: np.ndarray
    u: np.ndarray
    frequency_hz: np.ndarray | None
    params: dict[str, object]


def excitation(
    name: str,
    *,
    fs_hz: float,
    low: float,
    high: float,
    duration_s: float = 2.0,
    freq_hz: float = 1.0,
    freqs_hz: Sequence[float] = (2.0, 8.0, 30.0, 80.0),
    decay: float = 0.8,
    band_hz: tuple[float, float] = (0.0, 1000.0),
    levels: Sequence[float] | None = None,
    hold_s: float = 0.2,
    seed: int = 0,
) -> Excitation:
    """Build one of :data:`EXCITATIONS` spanning ``[low, high]``.

    Periodic signals start at ``low`` with zero slope (the stage at rest). ``noise``
    is centred on the middle of the range with an RMS of a sixth of the span, so
    ±3σ stays inside; ``steps`` holds each of ``levels`` (default: 0, 50, 25, 75, 0 %
    of the span) for ``hold_s``; ``stepped-sine`` runs over ``freqs_hz`` and ignores
    ``duration_s``.
    """
    if name not in EXCITATIONS:
        raise ParameterError(f"unknown signal {name!r}; signals are {', '.join(EXCITATIONS)}")
    if not (np.isfinite(low) and np.isfinite(high) and high > low):
        raise ParameterError(f"signal range must have high > low, got {low}:{high}")
    if name in ("sine", "triangle", "sawtooth", "minor-loop"):
        check_nyquist(name, [freq_hz], fs_hz, "--freq")
    elif name in ("bursts", "stepped-sine"):
        check_nyquist(name, list(freqs_hz), fs_hz, "--freqs")
    elif name == "two-tone":
        check_nyquist(name, TWO_TONE_HZ, fs_hz, "its fixed tone")
    span = high - low
    if name == "stepped-sine":
        ss = stepped_sine(freqs_hz, fs_hz, span / 2, low + span / 2)
        return Excitation(
            ss.t,
            ss.u,
            ss.frequency_hz,
            {"amplitude": span / 2, "offset": low + span / 2, "n_freqs": len(freqs_hz)},
        )
    t = time_vector(duration_s, fs_hz)
    params: dict[str, object] = {}
    if name == "two-tone":
        b = span / 4.0  # cos 3πt + cos πt spans [-2, 2]
        a = low + 2.0 * b
        u = two_tone(t, a, b)
        params = {"a": a, "b": b}
    elif name == "sine":
        u = sine(t, freq_hz, span / 2, low + span / 2, -np.pi / 2)
        params = {"freq_hz": freq_hz}
    elif name == "triangle":
        u = triangle(t, freq_hz, span, low)
        params = {"freq_hz": freq_hz}
    elif name == "sawtooth":
        u = sawtooth(t, freq_hz, span, low)
        params = {"freq_hz": freq_hz, "rise": 0.9}
    elif name == "minor-loop":
        u = decaying_triangle(t, freq_hz, span, low, decay)
        params = {"freq_hz": freq_hz, "decay": decay}
    elif name == "bursts":
        u = bursts(t, freqs_hz, span, low)
        params = {"freqs_hz": list(freqs_hz)}
    elif name == "noise":
        u = bandlimited_noise(t.size, fs_hz, band_hz, span / 6, low + span / 2, seed)
        params = {"band_hz": list(band_hz), "rms": span / 6}
    else:  # steps
        fr = (0.0, 0.5, 0.25, 0.75, 0.0) if levels is None else None
        lv = [low + span * f for f in fr] if fr is not None else list(levels or ())
        u = steps(t, lv, hold_s)
        params = {"levels": lv, "hold_s": hold_s}
    return Excitation(t, u, None, params)
