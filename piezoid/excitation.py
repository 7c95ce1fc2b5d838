"""Drive signals for a real bench: amplifier limits, soft ramps and identification plans.

A *drive* is what a DAQ plays into the amplifier: time [s] and command voltage [V] (one
column, or one per actuator), optionally the stepped-sine ``frequency_hz`` label. This
module builds drives from the signals of :mod:`piezoid.signals` under bench limits
(amplifier range, slew rate, highest frequency), adds raised-cosine ramps from and to
the rest voltage, assembles the set of drives a whole identification needs (a *plan*),
and reads drive files back for the virtual stage.

Limits are either enforced by refusal (:class:`~piezoid.errors.ParameterError` with the
reason and the size of the excess) or, with ``limit=True``, met by changing the signal
in the least intrusive way, each change reported in :attr:`Drive.adjustments`:

* range: the requested span is narrowed to the amplifier range; samples still outside
  (the Gaussian tails of noise) are clipped;
* highest frequency: grid frequencies above it are dropped (stepped sine, bursts), the
  noise band is cut, a single-frequency signal is lowered to it;
* slew rate: the amplitude is scaled about the signal's rest level (the low end, or the
  centre for noise and stepped sines) — per frequency for stepped sines and bursts, so
  low frequencies keep their full amplitude; steps are rate-limited instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from piezoid import signals as sg
from piezoid.errors import DataError, ParameterError

__all__ = [
    "PLANS",
    "BenchLimits",
    "Drive",
    "PlanItem",
    "SignalSpec",
    "apply_limits",
    "check_drive",
    "dense_grid",
    "drive_columns",
    "identification_plan",
    "load_plan",
    "max_slew",
    "plan_document",
    "plan_logs",
    "read_drive",
    "resolve_freqs",
]

#: Plan names accepted by :func:`identification_plan` (and ``excitation --plan``).
PLANS = ("identification",)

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
            return (0.5, 1.5)  # cos(πt) and cos(3πt)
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


def _anchor(spec: SignalSpec) -> float:
    """The level a signal starts from and is scaled about [V]."""
    if spec.name in ("noise", "stepped-sine"):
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


def drive_columns(drive: Drive) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Columns and print formats of a drive file: ``t_s, u_V[, frequency_hz]``.

    Voltages are printed to full float64 precision (17 significant digits), so a drive
    read back is the generated one bit for bit; time is printed to 1 ns.
    """
    cols: dict[str, np.ndarray] = {"t_s": drive.t}
    fmt = {"t_s": "%.9f"}
    u2 = drive.u.reshape(drive.t.size, -1)
    for k, ch in enumerate(drive.channels):
        name = f"u_{ch}_V" if ch else "u_V"
        cols[name], fmt[name] = u2[:, k], "%.17g"
    if drive.frequency_hz is not None:
        cols["frequency_hz"], fmt["frequency_hz"] = drive.frequency_hz, "%.6g"
    return cols, fmt


def read_drive(
    path: str | Path, *, fs_hz: float | None = None, allow_jitter: bool = False
) -> Drive:
    """Read a drive file: a time column, one voltage column or one per channel.

    Columns are recognised as in :func:`piezoid.data.read_log` (``t|time``,
    ``u|v|voltage|input`` with a unit suffix, ``u_PEA2_V`` for channel PEA2, an
    optional ``frequency_hz``); other columns are ignored. The sample rate is the mean
    period's inverse, rounded to 9 significant digits (the precision of a printed time
    column), so a file written at 5 kHz is simulated at exactly 5000 Hz.

    Raises
    ------
    DataError
        Missing or ambiguous columns, NaN or non-numeric cells (with the row), time
        not increasing or jittering by more than 1 % (unless ``allow_jitter``).
    """
    from piezoid.data import numeric_column, read_table
    from piezoid.data.columns import _parse_name, _role_of
    from piezoid.data.csvio import _time_axis

    frame, source, sha = read_table(path)
    names = list(frame.columns)
    parsed = {n: _parse_name(n) for n in names}
    times = [n for n in names if _role_of(parsed[n]) == "time"]
    inputs = [n for n in names if _role_of(parsed[n]) == "input"]
    freqs = [n for n in names if _role_of(parsed[n]) == "frequency"]
    if not inputs:
        raise DataError(
            f"{source}: no drive column found (looked for u|v|voltage|input); "
            f"columns are {', '.join(names)}"
        )
    plain = [n for n in inputs if not parsed[n].channel]
    if len(plain) > 1 or (plain and len(inputs) > 1):
        raise DataError(f"{source}: ambiguous drive columns {', '.join(inputs)}")
    if len(times) > 1 or len(freqs) > 1:
        raise DataError(f"{source}: ambiguous time or frequency columns")
    if len(frame) < 2:
        raise DataError(f"{source}: too few samples: {len(frame)} rows")
    u = np.column_stack([numeric_column(frame[c].to_numpy(), c, source) for c in inputs])
    freq = numeric_column(frame[freqs[0]].to_numpy(), freqs[0], source) if freqs else None
    _, (u,), freq, dt, _ = _time_axis(
        frame,
        times[0] if times else None,
        [u],
        freq,
        source=source,
        fs=fs_hz,
        allow_jitter=allow_jitter,
    )
    fs = float(f"{1.0 / dt:.9g}")
    channels = tuple(parsed[c].channel for c in inputs) if not plain else ("",)
    return Drive(
        t=np.arange(u.shape[0], dtype=np.float64) / fs,
        u=u[:, 0] if u.shape[1] == 1 else u,
        fs_hz=fs,
        frequency_hz=freq,
        channels=channels,
        source=source,
        params={"columns": inputs, "sha256": sha},
    )


