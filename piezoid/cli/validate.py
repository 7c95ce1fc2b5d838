"""``piezoid validate``: closed-loop simulation of models and controllers, HTML + JSON report."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from piezoid.cli.options import (
    NOISE_RMS,
    POSITIVE_UM,
    SAMPLE_PERIOD,
    check_outputs,
    echo_json,
    frf_options,
    json_option,
    note,
    output_option,
    seed_option,
)
from piezoid.cli.progress import progress_option
from piezoid.cli.record import recordable


@click.command("validate")
@click.option(
    "--plant",
    "plant_paths",
    required=True,
    multiple=True,
    type=click.Path(dir_okay=False),
    help="plant-model artifact (one per actuator with --pose).",
)
@click.option(
    "--pose",
    "pose_path",
    type=click.Path(dir_okay=False),
    help="Pose reference CSV (t, dz [um], theta_x, theta_y [mrad]) for a three-actuator stage.",
)
@click.option("--l-mm", type=float, default=89.0, show_default=True, help="Stage geometry l [mm].")
@click.option("--h-mm", type=float, default=77.0, show_default=True, help="Stage geometry h [mm].")
@click.option(
    "--controller",
    "controller_paths",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="controller artifact (repeatable).",
)
@click.option(
    "--hysteresis",
    "hysteresis_paths",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="hysteresis-model artifact(s): a forward model for the loop, an inverse for the "
    "feedforward "
    "(PI and MPI serve both).",
)
@click.option(
    "--stage",
    help="Close the loops on a virtual stage (stack-a, ttp, walking, FILE) instead of the models.",
)
@click.option(
    "--reference",
    "reference_path",
    type=click.Path(dir_okay=False),
    help="Extra reference CSV (um).",
)
@click.option(
    "--noise", type=NOISE_RMS, default=0.015, show_default=True, help="Sensor noise RMS [um]."
)
@seed_option("Sensor-noise seed.")
@click.option(
    "--feedback-ts",
    type=SAMPLE_PERIOD,
    help="Slower feedback period [s] of the multirate comparison (default 5 x the plant's Ts).",
)
@click.option(
    "--ptp",
    help="Point-to-point moves [um], comma-separated, shaped by fhan (type-1 plants; "
    "default 1,10,100,300).",
)
@click.option(
    "--settle-band",
    type=POSITIVE_UM,
    default=0.025,
    show_default=True,
    help="Settling band [um] of the point-to-point moves (default: 25 nm sensor resolution).",
)
@click.option(
    "--gains",
    help="Simulate these gains too (type-1 plants): kp [V/um], ki [V/(um s)], kf [V per um/s], "
    "ka [V per um/s^2], a [um/s^2], v_max [um/s], sensor_hz [Hz]; e.g. "
    "kp=0.046,ki=0.005,kf=4.95e-5,a=4e6.",
)
@frf_options("the controllers' margins")
@click.option(
    "--max-rmse", type=float, help="Acceptance: headline RMSE [um] at most this (exit 3 if not)."
)
@click.option("--max-error", type=float, help="Acceptance: headline max error [um] at most this.")
@output_option()
@json_option
@progress_option
@recordable("validate")
@click.pass_context
def validate_cmd(ctx: click.Context, **opts: Any) -> None:
    """Simulate the closed loops and write report.html (self-contained) and report.json.

    Compares feedforward only, each controller alone and each with the feedforward, on
    these references (names as in report.json), between 10 % and 45 % of the stroke:

    \b
      step           20 % -> 60 % of the range at 0.02 s, shaped by fhan (scored from
                     the step: RMSE, max error, overshoot, settling time)
      step_unshaped  the same step, raw (ringing for comparison)
      triangle_5hz   full range, 10 periods, scored over the last two (the headline)
      triangle_1hz   1.2 s, run for pid and backstepping, each with and without feedforward
      sine_1hz, sine_5hz, sine_10hz, sine_20hz   sines (the PI + ISMC paper)
      sine_15hz      run for feedforward only, pid + feedforward, smc, smc + feedforward
      multi          1 + 5 + 10 Hz multi-frequency profile, 1.2 s
      (--reference FILE adds one more, named after the file)

    A plant with an integrator (a walking stage) is run as identified, without
    hysteresis: feedback, feedback + velocity feedforward and + RC, on point-to-point
    moves shaped by fhan (--ptp, --settle-band) and on a 2.5 Hz, 50 um sine.

    Exit code 3 when an acceptance criterion fails or when any loop is unbounded (with
    or without criteria).
    """
    from piezoid.errors import OptionError

    if Path(opts["output"]).suffix.lower() not in (".html", ".htm"):
        raise OptionError(
            f"-o {opts['output']}: the report is HTML; name an .html file "
            "(the JSON report is written beside it)"
        )
    from piezoid.results import report_json_path

    out_json = report_json_path(opts["output"])
    stage_file = opts["stage"] if opts["stage"] and Path(opts["stage"]).is_file() else None
    check_outputs(
        opts["output"],
        out_json,
        overwrite=opts["overwrite"],
        inputs=[
            *opts["plant_paths"],
            *opts["controller_paths"],
            *opts["hysteresis_paths"],
            opts["pose_path"],
            opts["reference_path"],
            opts["frf_path"],
            stage_file,
        ],
    )
    from piezoid.api import validate

    criteria = {
        k: v
        for k, v in (("max_rmse", opts["max_rmse"]), ("max_error", opts["max_error"]))
        if v is not None
    }
    report = validate(
        list(opts["plant_paths"]),
        list(opts["controller_paths"]),
        hysteresis=list(opts["hysteresis_paths"]),
        stage=opts["stage"],
        reference=opts["reference_path"],
        noise_rms=opts["noise"],
        seed=opts["seed"],
        criteria=criteria,
        feedback_ts=opts["feedback_ts"],
        pose=opts["pose_path"],
        l_mm=opts["l_mm"],
        h_mm=opts["h_mm"],
        ptp=opts["ptp"],
        settle_band=opts["settle_band"],
        gains=opts["gains"],
        frf=opts["frf_path"],
        frf_carries=opts["frf_carries"],
    )
    report.save(opts["output"])
    s = report.summary
    if opts["as_json"]:
        echo_json({"report": opts["output"], "json": out_json, "summary": s})
    else:
        click.echo(f"wrote {opts['output']} and {out_json}")
        if s.get("headline"):
            click.echo(f"  {s['headline']}")
        for k, v in s["items"].items():
            click.echo(f"  {k}: {v:.4g}" if isinstance(v, float) else f"  {k}: {v}")
        for c in s["criteria"]:
            click.echo(f"  {c}")
        _margin_lines(report.doc.get("margins") or [])
    if not s["pass"]:
        from piezoid.errors import AcceptanceError

        note(ctx, "acceptance criteria failed")
        raise AcceptanceError(
            "acceptance criteria failed: " + "; ".join(c for c in s["criteria"] if "FAIL" in c)
        )


def _margin_lines(rows: list[dict[str, Any]]) -> None:
    """Each design's margins on the sampled model and on the measured FRF."""
    if not rows:
        return

    def fmt(v: Any, unit: str) -> str:
        # no crossover: the margin is unbounded
        return f"inf {unit}" if v is None else f"{v:.3g} {unit}"

    click.echo("  margins (sampled loop with the plant's delay: model | measured FRF):")
    for r in rows:
        m, d = r["model"], r["measured"] or {}
        meas = (
            f"GM {fmt(d.get('gain_margin_db'), 'dB')}, PM {fmt(d.get('phase_margin_deg'), 'deg')}, "
            f"Ms {fmt(d.get('sensitivity_peak_db'), 'dB')}, "
            f"{'stable' if d.get('stable') else 'UNSTABLE'}"
            if d
            else "no measured FRF"
        )
        click.echo(
            f"    {r['method']:<11} GM {fmt(m['gain_margin_db'], 'dB')}, "
            f"PM {fmt(m['phase_margin_deg'], 'deg')}, Ms {fmt(m['sensitivity_peak_db'], 'dB')} | "
            f"{meas}: {'meets' if r['pass'] else 'SHORT of'} the margins"
        )
        for n in d.get("notes", []):
            click.echo(f"      {n}")
