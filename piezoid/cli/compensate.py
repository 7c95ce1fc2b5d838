"""``piezoid compensate``: feedforward voltage from a desired displacement."""

from __future__ import annotations

from typing import Any

import click

from piezoid.cli.options import (
    SAMPLE_RATE,
    check_outputs,
    echo_json,
    json_option,
    note,
    output_option,
    seed_option,
)


@click.command("compensate")
@click.argument("model_path", metavar="MODEL.json", type=click.Path(dir_okay=False))
@click.argument("ref_path", metavar="REFERENCE.csv", type=click.Path(dir_okay=False))
@click.option("--time-col", help="Time column of the reference [s].")
@click.option("--ref-col", help="Reference column [um] (default: auto-detect).")
@click.option(
    "--fs", type=SAMPLE_RATE, help="Sample rate [Hz] when the reference has no time column."
)
@click.option("--vmin", type=float, default=0.0, show_default=True, help="Amplifier minimum [V].")
@click.option("--vmax", type=float, default=150.0, show_default=True, help="Amplifier maximum [V].")
@click.option("--stage", help="Also run the drive through this virtual stage (stack-a, ttp, FILE).")
@seed_option("Sensor-noise seed (--stage).")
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
    from piezoid.api import compensate, compensate_pose

    common = {
        "v_range": (opts["vmin"], opts["vmax"]),
        "stage": opts["stage"],
        "seed": opts["seed"],
        "fs": opts["fs"],
        "report": lambda message: note(ctx, message),
    }
    if opts["pose"]:
        paths = [p for p in model_path.split(",") if p]
        geometry = {"l_mm": opts["l_mm"], "h_mm": opts["h_mm"]}
        comp = compensate_pose(paths, ref_path, **geometry, **common)
    else:
        columns = {"time_col": opts["time_col"], "ref_col": opts["ref_col"]}
        comp = compensate(model_path, ref_path, **columns, **common)
    summary: dict[str, Any] = {"output": opts["output"], **comp.summary}
    comp.save(opts["output"])
    if opts["as_json"]:
        echo_json(summary)
    elif opts["pose"]:
        _print_pose(summary, opts["stage"])
    else:
        _print(summary)


def _print(summary: dict[str, Any]) -> None:
    click.echo(f"wrote {summary['output']}: {summary['n']} samples of feedforward voltage")
    if "open_loop" in summary:
        ol = summary["open_loop"]
        click.echo(
            f"  on stage {summary['stage']}: loop width {_pct(ol['width_before_pct'], 2)} -> "
            f"{_pct(ol['width_after_pct'], 2)} of span "
            f"(reduction {_pct(ol['loop_reduction_pct'], 1)}), "
            f"RMSE {ol['rmse']:.4g} um, max {ol['e_ma']:.4g} um"
        )


def _pct(value: float | None, digits: int) -> str:
    """A percentage for the terminal, or "n/a" (no loop: the reference has no reversal)."""
    return "n/a" if value is None else f"{value:.{digits}f} %"


def _print_pose(summary: dict[str, Any], stage: str | None) -> None:
    names = summary["actuators"]
    click.echo(
        f"wrote {summary['output']}: feedforward for {', '.join(names)} ({summary['n']} samples)"
    )
    if "pose_rmse" in summary:
        pr = summary["pose_rmse"]
        per = ", ".join(f"{n} {v:.4g} um" for n, v in summary["actuators_rmse_um"].items())
        click.echo(
            f"  open loop on {stage}: RMSE {per}; dz {pr['dz_um']:.4g} um, "
            f"theta_x {pr['theta_x_mrad']:.4g} mrad, theta_y {pr['theta_y_mrad']:.4g} mrad"
        )
