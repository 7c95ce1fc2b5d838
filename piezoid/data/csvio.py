"""Reading and writing logs, references and poses as CSV."""

from __future__ import annotations

import csv
import hashlib
import io
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from piezoid.data.columns import (
    PLAUSIBLE_SPAN,
    _parse_name,
    _role_of,
    _stem,
    _unit_for,
    detect_columns,
    unit_scale,
)
from piezoid.data.log import JITTER_LIMIT, REFERENCE_NAMES, ROLE_NAMES, Log, Pose, Reference
from piezoid.errors import DataError

_HEAD_BYTES = 1 << 16


def _hash_and_head(path: Path) -> tuple[str, bytes]:
    """SHA-256 of the file, read in chunks, and its first bytes."""
    digest = hashlib.sha256()
    head = b""
    try:
        with path.open("rb") as fh:
            while chunk := fh.read(1 << 20):
                if not head:
                    head = chunk[:_HEAD_BYTES]
                digest.update(chunk)
    except FileNotFoundError:
        raise DataError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise DataError(f"{path}: is a directory, not a log") from None
    except OSError as exc:
        raise DataError(f"{path}: cannot read ({exc.strerror})") from None
    return digest.hexdigest(), head


def _decode_head(head: bytes) -> str:
    """Decode the first bytes, ignoring a multi-byte character cut at the end."""
    if len(head) == _HEAD_BYTES:
        head = head[: head.rfind(b"\n") + 1] or head
    return head.decode("utf-8-sig")


def _sniff(first_line: str) -> tuple[str, str]:
    """Delimiter and decimal mark from the header line."""
    counts = {d: first_line.count(d) for d in (",", ";", "\t")}
    sep = max(counts, key=lambda d: counts[d])
    if counts[sep] == 0:
        sep = ","
    return sep, "."


def _first_content_line(text: str) -> tuple[str, str | None]:
    """The header line and the first data line, skipping comments and blank lines."""
    header: str | None = None
    for line in text.splitlines():
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        if header is None:
            header = line
        else:
            return header, line
    return header or "", None


def numeric_column(values: np.ndarray, col: str, source: str) -> np.ndarray:
    """A column as float64; raises :class:`DataError` naming the first bad cell's row."""
    import pandas as pd

    if values.dtype.kind in "fiub":
        arr = values.astype(np.float64, copy=False)
    else:
        conv = pd.to_numeric(pd.Series(values), errors="coerce").to_numpy(dtype=np.float64)
        bad = np.flatnonzero(np.isnan(conv) & pd.notna(values))
        if bad.size:
            k = int(bad[0])
            raise DataError(
                f"{source}: row {k + 1}: column {col!r}: non-numeric value {str(values[k])!r}"
            )
        arr = conv
    nonfinite = ~np.isfinite(arr)
    if nonfinite.any():
        k = int(np.flatnonzero(nonfinite)[0])
        if 0 < k and np.isnan(arr[k:]).all():
            raise DataError(
                f"{source}: column {col!r} ends at row {k} while the log has {arr.size} rows "
                "(channels of different lengths?)"
            )
        what = "empty or NaN" if np.isnan(arr[k]) else "infinite"
        count = int(nonfinite.sum())
        more = f" ({count} such cells)" if count > 1 else ""
        raise DataError(f"{source}: row {k + 1}: column {col!r} is {what}{more}")
    return arr


def _fast_layout(text: str, header: str, first_data: str | None, sep: str, decimal: str) -> bool:
    """Whether the file is one plain table from its first line (pandas reads it directly).

    No: when the first content line is not followed by a numeric row of as many fields
    (a preamble), or when the first bytes hold a second table.
    """
    from piezoid.data.instrument import _is_number, find_tables, split_fields

    if first_data is None:
        return True  # header only: the usual "too few samples" error follows
    names = split_fields(header, sep)
    row = split_fields(first_data, sep)
    if len(row) != len(names) or not any(_is_number(f, decimal) for f in row):
        return False
    if not all(f == "" or _is_number(f, decimal) for f in row):
        return False
    lines = text.splitlines()
    start = next(k for k, ln in enumerate(lines) if ln == header)
    later = find_tables(lines, sep, decimal, start=start + 1, min_rows=1)
    return not later


