"""``--db``: record a command's run in the calibration database (:mod:`piezoid.db`).

A command decorated with :func:`recordable` gains ``--db [URL]`` and ``--stage-name``.
Without ``--db`` nothing changes. With it, the command's output plan
(:func:`piezoid.cli.outputs.plan_outputs`) tells the recorder what the run reads and
writes; the location is checked there, before any work (an SQLite file inside an
input folder is refused, exit 2), and the run is recorded in one transaction after the
outputs are written - also when a validation fails its criteria (exit 3). An input
folder is one holding a data input (a log, a reference); JSON artifacts are piezoid's
own outputs, so a design may record beside the plant it read.

``--db`` without a value records in ``$PIEZOID_DB``, else in ``piezoid.db`` in the
output folder.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import click

__all__ = ["db_url_option", "recordable", "refuse_inside_inputs"]


def db_url_option(default_on: bool = False) -> Any:
    """The ``--db`` option (``flag_value=""``: the default location)."""
    return click.option(
        "--db",
        "db",
        is_flag=False,
        flag_value="",
        default="" if default_on else None,
        metavar="URL",
        help="Record the run in this database: an SQLAlchemy URL (postgresql+psycopg://...) "
        "or an SQLite file; without a value $PIEZOID_DB, else piezoid.db in the output folder"
        + (" (the default)." if default_on else "."),
    )


def refuse_inside_inputs(spec: str, input_dirs: list[Path]) -> None:
    """Refuse an SQLite database inside an input folder (exit 2): inputs stay untouched."""
    from piezoid.db.engine import sqlite_path

    path = sqlite_path(spec)
    if path is None:
        return
    real = Path(os.path.realpath(path))
    for d in input_dirs:
        rd = Path(os.path.realpath(d))
        if real == rd or rd in real.parents:
            raise click.UsageError(
                f"--db {path}: inside the input folder {d}; record elsewhere "
                "(--db PATH or PIEZOID_DB)"
            )


class _Recorder:
    """Collects a command's plan and records the run when it is done."""

    def __init__(self, command: str, db: str, stage_name: str | None) -> None:
        self.command, self.db, self.stage_name = command, db, stage_name
        self.outputs: dict[str, str] = {}
        self.inputs: list[str] = []
        self.spec: str | None = None

    def on_plan(self, planned: list[tuple[str, str]], inputs: list[str]) -> None:
        from piezoid.db.engine import default_db_path

        for label, path in planned:
            self.outputs.setdefault(label, path)
        self.inputs += [p for p in inputs if p not in self.inputs]
        if self.spec is None:
            first = Path(planned[0][1]) if planned else Path("x")
            self.spec = self.db or default_db_path(first.parent if str(first.parent) else ".")
        # the folders of the data (logs, references); artifacts are piezoid's own outputs
        dirs = sorted(
            {Path(p).parent for p in self.inputs if Path(p).is_file() and not p.endswith(".json")}
        )
        refuse_inside_inputs(self.spec, dirs)

    def finish(self, ctx: click.Context) -> None:
        from piezoid.db.engine import open_db
        from piezoid.db.queries import lineage
        from piezoid.db.record import describe_run, file_sha256, record_run
        from piezoid.errors import DatabaseError

        if self.spec is None:
            return  # the command planned nothing (e.g. --describe)
        engine = open_db(self.spec)
        try:
            shas = [
                file_sha256(p) for p in self.inputs if p.endswith(".json") and Path(p).is_file()
            ]
            dataset = ""
            if self.command == "pipeline" and self.inputs:
                dataset = str(Path(self.inputs[0]).parent)
            out_dir = str(Path(next(iter(self.outputs.values()))).parent) if self.outputs else ""
            rec = describe_run(
                self.command,
                self.inputs,
                self.outputs,
                stage=self.stage_name,
                dataset=dataset,
                out_dir=out_dir,
                lineage=lineage(engine, shas),
            )
            try:
                run_id = record_run(engine, rec)
            except Exception as exc:  # the outputs are written; say so
                raise DatabaseError(
                    f"{self.spec}: the outputs are written but recording failed ({exc})"
                ) from None
        finally:
            engine.dispose()
        if (ctx.find_root().obj or {}).get("verbose", 0) >= 0:
            click.echo(
                f"recorded run {run_id} of stage {rec.stage} in {self.spec} "
                f"(data of {rec.data_time:%Y-%m-%d %H:%M}, from {rec.data_time_source})",
                err=True,
            )


def recordable(command: str) -> Any:
    """Give a command ``--db`` and ``--stage-name`` (place it just above pass_context)."""

    def deco(f: Any) -> Any:
        @functools.wraps(f)
        def wrapper(*args: Any, db: str | None = None, stage_name: str | None = None, **kw: Any):
            if db is None:
                if stage_name is not None:
                    raise click.UsageError("--stage-name applies with --db only")
                return f(*args, **kw)
            from piezoid.cli.outputs import PLAN_LISTENER
            from piezoid.errors import AcceptanceError
            from piezoid.publish import active_set

            rec = _Recorder(command, db, stage_name)
            token = PLAN_LISTENER.set(rec.on_plan)
            ctx = click.get_current_context()
            pub = active_set()

            def finish() -> None:
                # record the files as published: inside a command's output set they are
                # staged until the set is committed (piezoid.publish), so wait for it
                if pub is None:
                    rec.finish(ctx)
                else:
                    pub.after_publish.append(lambda: rec.finish(ctx))

            try:
                try:
                    result = f(*args, **kw)
                except AcceptanceError:
                    finish()
                    raise
                finish()
                return result
            finally:
                PLAN_LISTENER.reset(token)

        wrapper = click.option(
            "--stage-name",
            help="The stage's name in the database (default: the log header's '# stage NAME', "
            "the dataset folder, or the input's name).",
        )(wrapper)
        return db_url_option()(wrapper)

    return deco
