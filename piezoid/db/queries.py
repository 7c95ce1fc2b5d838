"""Reading the calibration database: a stage's history, the fleet, stored artifacts.

Each function takes an engine from :func:`piezoid.db.engine.open_db` and returns plain
dataclasses (no SQLAlchemy rows), so the CLI and the drift analysis never see SQL.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field
from typing import Any

from piezoid.db.figures import Figure
from piezoid.errors import DatabaseError

__all__ = [
    "RunSummary",
    "StoredArtifact",
    "completed_run",
    "fleet_runs",
    "get_artifact",
    "lineage",
    "newest_artifacts",
    "run_artifacts",
    "stage_history",
    "stages",
]


@dataclass
class RunSummary:
    """One run with its figures (name -> :class:`~piezoid.db.figures.Figure`)."""

    id: int
    stage: str
    command: str
    dataset: str
    data_time: dt.datetime
    data_time_source: str
    status: str
    error: str | None
    piezoid_version: str
    figures: dict[str, Figure] = field(default_factory=dict)


@dataclass(frozen=True)
class StoredArtifact:
    """An artifact as recorded: its id, run, name, role, kind and bytes."""

    id: int
    run_id: int
    name: str
    role: str
    kind: str
    content: bytes
    data_time: dt.datetime
    stage: str


def _summaries(conn: Any, run_rows: list[Any]) -> list[RunSummary]:

    out = {
        r.id: RunSummary(
            r.id,
            r.stage,
            r.command,
            r.dataset,
            r.data_time,
            r.data_time_source,
            r.status,
            r.error,
            r.piezoid_version,
        )
        for r in run_rows
    }
    if not out:
        return []
    figs = {rid: run.figures for rid, run in out.items()}
    make = tuple.__new__  # Figure._make without its checks: ~10⁵ rows
    for row in _figure_rows(conn, list(out)):
        figs[row[0]][row[1]] = make(Figure, row[1:])
    return list(out.values())


def _figure_rows(conn: Any, ids: list[int]) -> list[tuple]:
    """(run_id, name, value, unit, lo, hi, level) of the runs ``ids``, by the DBAPI cursor.

    A thousand runs hold ~10⁵ figures; plain DBAPI tuples read them several times faster
    than SQLAlchemy rows (``piezoid history`` on 1000 runs must print within 1 s).
    """
    style = conn.dialect.paramstyle
    mark = "?" if style == "qmark" else "%s" if style in ("format", "pyformat") else None
    cols = "run_id, name, value, unit, lo, hi, level"
    rows: list[tuple] = []
    if mark is None:  # another driver: the portable way
        from sqlalchemy import select

        from piezoid.db import schema as s

        f = s.figures.c
        q = select(f.run_id, f.name, f.value, f.unit, f.lo, f.hi, f.level)
        for i in range(0, len(ids), 900):
            rows += [tuple(r) for r in conn.execute(q.where(f.run_id.in_(ids[i : i + 900])))]
        return rows
    cur = conn.connection.driver_connection.cursor()
    try:
        # chunks keep the IN list below every backend's parameter limit
        for i in range(0, len(ids), 900):
            chunk = ids[i : i + 900]
            marks = ", ".join([mark] * len(chunk))
            cur.execute(f"SELECT {cols} FROM figures WHERE run_id IN ({marks})", chunk)
            rows += cur.fetchall()
    finally:
        cur.close()
    return rows


def stages(engine: Any) -> list[str]:
    """Every stage name in the database, sorted."""
    from sqlalchemy import select

    from piezoid.db import schema as s

    with engine.connect() as conn:
        return sorted(r[0] for r in conn.execute(select(s.runs.c.stage).distinct()))


def stage_history(engine: Any, stage: str, command: str | None = None) -> list[RunSummary]:
    """Every run of a stage (optionally of one command), oldest data first.

    Raises
    ------
    DatabaseError
        The stage has no run, naming the stages there are.
    """
    from sqlalchemy import select

    from piezoid.db import schema as s

    r = s.runs.c
    q = select(s.runs).where(r.stage == stage)
    if command:
        q = q.where(r.command == command)
    q = q.order_by(r.data_time, r.id)
    with engine.connect() as conn:
        rows = list(conn.execute(q))
        if not rows:
            known = sorted(x[0] for x in conn.execute(select(r.stage).distinct()))
            shown = ", ".join(known[:10]) + (" ..." if len(known) > 10 else "")
            raise DatabaseError(
                f"no run of stage {stage!r} in the database (stages: {shown or 'none'})"
            )
        return _summaries(conn, rows)


def fleet_runs(engine: Any, command: str = "pipeline") -> list[RunSummary]:
    """The newest run of ``command`` of every stage (newest data; errors included)."""
    from sqlalchemy import func, select

    from piezoid.db import schema as s

    r = s.runs.c
    newest = (
        select(r.stage, func.max(r.data_time).label("t"))
        .where(r.command == command)
        .group_by(r.stage)
        .subquery()
    )
    q = (
        select(s.runs)
        .join(newest, (r.stage == newest.c.stage) & (r.data_time == newest.c.t))
        .where(r.command == command)
        .order_by(r.stage, r.id)
    )
    with engine.connect() as conn:
        rows = {}
        for row in conn.execute(q):
            rows[row.stage] = row  # the last recorded of equal data times
        return _summaries(conn, list(rows.values()))


def get_artifact(engine: Any, artifact_id: int) -> StoredArtifact:
    """One stored artifact by id.

    Raises
    ------
    DatabaseError
        No artifact has that id.
    """
    from sqlalchemy import select

    from piezoid.db import schema as s

    a, r = s.artifacts.c, s.runs.c
    q = (
        select(a.id, a.run_id, a.name, a.role, a.kind, a.content, r.data_time, r.stage)
        .join(s.runs, a.run_id == r.id)
        .where(a.id == artifact_id)
    )
    with engine.connect() as conn:
        row = conn.execute(q).first()
    if row is None:
        raise DatabaseError(f"no artifact with id {artifact_id} in the database")
    return StoredArtifact(*row)


def run_artifacts(engine: Any, run_id: int) -> list[StoredArtifact]:
    """Every artifact of one run (with its bytes), in the order recorded."""
    from sqlalchemy import select

    from piezoid.db import schema as s

    a, r = s.artifacts.c, s.runs.c
    q = (
        select(a.id, a.run_id, a.name, a.role, a.kind, a.content, r.data_time, r.stage)
        .join(s.runs, a.run_id == r.id)
        .where(a.run_id == run_id)
        .order_by(a.id)
    )
    with engine.connect() as conn:
        return [StoredArtifact(*row) for row in conn.execute(q)]


def newest_artifacts(engine: Any, stage: str, kind: str) -> list[StoredArtifact]:
    """The artifacts of ``kind`` of a stage's runs, newest data first (errored runs left out)."""
    from sqlalchemy import select

    from piezoid.db import schema as s

    a, r = s.artifacts.c, s.runs.c
    q = (
        select(a.id, a.run_id, a.name, a.role, a.kind, a.content, r.data_time, r.stage)
        .join(s.runs, a.run_id == r.id)
        .where((r.stage == stage) & (a.kind == kind) & (r.status != "error"))
        .order_by(r.data_time.desc(), r.id.desc(), a.id)
    )
    with engine.connect() as conn:
        return [StoredArtifact(*row) for row in conn.execute(q)]


def completed_run(engine: Any, input_hash: str, options_hash: str) -> int | None:
    """Id of a run without error on exactly these inputs and options (None if none)."""
    from sqlalchemy import select

    from piezoid.db import schema as s

    r = s.runs.c
    q = (
        select(r.id)
        .where(
            (r.input_hash == input_hash) & (r.options_hash == options_hash) & (r.status != "error")
        )
        .order_by(r.id.desc())
    )
    with engine.connect() as conn:
        row = conn.execute(q).first()
    return None if row is None else int(row[0])


def lineage(engine: Any, sha256s: list[str]) -> dict[str, tuple[dt.datetime, str]]:
    """For each artifact hash written by a recorded run: (that run's data time, stage)."""
    from sqlalchemy import select

    from piezoid.db import schema as s

    if not sha256s:
        return {}
    a, r = s.artifacts.c, s.runs.c
    q = (
        select(a.sha256, r.data_time, r.stage)
        .join(s.runs, a.run_id == r.id)
        .where(a.sha256.in_(sha256s))
        .order_by(r.id)
    )
    with engine.connect() as conn:
        return {sha: (t, st) for sha, t, st in conn.execute(q)}