def check_drive(drive: Drive, stage: Any) -> np.ndarray:
    """The drive's voltages in the stage's actuator order, checked against the stage.

    Parameters
    ----------
    drive : Drive
    stage : piezoid.stage.StageSpec

    Returns
    -------
    ndarray, shape (n,) or (n, actuators)
        Command voltage [V]: one shared column, or one column per actuator.

    Raises
    ------
    DataError
        The channels do not match the stage's actuators, a sample lies outside the
        amplifier range (row and column named), or the sample rate is too low for the
        stage's dynamics.
    """
    from piezoid.stage import check_sample_rate

    src = drive.source
    u2 = drive.u.reshape(drive.t.size, -1)
    names = [a.name for a in stage.actuators]
    cols = list(drive.params.get("columns", ["u_V"] * u2.shape[1]))
    if drive.channels != ("",):
        missing = [n for n in names if n not in drive.channels]
        extra = [c for c in drive.channels if c not in names]
        if missing or extra:
            raise DataError(
                f"{src}: drive channels {', '.join(drive.channels)} do not match the "
                f"actuators of stage {stage.name} ({', '.join(names)})"
            )
        order = [drive.channels.index(n) for n in names]
        u2, cols = u2[:, order], [cols[i] for i in order]
    bad = (u2 < stage.v_min) | (u2 > stage.v_max)
    if bad.any():
        row, col = (int(v[0]) for v in np.nonzero(bad))
        raise DataError(
            f"{src}: row {row + 1}: column {cols[col]!r} is {u2[row, col]:.6g} V, outside the "
            f"amplifier range {_v(stage.v_min)} to {_v(stage.v_max)} V of stage {stage.name} "
            f"({int(bad.sum())} samples outside)"
        )
    try:
        check_sample_rate(stage, drive.fs_hz)
    except ParameterError as exc:
        raise DataError(f"{src}: {exc}") from None
    return u2[:, 0] if drive.channels == ("",) else u2


# --------------------------------------------------------------------------- plans


@dataclass(frozen=True)
class PlanItem:
    """One file of an excitation plan.

    Attributes
    ----------
    stem : str
        File stem: the drive is ``<stem>.drive.csv``, the recorded log ``<stem>.csv``.
    role : str
        What the pipeline uses it for: ``identification`` (rate-dependent hysteresis),
        ``identification-quasi-static``, ``plant``, ``plant-broadband`` or ``validation``.
    purpose : str
        One line for the summary.
    models : tuple of str
        The models the log serves (``pi``, ``mpi``, ``rdpi``, ``tdnn``, ``plant``,
        ``time-domain``).
    options : dict
        The ``piezoid excitation`` options that make this file (option name without
        dashes to value).
    spec : SignalSpec
    """

    stem: str
    role: str
    purpose: str
    models: tuple[str, ...]
    options: dict[str, Any]
    spec: SignalSpec


def dense_grid(freq_hz: float, fs_hz: float) -> tuple[float, float, float]:
    """A linear grid ``(f0, f1, step)`` over ±20 % of a resonance at ``freq_hz`` [Hz].

    The step is about 1 % of the resonance (rounded to 1, 2 or 5 times a power of ten),
    fine enough to resolve a peak of damping ratio down to about 0.01; the grid stays
    below 0.4 fs.
    """
    raw = 0.01 * freq_hz
    p = 10.0 ** math.floor(math.log10(raw))
    step = min((m * p for m in (1, 2, 5, 10)), key=lambda s: abs(math.log(s / raw)))
    f0 = max(step, math.floor(0.8 * freq_hz / step) * step)
    f1 = min(math.ceil(1.2 * freq_hz / step) * step, 0.4 * fs_hz)
    if not f1 > f0:
        raise ParameterError(f"resonance at {freq_hz:g} Hz is too close to fs/2 for a dense grid")
    return (round(f0, 10), round(f1, 10), round(step, 10))


