"""``piezoid fleet``: the spread of every headline figure over the units, and the outliers."""

from __future__ import annotations

from typing import Any

import click

from piezoid.cli.history import HEADLINE, db_read_option
from piezoid.cli.options import echo_json, json_option


@click.command("fleet")
@db_read_option
@click.option(
    "--command",
    "command",
    default="pipeline",
    show_default=True,
    help="Judge the newest run of this command of every stage.",
)
@click.option(
    "-k",
    "k",
    type=click.FloatRange(min=0, min_open=True),
    default=3.5,
    show_default=True,
    help="Limits at median ± k·1.4826·MAD [-] (3.5: the modified z-score rule).",
)
@click.option(
    "--figure",
    "figures",
    multiple=True,
    help="Judge only this figure (exact name, repeatable; default every figure).",
)
@click.option("--html", "html_path", type=click.Path(dir_okay=False), help="Write an HTML page.")
@click.option("--overwrite", is_flag=True, help="Replace an existing --html page.")
@json_option
def fleet_cmd(**opts: Any) -> None:
    """Distribution of each headline figure over the fleet, and the units outside it.

    One unit is one stage; its newest run of --command counts. Prints the pass/fail
    counts, every figure with units outside median ± k·1.4826·MAD (Iglewicz and
    Hoaglin 1993), and per unit the figures it is out on.
    """
    from piezoid.cli.options import check_outputs
    from piezoid.db.drift import figure_label, fleet_figures
    from piezoid.db.engine import open_db
    from piezoid.db.queries import fleet_runs
    from piezoid.errors import DatabaseError

    check_outputs(opts["html_path"], overwrite=opts["overwrite"], inputs=[])
    engine = open_db(opts["db"], create=False)
    try:
        runs = fleet_runs(engine, opts["command"])
    finally:
        engine.dispose()
    if not runs:
        raise DatabaseError(f"no {opts['command']} run in the database")
    figs = fleet_figures(runs, opts["k"])
    if opts["figures"]:
        known = {f.name for f in figs}
        missing = [n for n in opts["figures"] if n not in known]
        if missing:
            raise click.BadParameter(
                f"no figure {missing[0]!r} held by three or more units", param_hint="--figure"
            )
        figs = [f for f in figs if f.name in opts["figures"]]
    counts: dict[str, int] = {}
    for r in runs:
        counts[r.status] = counts.get(r.status, 0) + 1
    by_unit: dict[str, list[str]] = {}
    for f in figs:
        for st, _ in f.outliers:
            by_unit.setdefault(st, []).append(f.name)
    if opts["as_json"]:
        echo_json(
            {
                "units": len(runs),
                "status": counts,
                "k": opts["k"],
                "figures": [
                    {
                        "name": f.name,
                        "unit": f.unit,
                        "n": f.n,
                        "median": f.median,
                        "mad": f.mad,
                        "lo": f.lo,
                        "hi": f.hi,
                        "min": f.minimum,
                        "max": f.maximum,
                        "outliers": [{"stage": s, "value": v} for s, v in f.outliers],
                    }
                    for f in figs
                ],
                "outlier_units": by_unit,
            }
        )
    else:
        status = ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
        click.echo(f"fleet: {len(runs)} units ({status}); limits median ± {opts['k']:g}·1.4826·MAD")
        shown = [f for f in figs if f.outliers or any(f.name.endswith(h) for h in HEADLINE)]
        heads = ("figure", "unit", "n", "median", "MAD", "limits", "outside")
        rows = [
            (
                figure_label(f.name),
                f.unit,
                str(f.n),
                f"{f.median:.4g}",
                f"{f.mad:.3g}",
                f"{f.lo:.4g} .. {f.hi:.4g}",
                ", ".join(f"{s} ({v:.4g})" for s, v in f.outliers) or "-",
            )
            for f in shown
        ]
        widths = [
            max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(heads)
        ]
        click.echo("  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True)).rstrip())
        for r in rows:
            click.echo("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
        for r in runs:
            if r.status == "error":
                click.echo(f"{r.stage}: error: {r.error}")
        if by_unit:
            for st, names in sorted(by_unit.items()):
                # the headline figures first: a resonance says more than a gain symbol
                names = sorted(names, key=lambda n: (not any(n.endswith(h) for h in HEADLINE), n))
                click.echo(
                    f"{st}: outside on {len(names)} figure(s): "
                    + ", ".join(figure_label(n) for n in names[:6])
                    + (" ..." if len(names) > 6 else "")
                )
        else:
            click.echo("no unit outside the limits")
    if opts["html_path"]:
        from piezoid.artifacts import write_atomic
        from piezoid.db.report import fleet_html, fleet_png

        names = [f.name for f in figs if any(f.name.endswith(h) for h in HEADLINE)]
        png = fleet_png(figs, runs, names[:6]) if names else None
        write_atomic(opts["html_path"], fleet_html(figs, runs, opts["k"], png))
