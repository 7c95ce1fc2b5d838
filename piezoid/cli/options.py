"""Options shared by several commands, and the output-file conventions."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from piezoid.errors import OutputExistsError

F = Callable[..., Any]


def log_options(f: F) -> F:
    """Column and sampling options of every command that reads a log."""
    opts = [
        click.option("--time-col", help="Time column [s] (default: auto-detect t|time)."),
        click.option(
            "--input-col",
            help="Input (voltage) column; comma-separated for channels (default: auto).",
        ),
        click.option(
            "--output-col",
            help="Output (displacement) column; comma-separated for channels (default: auto).",
        ),
        click.option("--fs", type=float, help="Sample rate [Hz] when the log has no time column."),
        click.option(
            "--channel",
            help="Channel of a multi-channel log (e.g. PEA2), or all where a command supports it.",
        ),
        click.option(
            "--allow-jitter",
            is_flag=True,
            help="Resample onto a uniform grid instead of rejecting > 1 % period jitter.",
        ),
        click.option(
            "--input-unit",
            help="Unit of the input column when its name does not say (mV, V, kV are "
            "converted to V; any other is kept as it is).",
        ),
        click.option(
            "--output-unit",
            help="Unit of the output column when its name does not say (nm, um, mm, m are "
            "converted to um; any other is kept as it is).",
        ),
        click.option(
            "--skip-rows",
            type=click.IntRange(min=0),
            help="File lines before the header (default: a preamble is found).",
        ),
        click.option(
            "--table",
            type=click.IntRange(min=1),
            help="Table N of a file with several (default: the first with known columns).",
        ),
    ]
    for opt in reversed(opts):
        f = opt(f)
    return f


def _split(value: str | None) -> str | tuple[str, ...] | None:
    if value is None or "," not in value:
        return value
    return tuple(v.strip() for v in value.split(","))


def read_log_from_options(path: str, opts: dict[str, Any]) -> Any:
    """Call :func:`piezoid.data.read_log` with the options of :func:`log_options`."""
    from piezoid.data import read_log

    log = read_log(
        path,
        time_col=opts.get("time_col"),
        input_col=_split(opts.get("input_col")),
        output_col=_split(opts.get("output_col")),
        fs=opts.get("fs"),
        allow_jitter=bool(opts.get("allow_jitter")),
        input_unit=opts.get("input_unit"),
        output_unit=opts.get("output_unit"),
        skip_rows=opts.get("skip_rows"),
        table=opts.get("table"),
    )
    for w in log.warnings:
        click.echo(f"warning: {w}", err=True)
    channel = opts.get("channel")
    return log.channel(channel) if channel and channel != "all" else log


def parse_range(text: str | None, option: str) -> tuple[float | None, float | None]:
    """``A:B`` (either side may be empty) as two floats or None."""
    if text is None:
        return None, None
    parts = text.split(":")
    if len(parts) != 2:
        raise click.BadParameter(f"expected START:END, got {text!r}", param_hint=option)
    try:
        lo, hi = (float(p) if p.strip() else None for p in parts)
    except ValueError:
        raise click.BadParameter(
            f"expected numbers START:END, got {text!r}", param_hint=option
        ) from None
    if lo is not None and hi is not None and not hi > lo:
        raise click.BadParameter(f"END must exceed START, got {text!r}", param_hint=option)
    return lo, hi


def output_option(required: bool = True) -> Callable[[F], F]:
    """``-o/--output`` and ``--overwrite``."""

    def deco(f: F) -> F:
        f = click.option("--overwrite", is_flag=True, help="Replace the output file if it exists.")(
            f
        )
        return click.option(
            "-o",
            "--output",
            type=click.Path(dir_okay=False),
            required=required,
            help="Output file (written atomically).",
        )(f)

    return deco


def json_option(f: F) -> F:
    """``--json``: print one JSON document on stdout instead of the table."""
    return click.option("--json", "as_json", is_flag=True, help="Print one JSON document.")(f)


def check_outputs(*paths: str | None, overwrite: bool) -> None:
    """Refuse existing outputs (unless ``overwrite``) and missing directories, before any work."""
    for p in paths:
        if p is None:
            continue
        path = Path(p)
        if path.exists() and not overwrite:
            raise OutputExistsError(f"{path}: exists; pass --overwrite to replace it")
        parent = path.parent if str(path.parent) else Path(".")
        if not parent.is_dir():
            raise OutputExistsError(f"{path}: directory {parent} does not exist")


def echo_json(doc: Any) -> None:
    """Print one JSON document on stdout."""
    click.echo(json.dumps(doc, indent=2, allow_nan=False))


def note(ctx: click.Context, message: str, level: int = 0) -> None:
    """A message on stderr, shown when the verbosity is at least ``level``."""
    verbose = (ctx.find_root().obj or {}).get("verbose", 0)
    if verbose >= level:
        click.echo(message, err=True)
