"""Drive files: writing, reading and checking them against a virtual stage."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from piezoid.errors import DataError, ParameterError
from piezoid.excitation.limits import Drive, _v

__all__ = ["check_drive", "drive_columns", "drive_summary", "is_drive_file", "read_drive"]

#: First comment line of every drive file ``piezoid excitation`` writes.
DRIVE_MARK = "piezoid excitation"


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
    optional ``frequency_hz``) and converted from the units their names carry, by the
    same rules (``u_kV`` in kV, ``t_ms`` in ms, ``frequency_khz`` in kHz; no unit: V, s,
    Hz); other columns are ignored. The sample rate is the mean
    period's inverse, rounded to 9 significant digits (the precision of a printed time
    column), so a file written at 5 kHz is simulated at exactly 5000 Hz.

    Raises
    ------
    DataError
        Missing or ambiguous columns, NaN or non-numeric cells (with the row), time
        not increasing or jittering by more than 1 % (unless ``allow_jitter``).
    """
    from piezoid.data import numeric_column, read_table
    from piezoid.data.columns import _parse_name, _role_of, unit_scale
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
    # units from the column names, as every log reader converts them (u_kV, u_mV; f_kHz)
    u_scale, _ = unit_scale("input", tuple(inputs), None, source)
    u = np.column_stack([numeric_column(frame[c].to_numpy(), c, source) for c in inputs])
    if u_scale != 1.0:
        u = u * u_scale
    freq = numeric_column(frame[freqs[0]].to_numpy(), freqs[0], source) if freqs else None
    if freq is not None:
        f_scale, _ = unit_scale("frequency", freqs[0], None, source)
        freq = freq * f_scale if f_scale != 1.0 else freq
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


def is_drive_file(path: str | Path) -> bool:
    """Whether a CSV is a drive file written by ``piezoid excitation`` (its first comment).

    A drive file has no measured output, so it is summarised as a drive, not as a log.
    """
    try:
        with Path(path).open(encoding="utf-8-sig") as fh:
            for line in fh:
                s = line.strip()
                if s:
                    return s.startswith("#") and s.lstrip("#").strip().startswith(DRIVE_MARK)
    except (OSError, UnicodeDecodeError):  # the reader names the problem
        return False
    return False


def drive_summary(drive: Drive) -> dict[str, Any]:
    """Samples, rate [Hz], duration [s], channels, range [V] and largest slew [V/s]."""
    from piezoid.excitation.limits import max_slew

    u2 = drive.u.reshape(drive.t.size, -1)
    return {
        "kind": "drive",
        "n": int(drive.t.size),
        "fs_hz": drive.fs_hz,
        "duration_s": float(drive.t.size / drive.fs_hz),
        "channels": [c for c in drive.channels if c],
        "range_v": [float(u2.min()), float(u2.max())],
        "max_slew_v_per_s": max_slew(drive.u, drive.fs_hz),
        "stepped_sine": drive.frequency_hz is not None,
    }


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
