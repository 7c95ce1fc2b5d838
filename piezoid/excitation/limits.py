"""Bench limits, soft ramps and the drive they produce (see :mod:`piezoid.excitation`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from piezoid import signals as sg
from piezoid.errors import ParameterError

__all__ = [
    "BenchLimits",
    "Drive",
    "SignalSpec",
    "apply_limits",
    "max_slew",
    "resolve_freqs",
]

#: Relative margin kept below a slew limit when scaling, so rounding never exceeds it.
_SLEW_MARGIN = 1e-9


@dataclass(frozen=True)
class BenchLimits:
    """What the amplifier and the stage may be given.

    Attributes
    ----------
    v_min, v_max : float
        Amplifier range [V].
    max_slew_v_per_s : float or None
        Largest |du/dt| [V/s] between consecutive samples (None: no limit). For a
        capacitive stack this bounds the amplifier current, i = C du/dt.
    max_freq_hz : float or None
        Highest fundamental, grid or band frequency of a signal [Hz] (None: no limit).
        Harmonics of triangles and sawtooths are not counted.
    """

    v_min: float = 0.0
    v_max: float = 150.0
    max_slew_v_per_s: float | None = None
    max_freq_hz: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.v_min) and math.isfinite(self.v_max)):
            raise ParameterError(f"--vmin/--vmax must be finite, got {self.v_min}:{self.v_max}")
        if not self.v_max > self.v_min:
            raise ParameterError(
                f"--vmax must exceed --vmin, got {self.v_min:g} and {self.v_max:g} V"
            )
        for name, v in (("--max-slew", self.max_slew_v_per_s), ("--max-freq", self.max_freq_hz)):
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} must be positive, got {v}")


@dataclass(frozen=True)
class SignalSpec:
    """One signal of :data:`piezoid.signals.EXCITATIONS` with all its parameters.

    Units as in :func:`piezoid.signals.excitation`: fs, frequencies [Hz], low/high [V],
    durations [s]. ``freqs_hz`` is the stepped-sine grid (already resolved, see
    :func:`resolve_freqs`) or the burst frequencies.
    """

    name: str
    fs_hz: float
    low: float
    high: float
    duration_s: float = 2.0
    freq_hz: float = 1.0
    freqs_hz: tuple[float, ...] = (2.0, 8.0, 30.0, 80.0)
    decay: float = 0.8
    band_hz: tuple[float, float] = (0.0, 1000.0)
    levels: tuple[float, ...] | None = None
    hold_s: float = 0.2
    seed: int = 0

    def generate(self) -> sg.Excitation:
        """The signal, exactly as ``piezoid simulate --signal`` generates it."""
        return sg.excitation(
            self.name,
            fs_hz=self.fs_hz,
            low=self.low,
            high=self.high,
            duration_s=self.duration_s,
            freq_hz=self.freq_hz,
            freqs_hz=self.freqs_hz,
            decay=self.decay,
            band_hz=self.band_hz,
            levels=self.levels,
            hold_s=self.hold_s,
            seed=self.seed,
        )

    def frequencies(self) -> tuple[float, ...]:
        """The fundamental, grid or band-edge frequencies the signal contains [Hz]."""
        if self.name == "two-tone":
            return sg.TWO_TONE_HZ
        if self.name in ("sine", "triangle", "sawtooth", "minor-loop"):
            return (self.freq_hz,)
        if self.name in ("bursts", "stepped-sine"):
            return tuple(self.freqs_hz)
        if self.name == "noise":
            return (self.band_hz[1],)
        return ()


@dataclass(frozen=True)
class Drive:
    """A drive signal, as written to or read from a drive file.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time [s], from 0 at the constant period ``1 / fs_hz``.
    u : ndarray, shape (n,) or (n, channels)
        Command voltage [V].
    fs_hz : float
        Sample rate [Hz].
    frequency_hz : ndarray or None
        Stepped-sine segment frequency of each sample [Hz], 0 on ramps.
    channels : tuple of str
        Channel names of the columns of ``u`` (``("",)`` for one shared column).
    source : str
        File name, or ``"<generated>"``.
    params : dict
        The signal's parameters (for comments and summaries).
    adjustments : tuple of str
        What was changed to meet the limits, one sentence each.
    """

    t: np.ndarray
    u: np.ndarray
    fs_hz: float
    frequency_hz: np.ndarray | None = None
    channels: tuple[str, ...] = ("",)
    source: str = "<generated>"
    params: dict[str, Any] = field(default_factory=dict)
    adjustments: tuple[str, ...] = ()

    @property
    def duration_s(self) -> float:
        """Length of the drive, ``n / fs`` [s]."""
        return float(self.t.shape[0] / self.fs_hz)


def max_slew(u: np.ndarray, fs_hz: float) -> float:
    """Largest ``|u(k) - u(k-1)| * fs`` over samples and channels [V/s]."""
    u2 = np.asarray(u, dtype=np.float64).reshape(len(u), -1)
    if u2.shape[0] < 2:
        return 0.0
    return float(np.abs(np.diff(u2, axis=0)).max() * fs_hz)


def resolve_freqs(
    name: str,
    freqs_hz: Sequence[float] | None,
    *,
    grid: str | None = None,
    band_hz: tuple[float, float] = (0.0, 1000.0),
    n_freqs: int = 40,
    dense: Sequence[tuple[float, float, float]] = (),
) -> tuple[float, ...]:
    """The frequency list of a signal from the command-line choices [Hz].

    For ``stepped-sine``: the Li et al. (Mech. Syst. Signal Process. 2019) grid for
    ``grid="li2019"``, else ``n_freqs`` log-spaced frequencies over ``band_hz`` (from
    at least 1 Hz) unless ``freqs_hz`` is given, plus the linear ``dense`` grids
    ``(f0, f1, step)``. Other signals: ``freqs_hz`` or the default bursts 2, 8, 30, 80 Hz.
    """
    freqs = tuple(freqs_hz) if freqs_hz is not None else None
    if name == "stepped-sine":
        if grid == "li2019":
            freqs = tuple(sg.grid_li2019())
        elif grid == "log" or freqs is None:
            freqs = tuple(sg.log_grid(max(band_hz[0], 1.0), band_hz[1], int(n_freqs)))
        extra: set[float] = set()
        for d in dense:
            extra |= set(sg.linear_grid(*d).tolist())
        if extra:
            freqs = tuple(sorted(set(freqs) | extra))
    return freqs or (2.0, 8.0, 30.0, 80.0)


def _v(x: float) -> str:
    return f"{x:.4g}"


def _limit_range(spec: SignalSpec, lim: BenchLimits, limit: bool, notes: list[str]) -> SignalSpec:
    """Check the requested span (and step levels) against the amplifier range."""
    if spec.name == "steps" and spec.levels is not None:
        lv = np.asarray(spec.levels, dtype=np.float64)
        out = (lv < lim.v_min) | (lv > lim.v_max)
        if out.any():
            bad = lv[out]
            if not limit:
                raise ParameterError(
                    f"steps: level {_v(bad[0])} V is outside the amplifier range "
                    f"{_v(lim.v_min)} to {_v(lim.v_max)} V (--vmin/--vmax); "
                    "pass --limit to clip the levels"
                )
            notes.append(
                f"{int(out.sum())} step level(s) clipped to {_v(lim.v_min)}..{_v(lim.v_max)} V"
            )
            return replace(spec, levels=tuple(np.clip(lv, lim.v_min, lim.v_max).tolist()))
        return spec
    if spec.low >= lim.v_min and spec.high <= lim.v_max:
        return spec
    lo, hi = max(spec.low, lim.v_min), min(spec.high, lim.v_max)
    if not limit or not hi > lo:
        hint = "; pass --limit to narrow it" if hi > lo else ""
        raise ParameterError(
            f"{spec.name}: requested range {_v(spec.low)} to {_v(spec.high)} V is outside the "
            f"amplifier range {_v(lim.v_min)} to {_v(lim.v_max)} V (--vmin/--vmax){hint}"
        )
    notes.append(f"range narrowed from {_v(spec.low)}..{_v(spec.high)} V to {_v(lo)}..{_v(hi)} V")
    return replace(spec, low=lo, high=hi)


def _limit_freq(spec: SignalSpec, lim: BenchLimits, limit: bool, notes: list[str]) -> SignalSpec:
    """Check the signal's frequencies against ``max_freq_hz``."""
    fmax = lim.max_freq_hz
    freqs = spec.frequencies()
    if fmax is None or not freqs or max(freqs) <= fmax:
        return spec
    above = [f for f in freqs if f > fmax]
    name = spec.name
    if name == "two-tone":
        raise ParameterError(
            f"two-tone contains 1.5 Hz, above --max-freq {fmax:g} Hz; its frequencies are fixed"
        )
    if name in ("bursts", "stepped-sine"):
        what = f"{len(above)} of {len(freqs)} frequencies exceed --max-freq {fmax:g} Hz"
        what += f" (up to {max(above):g} Hz)"
        keep = tuple(f for f in freqs if f <= fmax)
        if not limit or not keep:
            hint = "; pass --limit to drop them" if keep else ""
            raise ParameterError(f"{name}: {what}{hint}")
        notes.append(f"{what}: dropped")
        return replace(spec, freqs_hz=keep)
    if name == "noise":
        lo, hi = spec.band_hz
        what = f"noise band {lo:g}:{hi:g} Hz exceeds --max-freq {fmax:g} Hz"
        if not limit or lo >= fmax:
            hint = "; pass --limit to cut the band" if lo < fmax else ""
            raise ParameterError(f"{what}{hint}")
        notes.append(f"{what}: band cut to {lo:g}:{fmax:g} Hz")
        return replace(spec, band_hz=(lo, fmax))
    what = f"{name}: frequency {spec.freq_hz:g} Hz exceeds --max-freq {fmax:g} Hz"
    if not limit:
        raise ParameterError(f"{what}; pass --limit to lower it to {fmax:g} Hz")
    notes.append(f"frequency lowered from {spec.freq_hz:g} Hz to {fmax:g} Hz (--max-freq)")
    return replace(spec, freq_hz=fmax)