def _guess_separator(lines: list[str]) -> tuple[str, str, list[Any]]:
    """Delimiter, decimal mark and tables of an instrument file: the reading with most cells."""
    from piezoid.data.instrument import find_tables

    best: tuple[int, str, str, list[Any]] = (-1, ",", ".", [])
    for sep, decimal in (("\t", "."), ("\t", ","), (";", "."), (";", ","), (",", ".")):
        tables = find_tables(lines, sep, decimal)
        cells = sum(t.rows * len(t.names) for t in tables)
        if cells > best[0]:
            best = (cells, sep, decimal, tables)
    return best[1], best[2], best[3]


def _field_count_error(source: str, msg: str, n_names: int) -> DataError:
    """A one-line message for pandas' field-count errors (never its own text)."""
    m = re.search(r"Expected (\d+) fields in line (\d+), saw (\d+)", msg)
    if m:
        return DataError(
            f"{source}: line {m.group(2)}: {m.group(3)} fields where the header has "
            f"{n_names}; a preamble or a second table? pass --skip-rows N or --table N"
        )
    return DataError(f"{source}: unreadable table layout (field counts differ between rows)")


def read_table(
    path: str | Path,
    *,
    skip_rows: int | None = None,
    table: int | None = None,
    accept: Any = None,
) -> tuple[Any, str, str]:
    """Read a CSV table: checks encoding, header names and field counts.

    Parameters
    ----------
    path : str or Path
        The file.
    skip_rows : int, optional
        File lines before the header (a preamble); by default a preamble is found.
    table : int, optional
        Which table (1-based) of a file with several; by default the first whose
        column names ``accept`` takes (a callable on the list of names), else the first.
    accept : callable, optional
        See ``table``.

    Returns the pandas DataFrame (columns named as in the header), the file name and
    the file's SHA-256. A trailing delimiter (an empty, unnamed last column) is ignored.
    """
    import pandas as pd

    path = Path(path)
    source = path.name
    if skip_rows is not None and (not isinstance(skip_rows, int) or skip_rows < 0):
        raise DataError(f"{source}: --skip-rows must be a whole number >= 0, got {skip_rows}")
    if table is not None and (not isinstance(table, int) or table < 1):
        raise DataError(f"{source}: --table must be a whole number >= 1, got {table}")
    sha, head = _hash_and_head(path)
    try:
        text = _decode_head(head)
    except UnicodeDecodeError as exc:
        raise DataError(f"{source}: not UTF-8 text (byte {exc.start})") from None
    header, first_data = _first_content_line(text)
    if not header:
        raise DataError(f"{source}: empty file (no header line)")
    sep, decimal = _sniff(header)
    if sep == ";" and first_data is not None and re.search(r"\d,\d", first_data):
        decimal = ","
    if skip_rows is not None or table is not None:
        return _read_instrument(path, source, sha, skip_rows, table, accept), source, sha
    if not _fast_layout(text, header, first_data, sep, decimal):
        return _read_instrument(path, source, sha, None, None, accept), source, sha
    header_names = [h.strip().strip('"') for h in next(csv.reader([header], delimiter=sep))]
    while len(header_names) > 1 and header_names[-1] == "":
        header_names.pop()  # a trailing delimiter: no column
    for k, name in enumerate(header_names):
        if not name:
            raise DataError(f"{source}: column {k + 1} of the header has no name")
        if name in header_names[:k]:
            raise DataError(f"{source}: duplicated column name {name!r}")
    try:
        # pandas streams the file itself: no second copy of the text in memory
        frame = pd.read_csv(
            path,
            sep=sep,
            decimal=decimal,
            comment="#",
            skip_blank_lines=True,
            skipinitialspace=True,
            encoding="utf-8-sig",
            index_col=False,
        )
    except pd.errors.ParserError as exc:
        raise _field_count_error(source, str(exc), len(header_names)) from None
    except pd.errors.EmptyDataError:
        raise DataError(f"{source}: empty file (no header line)") from None
    except UnicodeDecodeError as exc:
        raise DataError(f"{source}: not UTF-8 text ({exc.reason})") from None
    if len(frame.columns) > len(header_names):
        extra = frame.iloc[:, len(header_names) :]
        if extra.notna().to_numpy().any():
            raise DataError(
                f"{source}: header has {len(header_names)} names but rows have "
                f"{len(frame.columns)} fields"
            )
        frame = frame.iloc[:, : len(header_names)]
    if len(frame.columns) != len(header_names):
        raise DataError(
            f"{source}: header has {len(header_names)} names but rows have "
            f"{len(frame.columns)} fields"
        )
    frame.columns = header_names
    return frame, source, sha


