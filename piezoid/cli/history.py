"""``piezoid history``: a stage's headline figures over time, and what changed."""

from __future__ import annotations

from typing import Any

import click

from piezoid.cli.options import echo_json, json_option

#: Figures shown by default (those the stage has), by name suffix.
HEADLINE = (
    "plant.resonance_1_hz",
    "plant.dc_gain",
    "hysteresis.width_pct",
    "pavpf.gain_margin_db",
    "pavpf.phase_margin_deg",
    "validation.rmse_um",
)


def db_read_option(f: Any) -> Any:
    """``--db URL`` of the reading commands (default ``$PIEZOID_DB``)."""
    return click.option(
        "--db",
        "db",
        envvar="PIEZOID_DB",
        required=True,
        metavar="URL",
        help="The database: an SQLAlchemy URL or an SQLite file (default $PIEZOID_DB).",
    )(f)


def headline_names(history: list[Any], wanted: tuple[str, ...]) -> list[str]:
    """The figure names to show: ``wanted`` (exact names) or the default headline set."""
    present: dict[str, None] = {}
    for r in history:
        present.update(dict.fromkeys(r.figures))
    if wanted:
        missing = [w for w in wanted if w not in present]
        if missing:
            raise click.BadParameter(
                f"no figure {missing[0]!r} in this history; figures are e.g. "
                + ", ".join(sorted(present)[:8]),
                param_hint="--figure",
            )
        return list(wanted)
    return [n for h in HEADLINE for n in sorted(present) if n == h or n.endswith("." + h)]


def _cell(f: Any) -> str:
    if f is None or f.value is None:
        return "-"
    if f.lo is not None and f.hi is not None:
        return f"{f.value:.4g} [{f.lo:.4g}, {f.hi:.4g}]"
    return f"{f.value:.4g}"


@click.command("history")
@db_read_option
@click.option("--stage", "stage", required=True, help="The stage's name in the database.")
@click.option("--command", "command", help="Only runs of this command (pipeline, fit-plant ...).")
@click.option(
    "--figure",
    "figures",
    multiple=True,
    help="Show this figure (exact name, repeatable; default a headline set).",
)
@click.option(
    "--threshold",
    type=click.FloatRange(min=0),
    default=10.0,
    show_default=True,
    help="Relative change [%] that counts for a figure without a bootstrap interval.",
)
@click.option(
    "--against",
    type=click.Choice(["previous", "first"]),
    default="previous",
    show_default=True,
    help="Compare the newest run with the run before it, or with the oldest.",
)
@click.option("--plot", type=click.Path(dir_okay=False), help="Plot the figures to this PNG.")
@click.option("--html", "html_path", type=click.Path(dir_okay=False), help="Write an HTML page.")
@click.option("--get", "get_id", type=int, help="Write the stored artifact with this id to -o.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Output file of --get.")
@click.option("--overwrite", is_flag=True, help="Replace existing output files.")
@json_option
@click.pass_context
def history_cmd(ctx: click.Context, **opts: Any) -> None:
    """Each headline figure of a stage over time, and what changed beyond its interval.

    One line per run (oldest data first) with the bootstrap interval where the run has
    one, then the changes of the newest run against the previous one: outside the
    previous interval, or beyond --threshold where there is none. --get ID -o FILE
    writes a stored artifact back, byte for byte (ids: --json).
    """
    from piezoid.cli.options import check_outputs
    from piezoid.db.drift import changes
    from piezoid.db.engine import open_db
    from piezoid.db.queries import get_artifact, run_artifacts, stage_history

    if opts["get_id"] is not None and not opts["output"]:
        raise click.UsageError("--get needs -o FILE")
    if opts["output"] and opts["get_id"] is None:
        raise click.UsageError("-o applies to --get only")
    check_outputs(
        opts["output"], opts["plot"], opts["html_path"], overwrite=opts["overwrite"], inputs=[]
    )
    engine = open_db(opts["db"], create=False)
    try:
        if opts["get_id"] is not None:
            from piezoid.artifacts import write_atomic

            art = get_artifact(engine, opts["get_id"])
            if art.stage != opts["stage"]:
                raise click.BadParameter(
                    f"artifact {art.id} belongs to stage {art.stage}, not {opts['stage']}",
                    param_hint="--get",
                )
            write_atomic(opts["output"], art.content)
            click.echo(f"wrote {opts['output']}: {art.name} of run {art.run_id} ({art.kind})")
            return
        history = stage_history(engine, opts["stage"], opts["command"])
        names = headline_names(history, opts["figures"])
        diff = changes(history, opts["threshold"], opts["against"])
        if opts["as_json"]:
            arts = {r.id: run_artifacts(engine, r.id) for r in history}
    finally:
        engine.dispose()
    if opts["as_json"]:
        echo_json(_json(history, diff, arts))
    else:
        _print(history, names, diff, opts["stage"], opts["against"])
    png = None
    if opts["plot"] or opts["html_path"]:
        from piezoid.artifacts import write_atomic
        from piezoid.db.report import history_html, history_png

        png = history_png(history, names, opts["stage"])
        if opts["plot"]:
            write_atomic(opts["plot"], png)
        if opts["html_path"]:
            write_atomic(opts["html_path"], history_html(history, names, diff, opts["stage"], png))


def _print(history: list[Any], names: list[str], diff: list[Any], stage: str, against: str) -> None:
    from piezoid.db.drift import figure_label

    click.echo(f"stage {stage}: {len(history)} runs")
    heads = ["data time", "run", "command", "status"] + [figure_label(n) for n in names]
    rows = [
        [f"{r.data_time:%Y-%m-%d %H:%M}", str(r.id), r.command, r.status]
        + [_cell(r.figures.get(n)) for n in names]
        for r in history
    ]
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(heads)]
    click.echo("  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True)).rstrip())
    lines = [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in rows
    ]
    click.echo("\n".join(lines))
    flagged = [c for c in diff if c.significant]
    if len(history) < 2:
        click.echo("one run: nothing to compare yet")
    elif flagged:
        what = "the run before" if against == "previous" else "the first run"
        click.echo(f"changed in the newest run since {what} ({len(flagged)}):")
        for c in flagged:
            click.echo(f"  {c.describe()}")
    else:
        click.echo("no figure changed beyond its interval or the threshold")


def _json(history: list[Any], diff: list[Any], arts: dict[int, list[Any]]) -> dict[str, Any]:
    return {
        "runs": [
            {
                "id": r.id,
                "command": r.command,
                "dataset": r.dataset,
                "data_time": r.data_time.isoformat(),
                "data_time_source": r.data_time_source,
                "status": r.status,
                "error": r.error,
                "piezoid_version": r.piezoid_version,
                "artifacts": [
                    {"id": a.id, "name": a.name, "role": a.role, "kind": a.kind}
                    for a in arts.get(r.id, [])
                ],
                "figures": {
                    n: {"value": f.value, "unit": f.unit, "lo": f.lo, "hi": f.hi, "level": f.level}
                    for n, f in r.figures.items()
                },
            }
            for r in history
        ],
        "changes": [
            {
                "name": c.name,
                "old": c.old,
                "new": c.new,
                "unit": c.unit,
                "significant": c.significant,
                "reason": c.reason,
                "text": c.describe(),
            }
            for c in diff
        ],
    }


__all__ = ["HEADLINE", "db_read_option", "headline_names", "history_cmd"]