def _segments(spec: SignalSpec, exc: sg.Excitation) -> list[tuple[int, int, float]]:
    """Index ranges ``[start, stop)`` scaled together under a slew limit, with their frequency."""
    n = exc.u.size
    if spec.name == "stepped-sine" and exc.frequency_hz is not None:
        f = exc.frequency_hz
        edges = np.flatnonzero(np.diff(f) != 0) + 1
        starts = np.r_[0, edges]
        stops = np.r_[edges, n]
        return [(int(a), int(b), float(f[a])) for a, b in zip(starts, stops, strict=True)]
    if spec.name == "bursts":
        seg = n / spec.fs_hz / len(spec.freqs_hz)
        k = np.minimum(np.floor(exc.t / seg + 1e-9).astype(int), len(spec.freqs_hz) - 1)
        out = []
        for i, fr in enumerate(spec.freqs_hz):
            idx = np.flatnonzero(k == i)
            if idx.size:
                out.append((int(idx[0]), int(idx[-1]) + 1, float(fr)))
        return out
    return [(0, n, spec.frequencies()[0] if spec.frequencies() else 0.0)]


#: Signals scaled about the middle of their range under a slew limit: the periodic ones,
#: whose loops should stay centred in the range they were asked for. Bursts and minor
#: loops keep their low end, where each burst starts and ends and the loops nest.
_CENTRED = ("noise", "stepped-sine", "sine", "triangle", "sawtooth", "two-tone")


