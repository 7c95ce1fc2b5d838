"""Instrument exports: a preamble before the header, several tables, trailing delimiters.

Analysers such as aixACCT's write a block of settings first, then one or more tables,
each a header line followed by numeric rows, often with a delimiter at the end of every
line. A *table* here is a line of names (none empty, none a number) followed by rows
that are all numbers and have as many fields as there are names; it ends at the first
line that is not such a row (blank and ``#`` comment lines are passed over). Trailing
empty fields are ignored everywhere.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["TableSpan", "find_tables", "split_fields"]

_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_SPECIAL = {"nan", "inf", "+inf", "-inf", "infinity", "-infinity"}


def split_fields(line: str, sep: str) -> list[str]:
    """The fields of a line, stripped of blanks and quotes, trailing empty fields dropped."""
    fields = [f.strip().strip('"').strip() for f in line.rstrip("\r\n").split(sep)]
    while fields and fields[-1] == "":
        fields.pop()
    return fields


def _is_number(field: str, decimal: str) -> bool:
    if decimal == ",":
        field = field.replace(",", ".")
    return bool(_NUMBER.match(field)) or field.lower() in _SPECIAL


@dataclass(frozen=True)
class TableSpan:
    """One table of a text file (0-based line indices).

    Attributes
    ----------
    header : int
        Line of the column names.
    end : int
        One past the last data row.
    names : tuple of str
        Column names (trailing empty ones dropped).
    rows : int
        Number of data rows.
    label : int or None
        The number the file gives the table itself, from a ``Table N`` line just above
        its header (aixACCT-style exports number their tables), else None.
    """

    header: int
    end: int
    names: tuple[str, ...]
    rows: int
    label: int | None = None

    def describe(self, start: int = 0) -> str:
        """``Table N at line L`` (the file's own label) or ``table at line L``, 1-based."""
        line = start + self.header + 1
        return f"Table {self.label} at line {line}" if self.label else f"table at line {line}"


_LABEL = re.compile(r"^\s*table\s*(\d+)\s*[:.]?\s*$", re.I)


def _label_above(lines: list[str], header: int, sep: str, start: int) -> int | None:
    """The ``Table N`` label on one of the two non-blank lines above a header, if any."""
    seen = 0
    for k in range(header - 1, max(start, header - 4) - 1, -1):
        text = " ".join(split_fields(lines[k], sep))
        if not text:
            continue
        m = _LABEL.match(text)
        if m:
            return int(m.group(1))
        seen += 1
        if seen >= 2:
            break
    return None


def find_tables(
    lines: list[str], sep: str, decimal: str, start: int = 0, min_rows: int = 1
) -> list[TableSpan]:
    """Every table in ``lines[start:]`` (see the module docstring), in file order.

    A table needs at least ``min_rows`` data rows and two or more columns.
    """
    tables: list[TableSpan] = []
    i, n = start, len(lines)
    while i < n:
        names = split_fields(lines[i], sep)
        if len(names) < 2 or any(f == "" or _is_number(f, decimal) for f in names):
            i += 1
            continue
        j, rows, last = i + 1, 0, i
        while j < n:
            s = lines[j].strip()
            if not s or s.startswith("#"):
                j += 1
                continue
            fields = split_fields(lines[j], sep)
            if len(fields) != len(names) or not all(_is_number(f, decimal) for f in fields):
                break
            rows += 1
            last = j
            j += 1
        if rows >= min_rows:
            label = _label_above(lines, i, sep, start)
            tables.append(TableSpan(i, last + 1, tuple(names), rows, label))
            i = last + 1
        else:
            i += 1
    return tables