def identification_plan(
    fs_hz: float,
    limits: BenchLimits,
    *,
    quick: bool = False,
    dense: Sequence[tuple[float, float, float]] = (),
) -> list[PlanItem]:
    """The drives a whole identification needs, with the pipeline's file names.

    Slow two-tone (creep, static hysteresis; Zhu et al., Actuators 2024), full-range
    multi-rate bursts (rate dependence), a small-amplitude stepped sine around mid-range
    and band-limited noise (plant), nested minor loops, sines from 1 to 100 Hz and steps
    (validation). At the default 0-150 V and 5 kHz these are the signals of the sample
    dataset ``datasets/stack-a``. ``quick`` shortens every signal and coarsens the grid (a
    first look, e.g. to find the resonances for ``dense`` grids: ``(f0, f1, step)`` [Hz]
    added to the stepped sine).
    """
    lo, hi = limits.v_min, limits.v_max
    span = hi - lo
    f_top = min(1000.0, 0.4 * fs_hz)
    if f_top <= 5.0:
        raise ParameterError(f"fs {fs_hz:g} Hz is too low for an identification plan")

    def mid(a: float, b: float) -> tuple[float, float]:
        return round(lo + a * span, 10), round(lo + b * span, 10)

    items: list[PlanItem] = []

    def add(stem: str, role: str, purpose: str, models: tuple[str, ...], **opts: Any) -> None:
        opts = {"signal": opts.pop("signal"), **opts}
        band = tuple(opts.get("band", (0.0, 1000.0)))
        freqs = opts.get("freqs")
        spec = SignalSpec(
            name=opts["signal"],
            fs_hz=fs_hz,
            low=opts.get("low", lo),
            high=opts.get("high", hi),
            duration_s=opts.get("duration", 2.0),
            freq_hz=opts.get("freq", 1.0),
            freqs_hz=resolve_freqs(
                opts["signal"],
                freqs,
                grid=opts.get("grid"),
                band_hz=band,  # type: ignore[arg-type]
                n_freqs=opts.get("n", 40),
                dense=dense if opts["signal"] == "stepped-sine" else (),
            ),
            decay=opts.get("decay", 0.8),
            band_hz=band,  # type: ignore[arg-type]
            hold_s=opts.get("hold", 0.2),
            seed=opts.get("seed", 0),
        )
        if dense and opts["signal"] == "stepped-sine":
            opts["dense"] = [tuple(d) for d in dense]
        items.append(PlanItem(stem, role, purpose, models, opts, spec))

    q = 0.5 if quick else 1.0
    add(
        "ident_two_tone",
        "identification-quasi-static",
        "slow two-tone (0.5 + 1.5 Hz): static hysteresis, major and minor loops, creep",
        ("pi", "mpi"),
        signal="two-tone",
        duration=4.0 * q,
    )
    add(
        "ident_multirate",
        "identification",
        "full-range bursts at 2, 8, 30, 80 Hz: rate-dependent hysteresis",
        ("rdpi", "tdnn"),
        signal="bursts",
        freqs=(2.0, 8.0, 30.0, 80.0),
        duration=4.0 * q,
    )
    s_lo, s_hi = mid(0.4, 0.6)
    add(
        "stepped_sine",
        "plant",
        "small-amplitude stepped sine about mid-range: frequency response (lock-in)",
        ("plant",),
        signal="stepped-sine",
        grid="log",
        band=(5.0, f_top),
        n=12 if quick else 40,
        low=s_lo,
        high=s_hi,
    )
    n_lo, n_hi = mid(0.3, 0.7)
    add(
        "noise",
        "plant-broadband",
        "band-limited noise about mid-range: broadband frequency response (H1, coherence)",
        ("plant",),
        signal="noise",
        band=(0.0, f_top),
        low=n_lo,
        high=n_hi,
        duration=1.0 if quick else 4.0,
        seed=1,
    )
    add(
        "minor_loops",
        "validation",
        "nested minor loops (1 Hz, decay 0.75): held-out hysteresis validation",
        ("pi", "mpi", "rdpi", "tdnn"),
        signal="minor-loop",
        freq=1.0,
        decay=0.75,
        duration=3.0 if quick else 6.0,
    )
    sines = (1.0, 10.0, 50.0) if quick else (1.0, 5.0, 10.0, 20.0, 50.0, 100.0)
    for f in sines:
        if f > 0.4 * fs_hz:
            continue
        dur = (1.0 if quick else 2.0) if f == 1.0 else (0.5 if quick else 1.0)
        add(
            f"sine_{f:g}hz",
            "validation",
            f"full-range {f:g} Hz sine: held-out validation of the rate dependence",
            ("pi", "mpi", "rdpi", "tdnn"),
            signal="sine",
            freq=f,
            duration=dur,
        )
    add(
        "steps",
        "validation",
        "steps 0 -> 50 -> 25 -> 75 -> 0 % of the range: step response, creep, time constants",
        ("time-domain",),
        signal="steps",
        hold=0.2,
        duration=1.0,
    )
    return items


