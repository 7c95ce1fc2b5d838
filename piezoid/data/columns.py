"""Column roles, channels and units from column names."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from piezoid.data.log import ROLE_NAMES, Log
from piezoid.errors import DataError

#: Unit suffixes recognised at the end of a column name, and what they mean.
_UNIT_SUFFIXES = ("s", "ms", "us", "v", "kv", "um", "µm", "nm", "mm", "m", "hz")


_CANONICAL_UNITS = {u.lower(): u for u in ("s", "ms", "us", "V", "kV", "um", "nm", "mm", "m", "Hz")}


_CANONICAL_UNITS["µm"] = "um"


_TIME_SCALE = {"s": 1.0, "ms": 1e-3, "us": 1e-6}


_DEFAULT_UNITS = {"time": "s", "input": "V", "output": "um", "frequency": "Hz"}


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
        if col not in names:
            raise DataError(
                f"{source}: no column {col!r} (from {opt}); columns are {', '.join(names)}"
            )
        return col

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
    return _CANONICAL_UNITS.get(unit.lower(), unit)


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
