"""``piezoid pipeline``: from a dataset directory to a validation report in one command."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from piezoid.cli.channels import jobs_option
from piezoid.cli.options import echo_json, json_option, note
from piezoid.cli.record import recordable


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
@json_option
@recordable("pipeline")
@click.pass_context
def pipeline_cmd(
    ctx: click.Context, dataset_dir: str, out_dir: str, overwrite: bool, **opts: Any
) -> None:
    """Fit hysteresis and plant, design the controllers, validate, and write the report.

    Prints the time each stage took and the path of report.html.
    """
    from piezoid.cli.outputs import plan_outputs
    from piezoid.errors import DataError
    from piezoid.pipeline import pipeline_outputs, read_dataset, run_pipeline

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise click.UsageError(f"{out} exists and is not a directory")
    if not Path(dataset_dir).is_dir():
        raise DataError(f"{dataset_dir}: not a dataset directory")
    dataset = read_dataset(dataset_dir)  # reads and checks every log, once
    inputs = [str(p) for p in Path(dataset_dir).iterdir() if p.is_file()]
    plan_outputs(
        {k: str(p) for k, p in pipeline_outputs(out, dataset.channels).items()},
        inputs=inputs,
        overwrite=overwrite,
        create_dirs=True,
    )
    out.mkdir(parents=True, exist_ok=True)  # only now that the inputs and outputs are checked
    res = run_pipeline(dataset_dir, out, stage=opts["stage"], jobs=opts["jobs"], dataset=dataset)
    for w in res.warnings:
        note(ctx, f"warning: {w}")
    if opts["as_json"]:
        echo_json({"outputs": res.outputs, "timings_s": dict(res.timings), "summary": res.summary})
        return
    click.echo(f"pipeline {dataset_dir} -> {out_dir}")
    for name, sec in res.timings:
        click.echo(f"  {name:<48} {sec:7.2f} s")
    click.echo(f"report: {res.outputs['report']}")
