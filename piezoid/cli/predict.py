"""``piezoid predict``: a hysteresis model's output on any log, next to the measurement."""

from __future__ import annotations

from typing import Any

import click

from piezoid.cli.options import (
    check_outputs,
    echo_json,
    json_option,
    log_options,
    output_option,
    read_log_from_options,
)


@click.command("predict")
@click.argument("model_path", metavar="MODEL.json", type=click.Path(dir_okay=False))
@click.argument("log_path", metavar="LOG", type=click.Path(dir_okay=False))
@click.option(
    "--direction",
    type=click.Choice(["forward", "inverse"]),
    help="Direction to run (default: the model's; PI and MPI can run either way).",
)
@click.option(
    "--history",
    "history_path",
    type=click.Path(dir_okay=False),
    help="Earlier log whose input is run first to set the model's state; the prediction is "
    "written for LOG only (and scored from its first sample).",
)
@click.option(
    "--initial",
    type=click.Choice(["zero", "periodic"]),
    default="zero",
    show_default=True,
    help="State before LOG (or --history): zero (the model's own initial state), or "
    "periodic (LOG's input run once first, as for a periodic log).",
)
@click.option(
    "--score-all",
    is_flag=True,
    help="Score every sample (default: from where the input has visited its minimum and "
    "maximum, unless --history sets the state).",
)
@log_options
@output_option()
@json_option
def predict_cmd(model_path: str, log_path: str, **opts: Any) -> None:
    """Run a hysteresis model on LOG and write t, u, y, y_model (inverse: t, y, u, u_model).

    So anyone can check a model against data without trusting piezoid's metrics. LOG's
    initial state is unknown: the printed error is scored from where the input has
    visited its minimum and maximum (see --score-all), or from the start with --history.
    """
    check_outputs(
        opts["output"],
        overwrite=opts["overwrite"],
        inputs=[model_path, log_path, *([opts["history_path"]] if opts["history_path"] else [])],
    )
    from piezoid import api

    made = api.predict(
        model_path,
        log_path,
        direction=opts["direction"],
        history=opts["history_path"],
        initial=opts["initial"],
        score_all=bool(opts["score_all"]),
        read=lambda path: read_log_from_options(path, opts),
    )
    made.save(opts["output"])
    s = made.summary
    metrics, scored, notes = s["metrics"], s["scored_from_s"], s["scoring_notes"]
    if opts["as_json"]:
        echo_json(
            {
                "output": opts["output"],
                "direction": s["direction"],
                "metrics": metrics,
                "scored_from_s": scored,
                "scoring_notes": notes,
            }
        )
    else:
        unit = "um" if s["direction"] == "forward" else "V"
        click.echo(
            f"wrote {opts['output']}: {s['model']} {s['direction']} on {s['source']}: "
            f"RMSE {metrics['rmse']:.4g} {unit} ({metrics['rmse_pct']:.3f} %), "
            f"max {metrics['max_error']:.4g} {unit}; scored from t = {scored:.6g} s"
        )
        for n in notes:
            click.echo(f"  note: {n}")
