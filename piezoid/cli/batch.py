"""``piezoid batch``: the pipeline on many datasets, recorded in the calibration database."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import click

from piezoid.cli.options import echo_json, json_option, note
from piezoid.cli.pipeline import criteria_of, design_options
from piezoid.cli.record import db_url_option, refuse_inside_inputs


@click.command("batch")
@click.argument("dataset_dirs", nargs=-1, required=True, metavar="DATASET_DIR...")
@click.option(
    "-o",
    "--output",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Output folder: one sub-folder per dataset (named as the dataset's folder).",
)
@db_url_option(default_on=True)
@click.option(
    "--jobs",
    type=click.IntRange(min=1),
    default=None,
    help="Local worker processes (default 1).",
)
@click.option(
    "--scheduler",
    metavar="ADDRESS",
    help="Run on this Dask distributed scheduler (tcp://host:8786) instead of locally; the "
    "workers must see the dataset folders.",
)
@design_options
@click.option("--overwrite", is_flag=True, help="Replace the outputs of datasets run again.")
@json_option
@click.pass_context
def batch_cmd(ctx: click.Context, dataset_dirs: tuple[str, ...], **opts: Any) -> None:
    """Run the pipeline on every dataset and record each run in the database.

    A dataset already recorded with the same input files (by sha256) and the same
    options is skipped; one that fails is recorded with its error and the others go on.
    Exit 0 when every dataset passed, 3 when some failed their acceptance criteria, 1
    when some could not be run; the last line names them.
    """
    from piezoid.batch import dataset_files, options_hash, run_dask, run_local
    from piezoid.db.engine import default_db_path, open_db
    from piezoid.db.queries import completed_run
    from piezoid.db.record import file_sha256, inputs_hash
    from piezoid.errors import DataError, OutputExistsError

    if opts["scheduler"]:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise click.UsageError(
                "--scheduler needs dask[distributed]: pip install 'piezoid[fleet]'"
            ) from None
    if opts["scheduler"] and opts["jobs"]:
        raise click.UsageError(
            "--jobs sets local processes; with --scheduler the cluster's "
            "workers set the parallelism"
        )
    out = Path(opts["out_dir"])
    if out.exists() and not out.is_dir():
        raise click.UsageError(f"{out} exists and is not a directory")
    names: dict[str, str] = {}
    for d in dataset_dirs:
        if not Path(d).is_dir():
            raise DataError(f"{d}: not a dataset directory")
        name = Path(os.path.abspath(d)).name
        if name in names:
            raise click.UsageError(
                f"datasets {names[name]} and {d} would share the output folder {out / name}; "
                "rename one"
            )
        names[name] = d
    spec = default_db_path(out) if opts["db"] == "" else opts["db"]
    refuse_inside_inputs(spec, [Path(d) for d in dataset_dirs])
    controllers = opts["controllers"]
    criteria = criteria_of(opts)
    ohash = options_hash(controllers, criteria)
    out.mkdir(parents=True, exist_ok=True)
    engine = open_db(spec)
    try:
        todo, skipped = [], []
        hashes: dict[str, str] = {}
        for name, d in names.items():
            files = dataset_files(d)
            hashes[name] = inputs_hash([(p.name, file_sha256(p)) for p in files])
            run_id = completed_run(engine, hashes[name], ohash)
            if run_id is not None:
                skipped.append((name, run_id))
                continue
            target = out / name
            if target.exists() and any(target.iterdir()) and not opts["overwrite"]:
                raise OutputExistsError(
                    f"{target}: exists and is not recorded in {spec}; pass --overwrite to "
                    "replace it"
                )
            todo.append(name)
        for name, run_id in skipped:
            note(ctx, f"{name}: skipped, recorded as run {run_id} with the same inputs")
        paths = [os.path.abspath(names[n]) for n in todo]
        if opts["scheduler"]:
            outcomes = run_dask(paths, opts["scheduler"], controllers, criteria)
        else:
            outcomes = run_local(paths, opts["jobs"] or 1, controllers, criteria)
        results = {}
        try:
            for oc in outcomes:
                name = Path(oc.dataset).name
                results[name] = (oc, _store(engine, out / name, names[name], oc, ohash))
                note(
                    ctx,
                    f"{name}: {oc.status} ({oc.wall_s:.1f} s)"
                    + (f": {oc.error}" if oc.error else ""),
                )
        except OSError as exc:
            if not opts["scheduler"] or results:
                raise
            raise click.UsageError(f"--scheduler {opts['scheduler']}: {exc}") from None
        previous = _recorded_statuses(engine, [r for _, r in skipped])
    finally:
        engine.dispose()
    _report(ctx, opts, names, results, skipped, previous, spec)


def _store(engine: Any, target: Path, dataset: str, oc: Any, ohash: str) -> int:
    """Write a dataset's files into ``target`` and record its run; returns the run id."""
    from piezoid.artifacts import write_atomic
    from piezoid.batch import dataset_files
    from piezoid.db.record import describe_run, record_run
    from piezoid.publish import outside_set

    outputs = {}
    if oc.files:
        target.mkdir(parents=True, exist_ok=True)
        # each dataset's files come published as their own set (build record and manifest
        # last): written as they are, not re-published in one set of the whole batch
        with outside_set():
            for role, (fname, data) in oc.files.items():
                write_atomic(target / fname, data)
                outputs[role] = target / fname
    rec = describe_run(
        "pipeline",
        dataset_files(dataset),
        outputs,
        dataset=dataset,
        out_dir=str(target),
        status="error" if oc.error else None,
        error=oc.error,
        options_hash=ohash,
    )
    return record_run(engine, rec)