def _anchor(spec: SignalSpec) -> float:
    """The level a signal is scaled about under a slew limit [V]."""
    if spec.name in _CENTRED:
        return 0.5 * (spec.low + spec.high)
    return spec.low


def _rate_limit(u: np.ndarray, step: float) -> np.ndarray:
    """Causal slew-rate limiter: each sample moves at most ``step`` [V] from the last."""
    out = np.empty_like(u)
    prev = float(u[0])
    for k, target in enumerate(u.tolist()):
        prev += min(max(target - prev, -step), step)
        out[k] = prev
    return out


def _limit_slew(
    spec: SignalSpec, exc: sg.Excitation, u: np.ndarray, lim: BenchLimits, limit: bool
) -> tuple[np.ndarray, list[str]]:
    smax = lim.max_slew_v_per_s
    fs = spec.fs_hz
    slew = max_slew(u, fs)
    if smax is None or slew <= smax:
        return u, []
    k_at = int(np.argmax(np.abs(np.diff(u)))) + 1
    what = (
        f"{spec.name}: max |du/dt| {slew:.6g} V/s (at t = {k_at / fs:.6g} s) exceeds "
        f"--max-slew {smax:.6g} V/s"
    )
    if spec.name == "steps":
        if not limit:
            raise ParameterError(f"{what}; pass --limit to ramp each step at {smax:.6g} V/s")
        out = _rate_limit(u, smax / fs * (1.0 - _SLEW_MARGIN))
        longest = float(np.abs(np.diff(u)).max() / smax)
        return out, [
            f"steps rate-limited to {smax:g} V/s (the largest step takes {longest * 1e3:.3g} ms)"
        ]
    anchor = _anchor(spec)
    if not limit:
        k = smax / slew
        how = (
            "reduce the amplitude at the frequencies that need it"
            if spec.name in ("stepped-sine", "bursts")
            else f"scale the amplitude (to {100 * k:.3g} % or less)"
        )
        raise ParameterError(f"{what}; pass --limit to {how}, or lower the range or the frequency")
    dev = u - anchor
    scaled: list[tuple[float, float]] = []
    for a, b, fr in _segments(spec, exc):
        lo = max(a - 1, 0)
        s_seg = float(np.abs(np.diff(dev[lo:b])).max() * fs) if b - lo > 1 else 0.0
        if s_seg > smax:
            k = smax / s_seg * (1.0 - _SLEW_MARGIN)
            dev[a:b] *= k
            scaled.append((fr, k))
    s_after = max_slew(dev, fs)
    if s_after > smax:  # a segment boundary: one more, tiny, common scaling
        dev *= smax / s_after * (1.0 - _SLEW_MARGIN)
    out = anchor + dev
    if len(_segments(spec, exc)) == 1:
        k = scaled[0][1] if scaled else 1.0
        note = (
            f"amplitude scaled to {100 * k:.3g} % about {_v(anchor)} V "
            f"(span {_v(float(np.ptp(u)))} -> {_v(float(np.ptp(out)))} V) "
            f"to keep |du/dt| <= {smax:g} V/s"
        )
    else:
        worst = min(scaled, key=lambda p: p[1])
        note = (
            f"amplitude reduced at {len(scaled)} of {len(_segments(spec, exc))} frequencies "
            f"({min(p[0] for p in scaled):.4g} Hz and above; down to {100 * worst[1]:.3g} % at "
            f"{worst[0]:.4g} Hz) to keep |du/dt| <= {smax:g} V/s"
        )
    return out, [note]


