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
    from piezoid.artifacts import load_artifact
    from piezoid.data import write_log
    from piezoid.errors import ParameterError
    from piezoid.hysteresis.fitting import io_for, model_from_artifact
    from piezoid.metrics import fit_metrics

    doc = load_artifact(model_path, "hysteresis-model")
    direction = opts["direction"] or doc["direction"]
    predictor = model_from_artifact(doc, direction)
    from piezoid.hysteresis.scoring import predict_after, score_start

    log = read_log_from_options(log_path, opts)
    sigma = float(doc.get("fit", {}).get("smooth_sigma_samples", 0.0))
    x, target = io_for(log, direction, sigma)
    history = None
    if opts["history_path"]:
        earlier = read_log_from_options(opts["history_path"], opts)
        if abs(earlier.dt - log.dt) > 1e-6 * log.dt:
            raise ParameterError(
                f"{earlier.source}: sampled at {earlier.dt:g} s, {log.source} at {log.dt:g} s"
            )
        history = io_for(earlier, direction, sigma)[0]
    periodic = opts["initial"] == "periodic"
    out = predict_after(predictor, x, log.dt, history=history, periodic=periodic)
    k0, notes = score_start(
        doc["model"],
        direction,
        x,
        {**doc.get("params", {}), **doc.get("fit", {}).get("tdnn_options", {})},
        score_all=opts["score_all"] or history is not None or periodic,
    )
    if direction == "forward":
        cols = {"t_s": log.t, "u_V": log.u, "y_um": log.y, "y_model_um": out}
    else:
        cols = {"t_s": log.t, "y_um": log.y, "u_V": log.u, "u_model_V": out}
    write_log(
        opts["output"],
        cols,
        dict.fromkeys(cols, "%.10g"),
        comments=[
            f"piezoid predict: {doc['model']} {direction} model {model_path} on {log.source}"
        ],
    )
    metrics = fit_metrics(target[k0:], out[k0:])
    scored = float(log.t[k0])
    if opts["as_json"]:
        echo_json(
            {
                "output": opts["output"],
                "direction": direction,
                "metrics": metrics,
                "scored_from_s": scored,
                "scoring_notes": notes,
            }
        )
    else:
        unit = "um" if direction == "forward" else "V"
        click.echo(
            f"wrote {opts['output']}: {doc['model']} {direction} on {log.source}: "
            f"RMSE {metrics['rmse']:.4g} {unit} ({metrics['rmse_pct']:.3f} %), "
            f"max {metrics['max_error']:.4g} {unit}; scored from t = {scored:.6g} s"
        )
        for n in notes:
            click.echo(f"  note: {n}")