def _recorded_statuses(engine: Any, run_ids: list[int]) -> dict[int, tuple[str, str | None]]:
    from sqlalchemy import select

    from piezoid.db import schema as s

    if not run_ids:
        return {}
    r = s.runs.c
    with engine.connect() as conn:
        rows = conn.execute(select(r.id, r.status, r.error).where(r.id.in_(run_ids)))
        return {i: (st, err) for i, st, err in rows}


def _report(
    ctx: click.Context,
    opts: dict[str, Any],
    names: dict[str, str],
    results: dict[str, Any],
    skipped: list[tuple[str, int]],
    previous: dict[int, tuple[str, str | None]],
    spec: str,
) -> None:
    from piezoid.errors import AcceptanceError, ChannelsFailedError

    rows = []
    for name, (oc, run_id) in results.items():
        rmse = oc.summary.get("items", {}).get("its RMSE [um]")
        failed = [c for c in oc.summary.get("criteria", []) if "FAIL" in c]
        rows.append(
            {
                "dataset": name,
                "status": oc.status,
                "run": run_id,
                "wall_s": oc.wall_s,
                "rmse_um": rmse,
                "error": oc.error,
                "failed": failed,
            }
        )
    for name, run_id in skipped:
        st, err = previous.get(run_id, ("?", None))
        rows.append(
            {
                "dataset": name,
                "status": st,
                "run": run_id,
                "wall_s": 0.0,
                "rmse_um": None,
                "error": err,
                "failed": [],
                "skipped": True,
            }
        )
    order = {n: i for i, n in enumerate(names)}
    rows.sort(key=lambda r: order[r["dataset"]])
    errors = [r["dataset"] for r in rows if r["status"] == "error"]
    fails = [r["dataset"] for r in rows if r["status"] == "fail"]
    passed = [r["dataset"] for r in rows if r["status"] in ("pass", "ok")]

    def plural(n: int, word: str) -> str:
        return f"{n} {word}" + ("" if n == 1 else "s")

    summary = (
        f"batch: {plural(len(rows), 'dataset')}, {len(passed)} passed, {len(fails)} failed "
        "their criteria"
        + (f" ({', '.join(fails)})" if fails else "")
        + f", {plural(len(errors), 'error')}"
        + (f" ({', '.join(errors)})" if errors else "")
        + f", {len(skipped)} skipped (already recorded); database {spec}"
    )
    if opts["as_json"]:
        echo_json({"datasets": rows, "summary": summary})
    else:
        for r in rows:
            rmse = "-" if r["rmse_um"] is None else f"{r['rmse_um']:.4g} um"
            tail = " (skipped)" if r.get("skipped") else f" {r['wall_s']:6.1f} s"
            extra = f"  {r['error']}" if r["error"] else ""
            extra += ("  " + "; ".join(r["failed"])) if r["failed"] else ""
            click.echo(
                f"  {r['dataset']:<24} {r['status']:<6} run {r['run']:<5} "
                f"rmse {rmse:<12}{tail}{extra}"
            )
        click.echo(summary)
    if errors:
        # the datasets that ran are published and recorded; the others are named
        raise ChannelsFailedError(
            f"{len(errors)} of {len(rows)} datasets could not be run: " + ", ".join(errors)
        )
    if fails:
        raise AcceptanceError(
            f"{len(fails)} of {len(rows)} datasets failed their criteria: " + ", ".join(fails)
        )