def _read_instrument(
    path: Path, source: str, sha: str, skip_rows: int | None, table: int | None, accept: Any
) -> Any:
    """The chosen table of an instrument export (see :mod:`piezoid.data.instrument`)."""
    import pandas as pd

    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataError(f"{source}: not UTF-8 text (byte {exc.start})") from None
    lines = text.splitlines()
    start = skip_rows or 0
    if start >= len(lines):
        raise DataError(f"{source}: --skip-rows {start} skips the whole file ({len(lines)} lines)")
    sep, decimal, tables = _guess_separator(lines[start:])
    tables = [t for t in tables if t.header == 0] if skip_rows is not None else tables
    if not tables:
        where = f" at line {start + 1}" if skip_rows is not None else ""
        raise DataError(
            f"{source}: no table found{where} (a line of column names followed by numeric "
            "rows with as many fields)"
        )
    if table is not None:
        chosen = _table_by_number(tables, table, source, start)
    else:
        found = [t for t in tables if accept is None or accept(list(t.names))]
        if not found and len(tables) > 1:
            listed = "; ".join(f"{t.describe(start)}: {', '.join(t.names)}" for t in tables)
            raise DataError(
                f"{source}: no table with recognised input and output columns (tables: "
                f"{listed}); pass --input-col/--output-col, and --table N"
            )
        chosen = found[0] if found else tables[0]
    names = list(chosen.names)
    for k, name in enumerate(names):
        if not name:
            raise DataError(
                f"{source}: line {start + chosen.header + 1}: column {k + 1} has no name"
            )
        if name in names[:k]:
            raise DataError(f"{source}: duplicated column name {name!r}")
    block = lines[start + chosen.header + 1 : start + chosen.end]
    frame = pd.read_csv(
        io.StringIO("\n".join(block)),
        sep=sep,
        decimal=decimal,
        header=None,
        comment="#",
        skip_blank_lines=True,
        skipinitialspace=True,
        index_col=False,
        usecols=range(len(names)),
    )
    frame.columns = names
    frame.attrs["table"] = chosen.describe(start)
    return frame


def _table_by_number(tables: list[Any], number: int, source: str, start: int) -> Any:
    """``--table N``: the table the file labels ``Table N``, else the N-th from the top.

    An instrument export that numbers its tables (``Table 1``, ``Table 2`` ...) is read by
    its own numbers, the ones its user sees; a file without labels by position, counting
    from 1 every block of a header line followed by numeric rows.
    """
    listed = ", ".join(t.describe(start) for t in tables)
    labelled = [t for t in tables if t.label is not None]
    if labelled:
        for t in labelled:
            if t.label == number:
                return t
        raise DataError(
            f"{source}: --table {number}: the file labels no table 'Table {number}' "
            f"(its tables: {listed})"
        )
    if number > len(tables):
        raise DataError(
            f"{source}: --table {number}: the file has {len(tables)} table(s), counted from 1 "
            f"from the top ({listed})"
        )
    return tables[number - 1]


