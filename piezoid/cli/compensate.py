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
@click.option(
    "--pose",
    is_flag=True,
    help="REFERENCE.csv is a pose (t, dz [um], theta_x, theta_y [mrad]); MODEL.json is a "
    "comma-separated list of the three actuators' models (PEA1,PEA2,PEA3).",
)
@click.option("--l-mm", type=float, default=89.0, show_default=True, help="Stage geometry l [mm].")
@click.option("--h-mm", type=float, default=77.0, show_default=True, help="Stage geometry h [mm].")
@output_option()
@json_option
@click.pass_context
def compensate_cmd(ctx: click.Context, model_path: str, ref_path: str, **opts: Any) -> None:
    """Run REFERENCE.csv (desired displacement, um) through the inverse model.

    Writes t_s, ref_um, u_V. PI and modified PI models are inverted analytically; a
    rate-dependent PI needs its identified inverse (fit-hysteresis --direction inverse).
    With --stage, reports the open-loop hysteresis reduction on the virtual stage.
    """
    from piezoid.checks import check_range_order

    check_range_order(opts["vmin"], opts["vmax"], "--vmin", "--vmax")
    check_outputs(
        opts["output"],
        overwrite=opts["overwrite"],
        inputs=[*model_path.split(","), ref_path, opts["stage"]],
    )
    if opts["pose"]:
        _compensate_pose(ctx, model_path, ref_path, opts)
        return
    from piezoid.artifacts import load_artifact
    from piezoid.data import read_reference, write_log
    from piezoid.hysteresis.fitting import model_from_artifact

    doc = load_artifact(model_path, "hysteresis-model")
    model_from_artifact(doc, "inverse")  # refuse a model without an inverse before any work
    stage = None
    if opts["stage"]:
        from piezoid.stage import load_stage

        stage = load_stage(opts["stage"])
    ref = read_reference(
        ref_path, time_col=opts["time_col"], ref_col=opts["ref_col"], fs=opts["fs"]
    )
    ff = _feedforward_noted(ctx, doc, ref.r, ref.dt, opts, "")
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
            f"  on stage {stage.name}: loop width {_pct(ol['width_before_pct'], 2)} -> "
            f"{_pct(ol['width_after_pct'], 2)} of span "
            f"(reduction {_pct(ol['loop_reduction_pct'], 1)}), "
            f"RMSE {ol['rmse']:.4g} um, max {ol['e_ma']:.4g} um"
        )


def _pct(value: float | None, digits: int) -> str:
    """A percentage for the terminal, or "n/a" (no loop: the reference has no reversal)."""
    return "n/a" if value is None else f"{value:.{digits}f} %"


def _compensate_pose(
    ctx: click.Context, model_paths: str, pose_path: str, opts: dict[str, Any]
) -> None:
    """Three inverse models, one pose trajectory: the three actuators' feedforward."""
    from piezoid.artifacts import load_artifact
    from piezoid.data import read_pose, write_log
    from piezoid.errors import ParameterError
    from piezoid.kinematics import pose_to_strokes

    paths = [p for p in model_paths.split(",") if p]
    if len(paths) != 3:
        raise ParameterError(f"--pose needs three models (PEA1,PEA2,PEA3), got {len(paths)}")
    docs = [load_artifact(p, "hysteresis-model") for p in paths]
    pose = read_pose(pose_path, fs=opts["fs"])
    strokes = pose_to_strokes(pose.pose, l_mm=opts["l_mm"], h_mm=opts["h_mm"])
    names = []
    cols: dict[str, Any] = {"t_s": pose.t}
    drives = []
    for i, doc in enumerate(docs):
        chans = [c for c in doc.get("provenance", {}).get("channels", []) if c]
        name = chans[0] if len(chans) == 1 else f"PEA{i + 1}"
        names.append(name)
        ff = _feedforward_noted(ctx, doc, strokes[:, i], pose.dt, opts, f"{name}: ")
        cols[f"ref_{name}_um"] = ff.reference
        drives.append(ff.u)
    for name, u in zip(names, drives, strict=True):
        cols[f"u_{name}_V"] = u
    summary: dict[str, Any] = {"output": opts["output"], "actuators": names, "n": int(pose.t.size)}
    if opts["stage"]:
        from piezoid.stage import load_stage
        from piezoid.validate.openloop import pose_open_loop

        stage = load_stage(opts["stage"])
        if len(stage.actuators) != 3:
            raise ParameterError(
                f"--pose --stage needs a three-actuator stage; {stage.name} has "
                f"{len(stage.actuators)}"
            )
        summary.update(
            pose_open_loop(
                stage,
                strokes,
                drives,
                1.0 / pose.dt,
                names,
                l_mm=opts["l_mm"],
                h_mm=opts["h_mm"],
                seed=opts["seed"],
            )
        )
    write_log(
        opts["output"],
        cols,
        dict.fromkeys(cols, "%.10g"),
        comments=[f"piezoid compensate --pose: {', '.join(paths)}; pose {pose.source}"],
    )
    if opts["as_json"]:
        echo_json(summary)
        return
    click.echo(
        f"wrote {opts['output']}: feedforward for {', '.join(names)} ({summary['n']} samples)"
    )
    if "pose_rmse" in summary:
        pr = summary["pose_rmse"]
        per = ", ".join(f"{n} {v:.4g} um" for n, v in summary["actuators_rmse_um"].items())
        click.echo(
            f"  open loop on {opts['stage']}: RMSE {per}; dz {pr['dz_um']:.4g} um, "
            f"theta_x {pr['theta_x_mrad']:.4g} mrad, theta_y {pr['theta_y_mrad']:.4g} mrad"
        )


def _feedforward_noted(
    ctx: click.Context, doc: dict[str, Any], ref: Any, dt: float, opts: dict[str, Any], who: str
) -> Any:
    """The inverse model's drive for a reference, with the clamping warnings on stderr."""
    from piezoid.hysteresis.compensation import feedforward
    from piezoid.hysteresis.fitting import displacement_range, model_from_artifact

    ff = feedforward(
        model_from_artifact(doc, "inverse"),
        ref,
        dt,
        v_range=(opts["vmin"], opts["vmax"]),
        model_range=displacement_range(doc),
    )
    n = len(ref)
    if ff.n_reference_clamped:
        note(
            ctx,
            f"warning: {who}{ff.n_reference_clamped} of {n} reference samples lie outside "
            "the displacement range the model was fitted on; clamped to it",
        )
    if ff.n_drive_clamped:
        note(
            ctx,
            f"warning: {who}{ff.n_drive_clamped} of {n} drive samples clamped to the "
            f"amplifier range {opts['vmin']:g}..{opts['vmax']:g} V",
        )
    return ff
