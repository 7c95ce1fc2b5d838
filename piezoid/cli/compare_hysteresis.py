"""``piezoid compare-hysteresis``: several hysteresis models on the same data, one table."""

from __future__ import annotations

from typing import Any

import click

from piezoid.cli.fit_hysteresis import CreepSpec
from piezoid.cli.options import (
    check_outputs,
    echo_json,
    json_option,
    log_options,
    note,
    read_log_from_options,
    seed_option,
)
from piezoid.cli.progress import progress_option
from piezoid.registry import HYSTERESIS_MODELS


@click.command("compare-hysteresis")
@click.argument("log_path", metavar="LOG", type=click.Path(dir_okay=False))
@click.option(
    "--validate",
    "validate_paths",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="Held-out log (repeatable).",
)
@click.option(
    "--score-all",
    is_flag=True,
    help="Score held-out logs from their first sample (default: from where the input has "
    "visited its minimum and maximum, so the unknown initial state no longer matters).",
)
@click.option(
    "--models", default="pi,mpi,rdpi,tdnn", show_default=True, help="Comma-separated models."
)
@click.option(
    "--direction",
    type=click.Choice(["forward", "inverse"]),
    default="forward",
    show_default=True,
    help="forward: voltage to displacement (errors in um); inverse: displacement to voltage "
    "(errors in V).",
)
@click.option("--epochs", type=int, default=1000, show_default=True, help="TDNN epoch limit.")
@seed_option("TDNN seed.")
@click.option(
    "--creep",
    type=CreepSpec(),
    default="none",
    show_default=True,
    help="Also fit pi, mpi and rdpi with these creep lags (auto or N) and show both rows "
    "(model and model+creep), so the effect of creep on held-out logs is visible.",
)
@click.option(
    "-o", "--output", type=click.Path(dir_okay=False), help="Also write the table as JSON."
)
@click.option("--overwrite", is_flag=True, help="Replace the output file if it exists.")
@log_options
@json_option
@progress_option
@click.pass_context
def compare_hysteresis_cmd(ctx: click.Context, log_path: str, **opts: Any) -> None:
    """Fit each model on LOG and compare train and held-out errors and fit time.

    With --creep auto (or N) each of pi, mpi and rdpi is fitted twice, without and with
    creep lags, one row each (``pi`` and ``pi+creep``).
    """
    models = [m.strip() for m in opts["models"].split(",") if m.strip()]
    unknown = [m for m in models if m not in HYSTERESIS_MODELS]
    if unknown:
        raise click.BadParameter(
            f"unknown model {unknown[0]!r}; models are {', '.join(HYSTERESIS_MODELS)}",
            param_hint="--models",
        )
    check_outputs(
        opts["output"], overwrite=opts["overwrite"], inputs=[log_path, *opts["validate_paths"]]
    )
    from piezoid.api import compare_hysteresis

    log = read_log_from_options(log_path, opts)
    held = [read_log_from_options(p, opts) for p in opts["validate_paths"]]
    doc = compare_hysteresis(
        log,
        models,
        opts["direction"],
        validate=held,
        score_all=opts["score_all"],
        epochs=opts["epochs"],
        seed=opts["seed"],
        creep=opts["creep"],
        report=lambda message: note(ctx, message),
    )
    rows = doc["models"]
    if opts["output"]:
        import json

        from piezoid.artifacts import write_atomic

        write_atomic(opts["output"], json.dumps(doc, indent=2, allow_nan=False) + "\n")
    if opts["as_json"]:
        echo_json(doc)
        return
    unit = "um" if opts["direction"] == "forward" else "V"
    names = ["train"] + [v.source for v in held]
    click.echo(f"RMSE [{unit}] / max [{unit}] / RMSE % of span; fitted on {log.source}")
    click.echo(f"  {'model':<10} {'fit [s]':>8}  " + "  ".join(f"{n[:22]:>24}" for n in names))
    for r in rows:
        cells = [r["train"]] + [v["metrics"] for v in r["validation"]]
        text = "  ".join(
            f"{c['rmse']:7.3g} /{c['max_error']:6.3g} /{c['rmse_pct']:6.2f}%".rjust(24)
            for c in cells
        )
        click.echo(f"  {r['model']:<10} {r['fit_seconds']:8.2f}  {text}")
    for i, v in enumerate(held):
        starts = {r["model"]: r["validation"][i]["scored_from_s"] for r in rows}
        text = ", ".join(f"{m} {t:.6g}" for m, t in starts.items())
        if len(set(starts.values())) == 1:
            text = f"{next(iter(starts.values())):.6g}"
        click.echo(f"  {v.source}: scored from t = {text} s")
