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
@log_options
@output_option()
@json_option
def predict_cmd(model_path: str, log_path: str, **opts: Any) -> None:
    """Run a hysteresis model on LOG and write t, u, y, y_model (inverse: t, y, u, u_model).

    So anyone can check a model against data without trusting piezoid's metrics.
    """
    check_outputs(opts["output"], overwrite=opts["overwrite"], inputs=[model_path, log_path])
    from piezoid.artifacts import load_artifact
    from piezoid.data import write_log
    from piezoid.hysteresis.fitting import io_for, model_from_artifact
    from piezoid.metrics import fit_metrics

    doc = load_artifact(model_path, "hysteresis-model")
    direction = opts["direction"] or doc["direction"]
    predictor = model_from_artifact(doc, direction)
    log = read_log_from_options(log_path, opts)
    sigma = float(doc.get("fit", {}).get("smooth_sigma_samples", 0.0))
    x, target = io_for(log, direction, sigma)
    out = predictor.predict(x, log.dt)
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
    metrics = fit_metrics(target, out)
    if opts["as_json"]:
        echo_json({"output": opts["output"], "direction": direction, "metrics": metrics})
    else:
        unit = "um" if direction == "forward" else "V"
        click.echo(
            f"wrote {opts['output']}: {doc['model']} {direction} on {log.source}: "
            f"RMSE {metrics['rmse']:.4g} {unit} ({metrics['rmse_pct']:.3f} %), "
            f"max {metrics['max_error']:.4g} {unit}"
        )
