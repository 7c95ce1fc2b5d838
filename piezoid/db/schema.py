"""Tables of the calibration database (SQLAlchemy Core).

``runs`` holds one row per recorded command run; ``inputs`` the files it read (name,
sha256, size); ``artifacts`` every file it wrote, byte for byte; ``figures`` the
headline figures of those artifacts in long form (one row per figure, queryable by
name), with the bootstrap interval where the artifact carries one.

The schema is versioned by the Alembic scripts in ``piezoid/db/migrations/versions``;
:data:`HEAD` is the newest revision. A change to these tables needs a new migration.
"""

from __future__ import annotations

from sqlalchemy import (
    Column,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Table,
    Text,
)

__all__ = ["HEAD", "artifacts", "figures", "inputs", "metadata", "runs"]

#: Newest schema revision (the last Alembic script's ``revision``).
HEAD = "0001"

metadata = MetaData()

runs = Table(
    "runs",
    metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    Column("stage", String(200), nullable=False),
    Column("command", String(40), nullable=False),
    Column("dataset", Text, nullable=False, default=""),
    # the time of the data (UTC, naive), and where it came from: "header" or "mtime"
    Column("data_time", DateTime, nullable=False),
    Column("data_time_source", String(20), nullable=False),
    Column("recorded_at", DateTime, nullable=False),
    Column("piezoid_version", String(40), nullable=False),
    # sha256 over the input files' names and hashes (what batch skips by)
    Column("input_hash", String(64), nullable=False),
    # sha256 of the options that shape the result (batch: controllers, criteria)
    Column("options_hash", String(64), nullable=False, default=""),
    # "pass", "fail" (acceptance criteria), "ok" (no criteria apply) or "error"
    Column("status", String(10), nullable=False),
    Column("error", Text),
    Column("out_dir", Text, nullable=False, default=""),
    Column("host", String(200), nullable=False, default=""),
)
Index("ix_runs_stage_time", runs.c.stage, runs.c.data_time)
Index("ix_runs_input_hash", runs.c.input_hash)

inputs = Table(
    "inputs",
    metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    Column("run_id", Integer, ForeignKey("runs.id", ondelete="CASCADE"), nullable=False),
    Column("name", Text, nullable=False),
    Column("sha256", String(64), nullable=False),
    Column("size_bytes", Integer, nullable=False),
)
Index("ix_inputs_run", inputs.c.run_id)
Index("ix_inputs_sha256", inputs.c.sha256)

artifacts = Table(
    "artifacts",
    metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    Column("run_id", Integer, ForeignKey("runs.id", ondelete="CASCADE"), nullable=False),
    Column("name", Text, nullable=False),
    Column("role", String(80), nullable=False),
    # the artifact kind (hysteresis-model, plant-model, controller, report) or "file"
    Column("kind", String(40), nullable=False),
    Column("sha256", String(64), nullable=False),
    Column("size_bytes", Integer, nullable=False),
    Column("content", LargeBinary, nullable=False),
)
Index("ix_artifacts_run", artifacts.c.run_id)
Index("ix_artifacts_sha256", artifacts.c.sha256)

figures = Table(
    "figures",
    metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    Column("run_id", Integer, ForeignKey("runs.id", ondelete="CASCADE"), nullable=False),
    Column("name", String(200), nullable=False),
    Column("value", Float),
    Column("unit", String(20), nullable=False, default=""),
    Column("lo", Float),
    Column("hi", Float),
    # coverage of [lo, hi] (0.9: 5th to 95th percentile of the bootstrap)
    Column("level", Float),
)
Index("ix_figures_run", figures.c.run_id)
Index("ix_figures_name", figures.c.name)