def read_log(
    path: str | Path,
    *,
    time_col: str | None = None,
    input_col: str | Sequence[str] | None = None,
    output_col: str | Sequence[str] | None = None,
    frequency_col: str | None = None,
    fs: float | None = None,
    allow_jitter: bool = False,
    min_samples: int = 16,
    input_unit: str | None = None,
    output_unit: str | None = None,
    skip_rows: int | None = None,
    table: int | None = None,
) -> Log:
    """Read and validate a log: CSV (or instrument text export) or MATLAB ``.mat``.

    Parameters
    ----------
    path : str or Path
        CSV file; ``#`` comment lines, a UTF-8 byte-order mark and comma, semicolon or
        tab delimiters are accepted (a semicolon file may use decimal commas), and so
        are a preamble before the header, several tables and trailing delimiters
        (:mod:`piezoid.data.instrument`). A ``.mat`` file is read by
        :func:`piezoid.data.matio.read_mat_log`.
    time_col, input_col, output_col, frequency_col : optional
        Column names overriding auto-detection; a sequence selects several channels.
    fs : float, optional
        Sample rate [Hz]; required when the file has no time column, checked against it
        otherwise.
    allow_jitter : bool
        Resample onto a uniform grid (linear interpolation) instead of rejecting a log
        whose sample period varies by more than 1 %.
    min_samples : int
        Fewest samples accepted.
    input_unit, output_unit : str, optional
        The unit of the input or output column when its name does not say it (or says
        it wrongly). Known units are converted (mV, V, kV -> V; nm, µm, mm, m -> µm);
        any other is kept unconverted under that name.
    skip_rows : int, optional
        File lines before the header; by default a preamble is found.
    table : int, optional
        Table (1-based) of a file with several; by default the first whose columns are
        recognised.

    Returns
    -------
    Log
        The validated log: time in s, input in V, output in µm (unless an unknown unit
        was named by ``input_unit``/``output_unit``).

    Raises
    ------
    DataError
        With a one-line message naming the file and, where it applies, the row and column.
    """
    if fs is not None and not (np.isfinite(fs) and fs > 0):
        raise DataError(f"{Path(path).name}: sample rate must be positive, got fs={fs}")
    select = {
        "time_col": time_col,
        "input_col": input_col,
        "output_col": output_col,
        "frequency_col": frequency_col,
    }
    if Path(path).suffix.lower() == ".mat":
        from piezoid.data.matio import read_mat_table

        frame, source, sha, select = read_mat_table(path, **select)
    else:

        def accept(names: list[str]) -> bool:
            try:
                detect_columns(names, **select)
            except DataError:
                return False
            return True

        frame, source, sha = read_table(path, skip_rows=skip_rows, table=table, accept=accept)
    return _log_from_frame(
        frame,
        source,
        sha,
        select,
        fs=fs,
        allow_jitter=allow_jitter,
        min_samples=min_samples,
        units={"input": input_unit, "output": output_unit},
    )


def _log_from_frame(
    frame: Any,
    source: str,
    sha: str,
    select: dict[str, Any],
    *,
    fs: float | None,
    allow_jitter: bool,
    min_samples: int,
    units: dict[str, str | None],
) -> Log:
    """Columns chosen, converted to piezoid's units and checked: the common part of readers."""
    cols = detect_columns(list(frame.columns), source=source, **select)
    n = len(frame)
    if n < min_samples:
        raise DataError(f"{source}: too few samples: {n} rows, need at least {min_samples}")

    def _get(c: str | tuple[str, ...]) -> np.ndarray:
        if isinstance(c, str):
            return numeric_column(frame[c].to_numpy(), c, source)
        return np.column_stack([numeric_column(frame[x].to_numpy(), x, source) for x in c])

    scales = {}
    out_units = {}
    for role in ROLE_NAMES:
        scales[role], out_units[role] = unit_scale(role, cols[role], units.get(role), source)
    u = _get(cols["input"])
    y = _get(cols["output"])
    if scales["input"] != 1.0:
        u = u * scales["input"]
    if scales["output"] != 1.0:
        y = y * scales["output"]
    freq = _get(cols["frequency"]) if cols["frequency"] is not None else None
    if freq is not None and scales["frequency"] != 1.0:
        freq = freq * scales["frequency"]
    t, (u, y), freq, dt, resampled = _time_axis(
        frame,
        cols["time"],
        [u, y],
        freq,
        source=source,
        fs=fs,
        allow_jitter=allow_jitter,
        scale=scales["time"],
    )
    _check_input_varies(u, cols["input"], source)
    warnings = _span_warnings({"input": u, "output": y}, cols, out_units, source)
    return Log(
        t=t,
        u=u,
        y=y,
        dt=dt,
        columns=cols,
        units=out_units,
        channels=_channel_names(cols["output"]),
        source=source,
        sha256=sha,
        frequency_hz=freq,
        resampled=resampled,
        warnings=tuple(warnings),
        origin=str(frame.attrs.get("table", "")),
    )


