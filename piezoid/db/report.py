"""Plots and HTML pages of a stage's history and of a fleet (matplotlib Agg, no click)."""

from __future__ import annotations

import base64
import html
import io
from typing import Any

from piezoid.db.drift import Change, FleetFigure, figure_label

__all__ = ["fleet_html", "fleet_png", "history_html", "history_png"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    # no date or software stamp: the same history gives the same bytes
    fig.savefig(buf, format="png", dpi=90, metadata={"Software": None})
    _pyplot().close(fig)
    return buf.getvalue()


def history_png(history: list[Any], names: list[str], stage: str) -> bytes:
    """Each figure in ``names`` over the data time, with its interval as error bars."""
    plt = _pyplot()
    n = max(len(names), 1)
    fig, axes = plt.subplots(n, 1, figsize=(7.5, 1.9 * n + 0.6), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=False):
        pts = [(r.data_time, r.figures[name]) for r in history if name in r.figures]
        pts = [(t, f) for t, f in pts if f.value is not None]
        if not pts:
            continue
        t = [p[0] for p in pts]
        v = [p[1].value for p in pts]
        ax.plot(t, v, "o-", ms=3, lw=1)
        # the interval as a bar (a percentile interval need not contain the estimate)
        iv = [(ti, f.lo, f.hi) for ti, (_, f) in zip(t, pts, strict=True) if f.lo is not None]
        if iv:
            ax.vlines([x[0] for x in iv], [x[1] for x in iv], [x[2] for x in iv], lw=2, alpha=0.5)
        unit = pts[-1][1].unit
        ax.set_ylabel(f"{figure_label(name)}" + (f" [{unit}]" if unit else ""), fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_title(f"stage {stage}: headline figures over time")
    axes[-1, 0].set_xlabel("time of the data")
    fig.autofmt_xdate()
    fig.tight_layout()
    return _png(fig)


def _img(png: bytes | None) -> str:
    if not png:
        return ""
    data = base64.b64encode(png).decode("ascii")
    return f"<figure><img alt='figures' src='data:image/png;base64,{data}'></figure>"


def _cell(f: Any) -> str:
    if f is None or f.value is None:
        return ""
    text = f"{f.value:.4g}"
    if f.lo is not None and f.hi is not None:
        text += f" [{f.lo:.4g}, {f.hi:.4g}]"
    return html.escape(text)


_STYLE = (
    "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
    "td,th{border:1px solid #ccc;padding:2px 6px;font-size:12px}th{background:#eee}"
    ".flag{color:#b00;font-weight:bold}</style>"
)


def history_html(
    history: list[Any], names: list[str], changes: list[Change], stage: str, png: bytes | None
) -> str:
    """One self-contained page: what changed, the plot, every run with every figure named."""
    rows = []
    for r in history:
        cells = "".join(f"<td>{_cell(r.figures.get(n))}</td>" for n in names)
        rows.append(
            f"<tr><td>{r.data_time:%Y-%m-%d %H:%M}</td><td>{r.id}</td>"
            f"<td>{html.escape(r.command)}</td><td>{html.escape(r.status)}</td>{cells}</tr>"
        )
    head = "".join(
        f"<th>{html.escape(figure_label(n))} [{html.escape(_unit(history, n))}]</th>" for n in names
    )
    flagged = [c for c in changes if c.significant]
    items = "".join(f"<li class='flag'>{html.escape(c.describe())}</li>" for c in flagged)
    items = items or "<li>nothing beyond its interval or the threshold</li>"
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>piezoid history: "
        f"{html.escape(stage)}</title>{_STYLE}</head><body>"
        f"<h1>Stage {html.escape(stage)}: {len(history)} runs</h1>"
        f"<h2>Changed since the previous run</h2><ul>{items}</ul>{_img(png)}"
        f"<h2>Runs</h2><table><tr><th>data time</th><th>run</th><th>command</th>"
        f"<th>status</th>{head}</tr>{''.join(rows)}</table></body></html>\n"
    )


def _unit(history: list[Any], name: str) -> str:
    for r in reversed(history):
        if name in r.figures:
            return r.figures[name].unit
    return ""


def fleet_png(figs: list[FleetFigure], runs: list[Any], names: list[str]) -> bytes:
    """Strip plots of the named figures over the units, limits shaded, outliers labelled."""
    plt = _pyplot()
    chosen = [f for f in figs if f.name in names]
    n = max(len(chosen), 1)
    fig, axes = plt.subplots(1, n, figsize=(2.4 * n + 0.8, 3.6), squeeze=False)
    for ax, f in zip(axes[0], chosen, strict=False):
        vals = [(r.stage, r.figures[f.name].value) for r in runs if f.name in r.figures]
        vals = [(s, v) for s, v in vals if v is not None]
        ax.axhspan(f.lo, f.hi, color="tab:green", alpha=0.15)
        ax.axhline(f.median, color="tab:green", lw=1)
        out = {s for s, _ in f.outliers}
        for s, v in vals:
            ax.plot([0.0], [v], "o", color="tab:red" if s in out else "tab:blue", ms=4)
            if s in out:
                ax.annotate(s, (0.0, v), xytext=(4, 0), textcoords="offset points", fontsize=7)
        ax.set_xticks([])
        ax.set_title(figure_label(f.name) + (f" [{f.unit}]" if f.unit else ""), fontsize=8)
    fig.tight_layout()
    return _png(fig)


def fleet_html(figs: list[FleetFigure], runs: list[Any], k: float, png: bytes | None) -> str:
    """The fleet page: pass/fail counts, the units outside the limits, every figure's spread."""
    counts: dict[str, int] = {}
    for r in runs:
        counts[r.status] = counts.get(r.status, 0) + 1
    count_text = ", ".join(f"{v} {k_}" for k_, v in sorted(counts.items()))
    rows = []
    for f in figs:
        flag = " class='flag'" if f.outliers else ""
        outl = ", ".join(f"{s} ({v:.4g})" for s, v in f.outliers)
        rows.append(
            f"<tr{flag}><td>{html.escape(figure_label(f.name))}</td><td>{html.escape(f.unit)}</td>"
            f"<td>{f.n}</td><td>{f.median:.4g}</td><td>{f.mad:.3g}</td>"
            f"<td>{f.lo:.4g} .. {f.hi:.4g}</td><td>{f.minimum:.4g} .. {f.maximum:.4g}</td>"
            f"<td>{html.escape(outl)}</td></tr>"
        )
    errors = "".join(
        f"<li>{html.escape(r.stage)}: {html.escape(r.error or '')}</li>"
        for r in runs
        if r.status == "error"
    )
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>piezoid fleet</title>"
        f"{_STYLE}</head><body><h1>Fleet: {len(runs)} units</h1><p>{count_text}</p>"
        + (f"<h2>Errors</h2><ul>{errors}</ul>" if errors else "")
        + _img(png)
        + f"<h2>Figures (limits median ± {k:g}·1.4826·MAD)</h2><table><tr><th>figure</th>"
        "<th>unit</th><th>n</th><th>median</th><th>MAD</th><th>limits</th><th>range</th>"
        f"<th>outside</th></tr>{''.join(rows)}</table></body></html>\n"
    )