def plan_document(
    name: str,
    items: Sequence[PlanItem],
    drives: Sequence[Drive],
    *,
    limits: BenchLimits,
    rest_v: float,
    ramp_s: float,
    commands: Sequence[str],
    refine: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``plan.json`` document: each file's purpose, duration and the models it serves."""
    from piezoid import __version__

    files = []
    for it, dr, cmd in zip(items, drives, commands, strict=True):
        files.append(
            {
                "drive": f"{it.stem}.drive.csv",
                "log": f"{it.stem}.csv",
                "signal": it.spec.name,
                "role": it.role,
                "purpose": it.purpose,
                "models": list(it.models),
                "duration_s": round(dr.duration_s, 9),
                "n": int(dr.t.size),
                "max_slew_v_per_s": max_slew(dr.u, dr.fs_hz),
                "range_v": [float(np.min(dr.u)), float(np.max(dr.u))],
                "starts_v": float(dr.u.reshape(dr.t.size, -1)[0, 0]),
                "command": cmd,
                "adjustments": list(dr.adjustments),
            }
        )
    doc: dict[str, Any] = {
        "piezoid": "excitation-plan",
        "schema": 1,
        "version": __version__,
        "plan": name,
        "fs_hz": drives[0].fs_hz if drives else None,
        "limits": {
            "v_min": limits.v_min,
            "v_max": limits.v_max,
            "max_slew_v_per_s": limits.max_slew_v_per_s,
            "max_freq_hz": limits.max_freq_hz,
        },
        "rest_v": rest_v,
        "ramp_s": ramp_s,
        "total_duration_s": round(sum(d.duration_s for d in drives), 9),
        "files": files,
    }
    if refine:
        doc["refine"] = dict(refine)
    return doc


#: Pipeline roles of a plan's files, the preferred one first.
_IDENT_ROLES = ("identification", "identification-quasi-static")
_PLANT_ROLES = ("plant", "plant-broadband")


def load_plan(path: str | Path) -> dict[str, Any]:
    """Read and check a ``plan.json`` written by :func:`plan_document`.

    Raises
    ------
    DataError
        Not JSON, not an excitation plan of schema 1, or files without ``log`` and ``role``.
    """
    import json

    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataError(f"{p}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataError(f"{p.name}: not a JSON plan ({exc})") from None
    if not isinstance(doc, dict) or doc.get("piezoid") != "excitation-plan":
        raise DataError(f'{p.name}: not an excitation plan (no "piezoid": "excitation-plan")')
    if doc.get("schema") != 1:
        raise DataError(f"{p.name}: plan schema {doc.get('schema')!r} is not supported (1)")
    files = doc.get("files")
    if not isinstance(files, list) or not files:
        raise DataError(f"{p.name}: 'files' must be a non-empty list")
    for i, f in enumerate(files):
        if not (isinstance(f, dict) and isinstance(f.get("log"), str) and "role" in f):
            raise DataError(f"{p.name}: files[{i}] needs a 'log' file name and a 'role'")
        if Path(f["log"]).name != f["log"]:
            raise DataError(f"{p.name}: files[{i}]: log {f['log']!r} must be a plain file name")
    return doc


def plan_logs(directory: str | Path) -> tuple[Path, list[Path], Path]:
    """The recorded logs of a plan directory, by pipeline role (file names from plan.json).

    Returns the identification log (rate-dependent if recorded, else quasi-static), the
    recorded validation logs in plan order, and the plant log (stepped sine if recorded,
    else noise).

    Raises
    ------
    DataError
        When no identification or no plant log of the plan has been recorded yet.
    """
    d = Path(directory)
    files = load_plan(d / "plan.json")["files"]

    def first(roles: tuple[str, ...], what: str) -> Path:
        for role in roles:
            for f in files:
                if f["role"] == role and (d / f["log"]).is_file():
                    return d / f["log"]
        wanted = [f["log"] for f in files if f["role"] in roles]
        raise DataError(
            f"{d}/plan.json: no {what} log recorded yet (expected one of "
            f"{', '.join(wanted) or 'none listed'})"
        )

    ident = first(_IDENT_ROLES, "identification")
    plant = first(_PLANT_ROLES, "plant")
    held = [d / f["log"] for f in files if f["role"] == "validation" and (d / f["log"]).is_file()]
    return ident, held, plant