def _span_warnings(
    arrays: dict[str, np.ndarray],
    cols: dict[str, Any],
    units: dict[str, str],
    source: str,
) -> list[str]:
    """Warnings for spans implausible for a piezo log in the converted unit."""
    out = []
    what = {"input": "drive", "output": "displacement"}
    for role, (lo, hi) in PLAUSIBLE_SPAN.items():
        if units[role] not in ("V", "um"):
            continue  # a unit piezoid does not convert: no idea what is plausible
        a2 = arrays[role].reshape(arrays[role].shape[0], -1)
        names = (cols[role],) if isinstance(cols[role], str) else cols[role]
        for k, name in enumerate(names):
            span = float(np.ptp(a2[:, k]))
            if span < lo or span > hi:
                unit = "µm" if units[role] == "um" else units[role]
                out.append(
                    f"{source}: column {name!r}: {what[role]} span {span:.3g} {unit} is "
                    f"implausible for a piezo actuator (expected {lo:g} to {hi:g} {unit}); "
                    f"is the unit right? (--{role}-unit)"
                )
    return out


def _time_axis(
    frame: Any,
    tcol: str | None,
    arrays: list[np.ndarray],
    freq: np.ndarray | None,
    *,
    source: str,
    fs: float | None,
    allow_jitter: bool,
    scale: float | None = None,
) -> tuple[np.ndarray, list[np.ndarray], np.ndarray | None, float, bool]:
    """Time [s] from the time column (ms/us converted, checked) or from ``fs``."""
    if tcol is not None:
        t = numeric_column(frame[tcol].to_numpy(), tcol, source)
        if scale is None:
            scale, _ = unit_scale("time", tcol, None, source)
        if scale != 1.0:
            t = t * scale
        return _check_time(
            t, arrays, freq, source=source, col=tcol, fs=fs, allow_jitter=allow_jitter
        )
    if fs is None:
        raise DataError(
            f"{source}: no time column found (looked for t|time); pass --fs or --time-col"
        )
    dt = 1.0 / fs
    return np.arange(arrays[0].shape[0], dtype=np.float64) * dt, arrays, freq, dt, False


def _check_time(
    t: np.ndarray,
    arrays: list[np.ndarray],
    freq: np.ndarray | None,
    *,
    source: str,
    col: str,
    fs: float | None,
    allow_jitter: bool,
) -> tuple[np.ndarray, list[np.ndarray], np.ndarray | None, float, bool]:
    """Check that time increases at a constant period; resample ``arrays`` when allowed."""
    d = np.diff(t)
    if (d == 0).any():
        k = int(np.flatnonzero(d == 0)[0])
        raise DataError(
            f"{source}: rows {k + 1}-{k + 2}: column {col!r}: duplicated time stamp {t[k]:.9g} s"
        )
    if (d < 0).any():
        k = int(np.flatnonzero(d < 0)[0])
        raise DataError(
            f"{source}: row {k + 2}: column {col!r}: time is not increasing "
            f"({t[k + 1]:.9g} s after {t[k]:.9g} s)"
        )
    dt = float(np.median(d))
    spread = np.abs(d - dt) / dt
    resampled = False
    if spread.max() > JITTER_LIMIT:
        bad = np.flatnonzero(spread > JITTER_LIMIT)
        if not allow_jitter:
            raise DataError(
                f"{source}: rows {bad[0] + 1}-{bad[-1] + 2}: sample period varies by "
                f"{100 * spread.max():.3g} % (limit 1 %); resample first or pass --allow-jitter"
            )
        n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
        grid = t[0] + dt * np.arange(n)

        def _interp(a: np.ndarray) -> np.ndarray:
            if a.ndim == 1:
                return np.interp(grid, t, a)
            return np.column_stack([np.interp(grid, t, a[:, k]) for k in range(a.shape[1])])

        arrays = [_interp(a) for a in arrays]
        if freq is not None:  # a segment label: hold the previous value, never interpolate
            idx = np.searchsorted(t, grid, side="right") - 1
            freq = freq[np.clip(idx, 0, t.size - 1)]
        t = grid
        resampled = True
    else:
        # the mean period (end points) is exact for a uniform log printed with few digits
        dt = float((t[-1] - t[0]) / (t.size - 1))
        t = t[0] + dt * np.arange(t.size)
    if fs is not None and abs(dt * fs - 1.0) > JITTER_LIMIT:
        raise DataError(
            f"{source}: column {col!r} gives a sample rate of {1 / dt:.6g} Hz "
            f"but fs={fs:.6g} Hz was given"
        )
    return t, arrays, freq, dt, resampled


