"""Column roles, channels and units from column names."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from piezoid.data.log import ROLE_NAMES, Log
from piezoid.errors import DataError

#: Units understood for each role, with the factor to piezoid's unit (s, V, µm, Hz).
#: Keys are lower case; the micro sign (U+00B5) and the Greek mu (U+03BC) both count.
UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6},
    "input": {"mv": 1e-3, "v": 1.0, "kv": 1e3},
    "output": {"nm": 1e-3, "um": 1.0, "µm": 1.0, "μm": 1.0, "mm": 1e3, "m": 1e6},
    "frequency": {"hz": 1.0, "khz": 1e3},
}

#: piezoid's own unit of each role: what values are converted to.
_DEFAULT_UNITS = {"time": "s", "input": "V", "output": "um", "frequency": "Hz"}

#: Unit suffixes recognised after an underscore or a space (``y_nm``, ``t ms``).
_UNIT_SUFFIXES = tuple(sorted({u for table in UNITS.values() for u in table}))

_TIME_SCALE = UNITS["time"]

#: Plausible spans [piezoid's unit] per role; outside them a log gets a warning.
PLAUSIBLE_SPAN = {"output": (1e-6, 1e5), "input": (1e-6, 1e4)}


@dataclass(frozen=True)
class _ColumnName:
    name: str
    base: str
    channel: str
    unit: str | None


_UNIT_RE = re.compile(r"^(?P<stem>.*?)\s*[\[(](?P<unit>[^\])]*)[\])]\s*$")


def _parse_name(name: str) -> _ColumnName:
    """Split a column name into base, channel and unit (all matching case-insensitively)."""
    stem = name.strip()
    unit: str | None = None
    m = _UNIT_RE.match(stem)
    if m:
        stem, unit = m.group("stem"), m.group("unit").strip()
    else:
        parts = re.split(r"[_\s]+", stem)
        if len(parts) > 1 and parts[-1].lower() in _UNIT_SUFFIXES:
            unit = parts[-1]
            stem = stem[: -len(parts[-1])].rstrip("_ ")
    low = stem.lower()
    for names in ROLE_NAMES.values():
        if low in names:
            return _ColumnName(name, low, "", unit)
    m = re.match(r"^([a-z]+)[_\s-]*([a-z]*\d+|[a-z]+\d*)$", low)
    if m and m.group(1) in ROLE_NAMES["input"] + ROLE_NAMES["output"]:
        # keep the channel's own spelling (PEA1, not pea1)
        channel = stem[len(stem) - len(m.group(2)) :]
        return _ColumnName(name, m.group(1), channel, unit)
    return _ColumnName(name, low, "", unit)


def _role_of(parsed: _ColumnName) -> str | None:
    for role, names in ROLE_NAMES.items():
        if parsed.base in names and (parsed.channel == "" or role in ("input", "output")):
            if role == "frequency" and parsed.base == "f" and parsed.unit is None:
                return None  # a bare "f" is too vague to be a frequency column
            return role
    return None


def detect_columns(
    names: Sequence[str],
    *,
    source: str = "<log>",
    time_col: str | None = None,
    input_col: str | Sequence[str] | None = None,
    output_col: str | Sequence[str] | None = None,
    frequency_col: str | None = None,
) -> dict[str, str | tuple[str, ...] | None]:
    """Choose the time, input, output and frequency columns of a table.

    Parameters
    ----------
    names : sequence of str
        The table's column names.
    source : str
        File name used in messages.
    time_col, input_col, output_col, frequency_col : str or sequence of str, optional
        Explicit choices; a sequence selects several channels.

    Returns
    -------
    dict
        ``time`` (str or None), ``input`` and ``output`` (str, or tuple of str for
        channels), ``frequency`` (str or None).

    Raises
    ------
    DataError
        A named column is missing, a role matches several columns, or no input or
        output column is found.
    """
    names = list(names)
    parsed = [_parse_name(n) for n in names]

    def _check(col: str, opt: str) -> str:
        return match_column(col, names, parsed, source, opt)

    chosen: dict[str, str | tuple[str, ...] | None] = {}
    explicit = {
        "time": time_col,
        "input": input_col,
        "output": output_col,
        "frequency": frequency_col,
    }
    option = {
        "time": "--time-col",
        "input": "--input-col",
        "output": "--output-col",
        "frequency": "--frequency-col",
    }
    for role, value in explicit.items():
        if value is None:
            continue
        if isinstance(value, str):
            chosen[role] = _check(value, option[role])
        else:
            chosen[role] = tuple(_check(v, option[role]) for v in value)
            if len(chosen[role]) == 1:
                chosen[role] = chosen[role][0]

    for role in ("time", "input", "output", "frequency"):
        if role in chosen:
            continue
        plain = [p for p in parsed if _role_of(p) == role and p.channel == ""]
        chan = [p for p in parsed if _role_of(p) == role and p.channel != ""]
        if len(plain) > 1:
            listed = " and ".join(repr(p.name) for p in plain)
            raise DataError(
                f"{source}: ambiguous {role} column: {listed} both match; pass {option[role]}"
            )
        if plain and chan:
            listed = ", ".join(repr(p.name) for p in [*plain, *chan])
            raise DataError(
                f"{source}: ambiguous {role} column: {listed} all match; pass {option[role]}"
            )
        if plain:
            chosen[role] = plain[0].name
        elif chan:
            seen = [p.channel for p in chan]
            dup = sorted({c for c in seen if seen.count(c) > 1})
            if dup:
                raise DataError(
                    f"{source}: ambiguous {role} column for channel {dup[0]}; pass {option[role]}"
                )
            chosen[role] = tuple(p.name for p in chan) if len(chan) > 1 else chan[0].name
        else:
            chosen[role] = None

    for role in ("input", "output"):
        if chosen[role] is None:
            raise DataError(
                f"{source}: no {role} column found (looked for "
                f"{'|'.join(ROLE_NAMES[role])}); columns are {', '.join(names)}; "
                f"pass {option[role]}"
            )
    used: list[str] = []
    for v in chosen.values():
        if v is None:
            continue
        for col in (v,) if isinstance(v, str) else v:
            if col in used:
                raise DataError(f"{source}: column {col!r} is used for two roles")
            used.append(col)
    n_in = 1 if isinstance(chosen["input"], str) else len(chosen["input"])
    n_out = 1 if isinstance(chosen["output"], str) else len(chosen["output"])
    if n_in > 1 or n_out > 1:
        ins = {_parse_name(c).channel: c for c in _as_tuple(chosen["input"])}
        outs = {_parse_name(c).channel: c for c in _as_tuple(chosen["output"])}
        if n_in > 1:
            for ch in sorted(set(ins) - set(outs)):
                raise DataError(
                    f"{source}: channel {ch} has an input column ({ins[ch]}) but no output column"
                )
            for ch in sorted(set(outs) - set(ins)):
                raise DataError(
                    f"{source}: channel {ch} has an output column ({outs[ch]}) but no input column"
                )
    if n_in not in (1, n_out):
        raise DataError(
            f"{source}: {n_in} input columns but {n_out} output columns; "
            "give one input per output channel or a single shared input"
        )
    return chosen


def match_column(
    col: str,
    names: Sequence[str],
    parsed: Sequence[_ColumnName] | None = None,
    source: str = "<log>",
    opt: str = "--input-col",
) -> str:
    """The column named ``col``, with or without its unit suffix (``V+`` matches ``V+ [V]``).

    An exact name wins; then a name whose part before the unit is ``col``, then the
    same ignoring case.

    Raises
    ------
    DataError
        No column, or several, match.
    """
    names = list(names)
    if col in names:
        return col
    parsed = list(parsed) if parsed is not None else [_parse_name(n) for n in names]
    stems = [_stem(n) for n in names]
    for same in (lambda a, b: a == b, lambda a, b: a.lower() == b.lower()):
        hits = [n for n, st in zip(names, stems, strict=True) if same(st, col.strip())]
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            raise DataError(f"{source}: {opt} {col!r} matches {', '.join(map(repr, hits))}")
    raise DataError(f"{source}: no column {col!r} (from {opt}); columns are {', '.join(names)}")


def _stem(name: str) -> str:
    """A column name without its unit suffix (``V+ [V]`` -> ``V+``, ``y_nm`` -> ``y``)."""
    stem = name.strip()
    m = _UNIT_RE.match(stem)
    if m:
        return m.group("stem").strip()
    parts = re.split(r"[_\s]+", stem)
    if len(parts) > 1 and parts[-1].lower() in _UNIT_SUFFIXES:
        return stem[: -len(parts[-1])].rstrip("_ ")
    return stem


def unit_scale(
    role: str, cols: str | tuple[str, ...] | None, override: str | None, source: str
) -> tuple[float, str]:
    """Factor to piezoid's unit and the unit after conversion, for a role's column(s).

    Parameters
    ----------
    role : str
        ``time``, ``input``, ``output`` or ``frequency``.
    cols : str or tuple of str or None
        The column(s) of that role (their suffixes give the unit).
    override : str, optional
        The unit from ``--input-unit``/``--output-unit``: a known unit is converted, any
        other is kept unconverted under that name (e.g. a charge in µC).
    source : str
        File name for messages.

    Raises
    ------
    DataError
        A column's unit is not known for its role and no override says what it is,
        or channels of one role carry different units.
    """
    table = UNITS[role]
    if override is not None:
        key = override.strip().lower()
        if key in table:
            return table[key], _DEFAULT_UNITS[role]
        return 1.0, override.strip()
    if cols is None:
        return 1.0, _DEFAULT_UNITS[role]
    names = (cols,) if isinstance(cols, str) else tuple(cols)
    units = {(_parse_name(c).unit or "").strip() for c in names}
    if len({u.lower() for u in units}) > 1:
        raise DataError(
            f"{source}: the {role} columns {', '.join(names)} carry different units "
            f"({', '.join(sorted(units))})"
        )
    unit = units.pop()
    if not unit:
        return 1.0, _DEFAULT_UNITS[role]
    key = unit.lower()
    if key not in table:
        opt = {"input": "--input-unit", "output": "--output-unit"}.get(role)
        hint = f"; pass {opt} to say what it is" if opt else ""
        raise DataError(
            f"{source}: column {names[0]!r}: unknown {role} unit {unit!r} "
            f"(known: {', '.join(sorted(set(table) - {'µm', 'μm', 'µs', 'μs'}))}){hint}"
        )
    return table[key], _DEFAULT_UNITS[role]


def _as_tuple(cols: str | tuple[str, ...] | None) -> tuple[str, ...]:
    if cols is None:
        return ()
    return (cols,) if isinstance(cols, str) else tuple(cols)


def _unit_for(role: str, cols: str | tuple[str, ...] | None) -> str:
    if cols is None:
        return _DEFAULT_UNITS[role]
    first = cols if isinstance(cols, str) else cols[0]
    unit = _parse_name(first).unit
    if not unit:
        return _DEFAULT_UNITS[role]
    return _DEFAULT_UNITS[role] if unit.lower() in UNITS[role] else unit


def canonical_columns(log: Log) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """The log's columns under piezoid's own names (``t_s``, ``u_V``, ``y_um``, ...).

    Values are printed with 10 significant digits, enough for any logged quantity.
    """
    cols: dict[str, np.ndarray] = {"t_s": log.t}
    u2 = log.u.reshape(log.n, -1)
    y2 = log.y.reshape(log.n, -1)
    single = y2.shape[1] == 1
    uu, yu = log.units["input"], log.units["output"]
    for k in range(u2.shape[1]):
        cols[f"u_{uu}" if u2.shape[1] == 1 else f"u_{log.channels[k]}_{uu}"] = u2[:, k]
    for k in range(y2.shape[1]):
        cols[f"y_{yu}" if single else f"y_{log.channels[k]}_{yu}"] = y2[:, k]
    if log.frequency_hz is not None:
        cols["frequency_hz"] = log.frequency_hz
    fmt = dict.fromkeys(cols, "%.10g")
    return cols, fmt
