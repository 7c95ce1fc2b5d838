"""``piezoid compensate``: feedforward voltage from a desired displacement."""

from __future__ import annotations

from typing import Any

import click

from piezoid.cli.options import check_outputs, echo_json, json_option, note, output_option


@click.command("compensate")
@click.argument("model_path", metavar="MODEL.json", type=click.Path(dir_okay=False))
@click.argument("ref_path", metavar="REFERENCE.csv", type=click.Path(dir_okay=False))
@click.option("--time-col", help="Time column of the reference [s].")
@click.option("--ref-col", help="Reference column [um] (default: auto-detect).")
@click.option("--fs", type=float, help="Sample rate [Hz] when the reference has no time column.")
@click.option("--vmin", type=float, default=0.0, show_default=True, help="Amplifier minimum [V].")
@click.option("--vmax", type=float, default=150.0, show_default=True, help="Amplifier maximum [V].")
@click.option("--stage", help="Also run the drive through this virtual stage (stack-a, ttp, FILE).")
@click.option("--seed", type=int, default=0, show_default=True, help="Sensor-noise seed (--stage).")
@output_option()
@json_option
@click.pass_context
def compensate_cmd(ctx: click.Context, model_path: str, ref_path: str, **opts: Any) -> None:
    """Run REFERENCE.csv (desired displacement, um) through the inverse model.

    Writes t_s, ref_um, u_V. PI and modified PI models are inverted analytically; a
    rate-dependent PI needs its identified inverse (fit-hysteresis --direction inverse).
    With --stage, reports the open-loop hysteresis reduction on the virtual stage.
    """
    check_outputs(opts["output"], overwrite=opts["overwrite"])
    from piezoid.artifacts import load_artifact
    from piezoid.data import read_reference, write_log
    from piezoid.hysteresis.compensation import feedforward
    from piezoid.hysteresis.fitting import displacement_range, model_from_artifact

    doc = load_artifact(model_path, "hysteresis-model")
    inverse = model_from_artifact(doc, "inverse")
    stage = None
    if opts["stage"]:
        from piezoid.simulate import load_stage

        stage = load_stage(opts["stage"])
    ref = read_reference(
        ref_path, time_col=opts["time_col"], ref_col=opts["ref_col"], fs=opts["fs"]
    )
    ff = feedforward(
        inverse,
        ref.r,
        ref.dt,
        v_range=(opts["vmin"], opts["vmax"]),
        model_range=displacement_range(doc),
    )
    if ff.n_reference_clamped:
        note(
            ctx,
            f"warning: {ff.n_reference_clamped} of {ref.r.size} reference samples lie outside "
            "the displacement range the model was fitted on; clamped to it",
        )
    if ff.n_drive_clamped:
        note(
            ctx,
            f"warning: {ff.n_drive_clamped} of {ref.r.size} drive samples clamped to the "
            f"amplifier range {opts['vmin']:g}..{opts['vmax']:g} V",
        )
    cols = {"t_s": ref.t, "ref_um": ref.r, "u_V": ff.u}
    summary: dict[str, Any] = {
        "output": opts["output"],
        "model": doc["model"],
        "n": int(ref.r.size),
        "reference_clamped": ff.n_reference_clamped,
        "drive_clamped": ff.n_drive_clamped,
    }
    if stage is not None:
        from piezoid.validate.openloop import open_loop_check

        summary["stage"] = stage.name
        summary["open_loop"] = open_loop_check(
            stage, ff.reference, ff.u, 1.0 / ref.dt, seed=opts["seed"]
        )
    write_log(
        opts["output"],
        cols,
        dict.fromkeys(cols, "%.10g"),
        comments=[
            f"piezoid compensate: {doc['model']} inverse of {model_path}, reference {ref.source}"
        ],
    )
    if opts["as_json"]:
        echo_json(summary)
        return
    click.echo(f"wrote {opts['output']}: {summary['n']} samples of feedforward voltage")
    if stage is not None:
        ol = summary["open_loop"]
        click.echo(
            f"  on stage {stage.name}: loop width {ol['width_before_pct']:.2f} % -> "
            f"{ol['width_after_pct']:.2f} % of span (reduction {ol['loop_reduction_pct']:.1f} %), "
            f"RMSE {ol['rmse']:.4g} um, max {ol['e_ma']:.4g} um"
        )
