"""The report as one self-contained HTML page (no scripts, no network, images inlined).

Reads the ``report`` body of :func:`piezoid.validate.report.report_document` (and of the
pose and walking-stage reports, which share its layout): a summary, then sections of
tables, notes and figures. Tables wider than :data:`MAX_COLUMNS` are split into parts
that repeat their key columns, so every part fits a 1280 px browser window and an A4
page; a print stylesheet keeps every column on paper.
"""

from __future__ import annotations

import base64
import html
import math
from typing import Any

__all__ = ["MAX_COLUMNS", "format_cell", "render_html", "split_columns"]

#: Most columns of one rendered table (key columns included); wider tables are split.
MAX_COLUMNS = 7

#: Section keys and titles, in the order they are shown.
SECTIONS = (
    ("hysteresis", "Hysteresis"),
    ("plant", "Plant"),
    ("controllers", "Controllers"),
    ("closed_loop", "Closed loop"),
)

_CSS = """
body{font-family:system-ui,sans-serif;font-size:15px;line-height:1.4;max-width:60em;
margin:1.5em auto;padding:0 1em;color:#111}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:1px solid #ccc;margin-top:1.6em}
h3{font-size:1.05em;margin:1.2em 0 .3em}
.headline{font-size:1.1em;background:#f4f6f8;border-left:4px solid #468;padding:.5em .8em}
.tbl{max-width:100%}
table{border-collapse:collapse;margin:.3em 0;max-width:100%}
td,th{border:1px solid #bbb;padding:2px 7px;text-align:right;overflow-wrap:anywhere;
vertical-align:top}
th{background:#eee;font-weight:600;text-align:center}
td.text{text-align:left}
.pass{color:#070;font-weight:600}.fail{color:#b00;font-weight:600}
.note{color:#333;font-size:.95em;max-width:50em}
figure{margin:1em 0}img{max-width:100%;height:auto}
figcaption{font-size:.92em;color:#333;max-width:50em}
@page{size:A4;margin:12mm}
@media print{
body{max-width:none;margin:0;padding:0;font-size:9pt}
.headline{background:none}
td,th{padding:1px 4px}
table,figure{break-inside:avoid}
h2,h3{break-after:avoid}
img{max-width:100%;max-height:24cm}
}
"""


def format_cell(v: Any) -> str:
    """A table cell as escaped text: 4 significant digits, ``–`` for missing, ``n/a`` for nan."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float) and not math.isfinite(v):
        return "n/a"
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def split_columns(
    headers: list[str], rows: list[list[Any]], key_columns: int = 1, max_columns: int = MAX_COLUMNS
) -> list[tuple[list[str], list[list[Any]]]]:
    """A wide table as parts of at most ``max_columns`` columns, each with the key columns.

    Parameters
    ----------
    headers, rows : list
        The table (every row as long as ``headers``).
    key_columns : int
        Leading columns (the row's name) repeated in every part.
    max_columns : int
        Most columns of one part, key columns included.
    """
    if len(headers) <= max_columns:
        return [(headers, rows)]
    k = max(0, min(key_columns, max_columns - 1))
    step = max_columns - k
    parts = []
    for start in range(k, len(headers), step):
        cols = list(range(k)) + list(range(start, min(start + step, len(headers))))
        parts.append(([headers[c] for c in cols], [[row[c] for c in cols] for row in rows]))
    return parts


def _table(headers: list[str], rows: list[list[Any]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join(
        "<tr>"
        + "".join(
            f"<td class='text'>{format_cell(c)}</td>"
            if isinstance(c, str)
            else f"<td>{format_cell(c)}</td>"
            for c in row
        )
        + "</tr>"
        for row in rows
    )
    return (
        f"<div class='tbl'><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>"
    )


def _tables(t: dict[str, Any]) -> list[str]:
    """One document table as HTML: its title, its parts, its note."""
    parts = split_columns(t["headers"], t["rows"], int(t.get("key_columns", 1)))
    out = []
    for i, (headers, rows) in enumerate(parts):
        title = t["title"] + (f" (part {i + 1} of {len(parts)})" if len(parts) > 1 else "")
        out.append(f"<h3>{html.escape(title)}</h3>")
        out.append(_table(headers, rows))
    if t.get("note"):
        out.append(f"<p class='note'>{html.escape(t['note'])}</p>")
    return out


def _caption(sec: dict[str, Any], img: str) -> str:
    caption = sec.get("captions", {}).get(img)
    if caption:
        return caption
    return img.rsplit(".", 1)[0].replace("_", " ")


def render_html(doc: dict[str, Any], images: dict[str, bytes]) -> str:
    """One self-contained HTML page (PNG images inlined) from a report document."""
    s = doc["summary"]
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        "<title>piezoid validation report</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>piezoid validation report</h1>",
        "<section id='summary'><h2>Summary</h2>",
    ]
    if s.get("headline"):
        parts.append(f"<p class='headline'>{html.escape(s['headline'])}</p>")
    parts += [
        _table(["item", "value"], [[k, v] for k, v in s["items"].items()]),
        f"<p class='{'pass' if s['pass'] else 'fail'}'>acceptance: "
        f"{'PASS' if s['pass'] else 'FAIL'}</p>",
        "<ul>" + "".join(f"<li>{html.escape(c)}</li>" for c in s["criteria"]) + "</ul></section>",
    ]
    for key, title in SECTIONS:
        sec = doc["sections"][key]
        parts.append(f"<section id='{key}'><h2>{title}</h2>")
        for t in sec.get("tables", []):
            parts += _tables(t)
        for note in sec.get("notes", []):
            parts.append(f"<p class='note'>{html.escape(note)}</p>")
        for n, img in enumerate(sec.get("images", []), start=1):
            data = base64.b64encode(images[img]).decode("ascii")
            caption = html.escape(_caption(sec, img))
            parts.append(
                f"<figure><img alt='{html.escape(img)}' src='data:image/png;base64,{data}'>"
                f"<figcaption><b>{title}, figure {n}.</b> {caption}</figcaption></figure>"
            )
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)