def _check_input_varies(u: np.ndarray, cols: str | tuple[str, ...], source: str) -> None:
    names = (cols,) if isinstance(cols, str) else cols
    u2 = u.reshape(u.shape[0], -1)
    for k, name in enumerate(names):
        if np.ptp(u2[:, k]) == 0.0:
            raise DataError(
                f"{source}: column {name!r} is constant ({u2[0, k]:.6g}); "
                "a constant input excites nothing to identify"
            )


def _channel_names(cols: str | tuple[str, ...]) -> tuple[str, ...]:
    if isinstance(cols, str):
        ch = _parse_name(cols).channel
        return (ch,) if ch else ("",)
    # a column without a channel suffix of its own (an instrument's "D1 [nm]") is named
    # by its stem: its unit is converted, so it must not end up in the channel's name
    names = tuple(_parse_name(c).channel or _stem(c) for c in cols)
    return names


def write_log(
    path: str | Path,
    columns: dict[str, np.ndarray],
    formats: dict[str, str],
    *,
    comments: Sequence[str] = (),
) -> None:
    """Write a CSV log atomically with fixed-precision columns.

    Parameters
    ----------
    path : str or Path
        Target file; replaced only once the whole file is written.
    columns : dict of str to ndarray
        Column name to values, in output order; all of the same length.
    formats : dict of str to str
        Column name to a printf format such as ``"%.6f"``.
    comments : sequence of str
        Lines written first, each prefixed by ``"# "``.
    """
    from piezoid.artifacts import write_atomic

    names = list(columns)
    lengths = {len(v) for v in columns.values()}
    if len(lengths) != 1:
        raise ValueError(f"columns have different lengths: {sorted(lengths)}")
    buf = io.StringIO()
    for c in comments:
        buf.write(f"# {c}\n")
    buf.write(",".join(names) + "\n")
    if lengths.pop() > 0:
        table = np.column_stack([np.asarray(columns[c], dtype=np.float64) for c in names])
        np.savetxt(buf, table, fmt=[formats[c] for c in names], delimiter=",")
    write_atomic(path, buf.getvalue())


def summarize_log(log: Log) -> dict[str, object]:
    """A short description of a log: size, rate, and the range of each signal.

    Returns
    -------
    dict
        ``file``, ``sha256``, ``n``, ``fs_hz``, ``dt_s``, ``duration_s``, ``channels``,
        ``resampled``, ``signals`` (per column: ``unit``, ``min``, ``max``, ``mean``,
        ``rms_ac``) and ``stepped_sine_segments`` (number of distinct frequencies > 0).
    """
    signals: dict[str, dict[str, object]] = {}
    for role, arr in (("input", log.u), ("output", log.y)):
        names = log.columns[role]
        names = (names,) if isinstance(names, str) else names
        a2 = arr.reshape(arr.shape[0], -1)
        for k, name in enumerate(names or ()):
            col = a2[:, k]
            signals[str(name)] = {
                "role": role,
                "unit": log.units[role],
                "min": float(col.min()),
                "max": float(col.max()),
                "mean": float(col.mean()),
                "rms_ac": float(np.sqrt(np.mean((col - col.mean()) ** 2))),
            }
    segments = 0
    if log.frequency_hz is not None:
        segments = int(np.unique(log.frequency_hz[log.frequency_hz > 0]).size)
    return {
        "file": log.source,
        "sha256": log.sha256,
        "n": log.n,
        "fs_hz": log.fs,
        "dt_s": log.dt,
        "duration_s": log.duration,
        "channels": list(log.channels),
        "resampled": log.resampled,
        "signals": signals,
        "stepped_sine_segments": segments,
    }