def _raised_cosine(a: float, b: float, m: int, k: np.ndarray) -> np.ndarray:
    """Raised cosine from ``a`` (k = 0) to ``b`` (k = m) at the sample indices ``k`` [V]."""
    return a + (b - a) * 0.5 * (1.0 - np.cos(np.pi * k / m))


def _ramp_samples(delta: float, fs: float, smax: float | None, ramp_s: float) -> int:
    """Samples of a raised-cosine ramp of ``ramp_s`` [s], or the fewest that keep ``smax``."""
    m = round(ramp_s * fs)
    if smax is not None and abs(delta) > 0:
        ratio = smax / (abs(delta) * fs)
        if ratio < 1.0:
            # the largest step of the ramp is |delta| sin(pi / 2m)
            m = max(m, math.ceil(math.pi / (2.0 * math.asin(ratio))))
    return m


def _add_ramps(
    u: np.ndarray,
    freq: np.ndarray | None,
    fs: float,
    rest_v: float,
    ramp_s: float,
    lim: BenchLimits,
    limit: bool,
    name: str,
) -> tuple[np.ndarray, np.ndarray | None, list[str]]:
    """Soft start from and stop to ``rest_v``; checks the jump from rest under a slew limit."""
    smax = lim.max_slew_v_per_s
    notes: list[str] = []
    ends = []
    for where, delta in (("start", float(u[0]) - rest_v), ("stop", rest_v - float(u[-1]))):
        if ramp_s == 0 and where == "stop":
            ends.append(0)
            continue
        need = _ramp_samples(delta, fs, smax, 0.0)
        m = round(ramp_s * fs)
        if need > m:
            if ramp_s == 0:
                what = (
                    f"{name}: starts at {_v(float(u[0]))} V, a jump of {_v(abs(delta))} V from "
                    f"the rest voltage {_v(rest_v)} V, faster than --max-slew {smax:.6g} V/s"
                )
            else:
                what = (
                    f"{name}: a {ramp_s:g} s {where} ramp over {_v(abs(delta))} V exceeds "
                    f"--max-slew {smax:.6g} V/s"
                )
            if not limit:
                raise ParameterError(
                    f"{what}; pass --ramp {need / fs:.3g} or more, or --limit to lengthen it"
                )
            notes.append(
                f"{where} ramp lengthened from {ramp_s:g} s to {need / fs:.4g} s (--max-slew)"
            )
            m = need
        ends.append(m)
    m0, m1 = ends
    # rest first, the signal's first sample next; the signal's last sample, rest last
    head = _raised_cosine(rest_v, float(u[0]), m0, np.arange(m0)) if m0 else np.empty(0)
    tail = _raised_cosine(float(u[-1]), rest_v, m1, np.arange(1, m1 + 1)) if m1 else np.empty(0)
    out = np.concatenate([head, u, tail])
    f_out = None
    if freq is not None:
        f_out = np.concatenate([np.zeros(head.size), freq, np.zeros(tail.size)])
    return out, f_out, notes


