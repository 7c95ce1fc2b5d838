"""``piezoid pipeline``: from a dataset directory to a validation report in one command."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from piezoid.cli.channels import jobs_option
from piezoid.cli.options import echo_json, json_option, note
from piezoid.cli.progress import progress_option
from piezoid.cli.record import recordable


def _controllers(ctx: click.Context, param: Any, value: str | None) -> tuple[str, ...] | None:
    from piezoid.registry import DESIGN_METHODS

    if value is None:
        return None
    names = tuple(v.strip() for v in value.split(",") if v.strip())
    bad = [n for n in names if n not in DESIGN_METHODS]
    if bad or not names:
        raise click.BadParameter(
            f"unknown method {bad[0] if bad else value!r}; methods are {', '.join(DESIGN_METHODS)}",
            param_hint="--controllers",
        )
    return names


def design_options(f: Any) -> Any:
    """``--controllers`` and the acceptance limits, shared by ``pipeline`` and ``batch``."""
    opts = [
        click.option(
            "--controllers",
            callback=_controllers,
            help="Design only these methods, comma-separated (default every one).",
        ),
        click.option(
            "--max-rmse", type=float, help="Acceptance: RMSE [um] of the best loop at most this."
        ),
        click.option(
            "--max-error",
            type=float,
            help="Acceptance: max error [um] of the best loop at most this.",
        ),
    ]
    for opt in reversed(opts):
        f = opt(f)
    return f


def criteria_of(opts: dict[str, Any]) -> dict[str, float]:
    """The acceptance criteria the design options give (``max_rmse``, ``max_error``)."""
    return {k: float(opts[k]) for k in ("max_rmse", "max_error") if opts.get(k) is not None}


@click.command("pipeline")
@click.argument("dataset_dir", metavar="DATASET_DIR", type=click.Path(file_okay=False))
@click.option(
    "-o",
    "--output",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Output directory.",
)
@click.option("--overwrite", is_flag=True, help="Replace existing outputs in the directory.")
@click.option(
    "--stage",
    help="Validate on this virtual stage (default: the dataset's own stage for datasets/stack-a).",
)
@jobs_option
@design_options
@json_option
@progress_option
@recordable("pipeline")
@click.pass_context
def pipeline_cmd(
    ctx: click.Context, dataset_dir: str, out_dir: str, overwrite: bool, **opts: Any
) -> None:
    """Fit hysteresis and plant, design the controllers, validate, and write the report.

    DATASET_DIR holds the logs (CSV as `piezoid simulate` or `piezoid convert` writes
    them, t_s, u_*, y_*):

    \b
      ident_multirate.csv (else ident_two_tone.csv)  hysteresis identification
      stepped_sine.csv (else noise.csv)              plant identification
      sine_*hz.csv, minor_loops.csv, steps.csv       held-out logs (optional)

    or a plan.json (from `piezoid excitation --plan identification`) that names the
    recorded logs by role, whatever their file names. A folder of three-actuator logs
    (u_PEA1..3) runs per actuator and validates the pose.

    Writes into OUT_DIR: hysteresis.json, hysteresis.inverse.json, plant.json,
    controller.<method>.json, report.html (open it in a browser) and report.json.
    Prints the time each stage took and the path of report.html. Exit code 3 when the
    report fails (no controller could be designed, a loop is unbounded or does not track, or
    a --max-rmse / --max-error criterion fails).
    """
    from piezoid.cli.outputs import plan_outputs
    from piezoid.errors import DataError
    from piezoid.pipeline import pipeline_outputs, read_dataset, run_pipeline

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise click.UsageError(f"{out} exists and is not a directory")
    if not Path(dataset_dir).is_dir():
        raise DataError(f"{dataset_dir}: not a dataset directory")
    controllers = opts["controllers"]
    dataset = read_dataset(dataset_dir)  # reads and checks every log, once
    inputs = [str(p) for p in Path(dataset_dir).iterdir() if p.is_file()]
    plan_outputs(
        {k: str(p) for k, p in pipeline_outputs(out, dataset.channels, controllers).items()},
        inputs=inputs,
        overwrite=overwrite,
        create_dirs=True,
    )
    out.mkdir(parents=True, exist_ok=True)  # only now that the inputs and outputs are checked
    criteria = criteria_of(opts)
    res = run_pipeline(
        dataset_dir,
        out,
        stage=opts["stage"],
        jobs=opts["jobs"],
        dataset=dataset,
        controllers=controllers,
        criteria=criteria,
    )
    for w in res.warnings:
        note(ctx, f"warning: {w}")
    if opts["as_json"]:
        echo_json({"outputs": res.outputs, "timings_s": dict(res.timings), "summary": res.summary})
    else:
        click.echo(f"pipeline {dataset_dir} -> {out_dir}")
        for name, sec in res.timings:
            click.echo(f"  {name:<48} {sec:7.2f} s")
        click.echo(f"report: {res.outputs['report']}")
    if not res.summary.get("pass", False):
        from piezoid.errors import AcceptanceError

        failed = [c for c in res.summary.get("criteria", []) if "FAIL" in c]
        raise AcceptanceError(
            f"the report fails ({res.outputs['report']}): " + ("; ".join(failed) or "pass: false")
        )