def read_reference(
    path: str | Path,
    *,
    time_col: str | None = None,
    ref_col: str | None = None,
    fs: float | None = None,
    allow_jitter: bool = False,
    min_samples: int = 2,
) -> Reference:
    """Read a reference trajectory: a time column and one reference column.

    The reference column is ``ref_col``, else a column named ``ref|reference|yd|...``,
    else an output-like column (``y|disp|displacement``), else the only non-time column.

    Raises
    ------
    DataError
        As :func:`read_log` does.
    """
    if fs is not None and not (np.isfinite(fs) and fs > 0):
        raise DataError(f"{Path(path).name}: sample rate must be positive, got fs={fs}")
    frame, source, sha = read_table(path)
    names = list(frame.columns)
    parsed = {n: _parse_name(n) for n in names}
    if time_col is not None and time_col not in names:
        raise DataError(f"{source}: no column {time_col!r} (from --time-col)")
    tcol = time_col or next((n for n in names if _role_of(parsed[n]) == "time"), None)
    if ref_col is not None:
        if ref_col not in names:
            raise DataError(f"{source}: no column {ref_col!r} (from --ref-col)")
        rcol = ref_col
    else:
        others = [n for n in names if n != tcol]
        named = [n for n in others if parsed[n].base in REFERENCE_NAMES] or [
            n for n in others if _role_of(parsed[n]) == "output"
        ]
        if len(named) == 1:
            rcol = named[0]
        elif not named and len(others) == 1:
            rcol = others[0]
        else:
            listed = ", ".join(named or others) or "none"
            raise DataError(
                f"{source}: cannot tell the reference column (candidates: {listed}); pass --ref-col"
            )
    n = len(frame)
    if n < min_samples:
        raise DataError(f"{source}: too few samples: {n} rows, need at least {min_samples}")
    r = numeric_column(frame[rcol].to_numpy(), rcol, source)
    try:
        scale, unit = unit_scale("output", rcol, None, source)
        r = r * scale if scale != 1.0 else r
    except DataError:  # a reference in a unit piezoid does not convert: kept as it is
        unit = _unit_for("output", rcol)
    t, (r,), _, dt, _ = _time_axis(
        frame, tcol, [r], None, source=source, fs=fs, allow_jitter=allow_jitter
    )
    return Reference(t=t, r=r, dt=dt, column=rcol, unit=unit, source=source, sha256=sha)


def read_pose(path: str | Path, *, fs: float | None = None) -> Pose:
    """Read a pose CSV with columns ``t, dz, theta_x, theta_y``.

    ``dz`` is in µm; the angles are in mrad unless their names end in ``_rad``
    (``theta_x_rad``), as the stage's tilt range is a few mrad.

    Raises
    ------
    DataError
        Missing columns, bad cells or time, as :func:`read_log`.
    """
    frame, source, sha = read_table(path)
    parsed = {n: _parse_name(n) for n in frame.columns}

    def find(base: str) -> str:
        hits = [n for n, p in parsed.items() if p.base == base or n.lower().startswith(base + "_")]
        if not hits:
            raise DataError(f"{source}: no {base} column (a pose needs t, dz, theta_x, theta_y)")
        return hits[0]

    cols = {k: find(k) for k in ("dz", "theta_x", "theta_y")}
    n = len(frame)
    if n < 2:
        raise DataError(f"{source}: too few samples: {n} rows")
    vals = {k: numeric_column(frame[c].to_numpy(), c, source) for k, c in cols.items()}
    for k in ("theta_x", "theta_y"):
        unit = (parsed[cols[k]].unit or "").lower()
        if not (unit == "rad" or cols[k].lower().endswith("_rad")):
            vals[k] = vals[k] * 1e-3  # mrad -> rad
    tcol = next((n_ for n_, p in parsed.items() if _role_of(p) == "time"), None)
    arrays = [vals["dz"], vals["theta_x"], vals["theta_y"]]
    t, arrays, _, dt, _ = _time_axis(
        frame, tcol, arrays, None, source=source, fs=fs, allow_jitter=False
    )
    return Pose(t=t, pose=np.column_stack(arrays), dt=dt, source=source, sha256=sha)