def apply_limits(
    spec: SignalSpec,
    limits: BenchLimits,
    *,
    limit: bool = False,
    rest_v: float | None = None,
    ramp_s: float = 0.0,
) -> Drive:
    """Generate a signal within the bench limits, with optional soft ramps.

    Parameters
    ----------
    spec : SignalSpec
    limits : BenchLimits
    limit : bool
        Change the signal to meet the limits (reported in ``Drive.adjustments``) instead
        of refusing it.
    rest_v : float, optional
        Voltage the stage rests at before and after the drive [V] (default ``v_min``).
    ramp_s : float
        Length of each raised-cosine ramp from and to ``rest_v`` [s]; 0 for none. Under a
        slew limit the jump from ``rest_v`` to the first sample is checked too.

    Returns
    -------
    Drive
        With ``max |du/dt| <= max_slew_v_per_s`` and every sample in the amplifier range.

    Raises
    ------
    ParameterError
        A limit is exceeded and ``limit`` is False, or cannot be met; the message gives
        the reason and by how much.
    """
    rest = limits.v_min if rest_v is None else float(rest_v)
    if not (limits.v_min <= rest <= limits.v_max):
        raise ParameterError(
            f"--rest {rest:g} V is outside the amplifier range {_v(limits.v_min)} to "
            f"{_v(limits.v_max)} V"
        )
    if not (math.isfinite(ramp_s) and ramp_s >= 0):
        raise ParameterError(f"--ramp must be >= 0 s, got {ramp_s}")
    notes: list[str] = []
    spec = _limit_range(spec, limits, limit, notes)
    spec = _limit_freq(spec, limits, limit, notes)
    exc = spec.generate()
    u = exc.u.copy()
    out = (u < limits.v_min) | (u > limits.v_max)
    if out.any():
        excess = float(max(limits.v_min - u.min(), u.max() - limits.v_max))
        what = (
            f"{spec.name}: {int(out.sum())} samples leave the amplifier range "
            f"{_v(limits.v_min)} to {_v(limits.v_max)} V by up to {_v(excess)} V"
        )
        if not limit:
            raise ParameterError(f"{what}; pass --limit to clip them, or narrow --low/--high")
        u = np.clip(u, limits.v_min, limits.v_max)
        notes.append(f"{what}: clipped")
    u, slew_notes = _limit_slew(spec, exc, u, limits, limit)
    notes += slew_notes
    u, freq, ramp_notes = _add_ramps(
        u, exc.frequency_hz, spec.fs_hz, rest, ramp_s, limits, limit, spec.name
    )
    notes += ramp_notes
    t = np.arange(u.size, dtype=np.float64) / spec.fs_hz
    params = dict(exc.params)
    return Drive(
        t=t,
        u=u,
        fs_hz=spec.fs_hz,
        frequency_hz=freq,
        params=params,
        adjustments=tuple(notes),
    )
