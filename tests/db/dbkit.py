"""Databases and recorded runs for the calibration-database tests (imported by them)."""

from __future__ import annotations

import datetime as dt
import os

import pytest

pytest.importorskip("sqlalchemy")  # the db extra; make test installs it

from piezoid.db.figures import Figure
from piezoid.db.record import RunRecord, StoredFile

#: The PostgreSQL server .ci/run starts (a real one); the PostgreSQL tests skip without it.
PG_URL = os.environ.get("PIEZOID_TEST_PG_URL")


def make_record(
    stage: str,
    when: dt.datetime,
    figures: list[Figure],
    *,
    command: str = "pipeline",
    status: str = "pass",
    files: dict[str, bytes] | None = None,
    input_sha: str | None = None,
) -> RunRecord:
    """A run record with given figures and artifact bytes (no pipeline behind it)."""
    import hashlib

    outs = [
        StoredFile(name, "file", "file", hashlib.sha256(b).hexdigest(), len(b), b)
        for name, b in (files or {}).items()
    ]
    sha = input_sha or hashlib.sha256(f"{stage}{when}".encode()).hexdigest()
    return RunRecord(
        stage=stage,
        command=command,
        data_time=when,
        data_time_source="header",
        inputs=[StoredFile("log.csv", "input", "file", sha, 10)],
        outputs=outs,
        figures=figures,
        status=status,
    )


@pytest.fixture(name="db_url", params=["sqlite", "postgresql"])
def db_url_fixture(request, tmp_path):
    """An empty database: an SQLite file, and the test PostgreSQL server when there is one."""
    if request.param == "sqlite":
        yield str(tmp_path / "calib.db")
        return
    if not PG_URL:
        pytest.skip("PIEZOID_TEST_PG_URL not set (.ci/run starts a PostgreSQL server)")
    import uuid

    import sqlalchemy as sa

    name = "piezoid_test_" + uuid.uuid4().hex[:12]
    admin = sa.create_engine(PG_URL, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(sa.text(f"CREATE DATABASE {name}"))
    url = sa.engine.make_url(PG_URL).set(database=name).render_as_string(hide_password=False)
    try:
        yield url
    finally:
        with admin.connect() as conn:
            conn.execute(sa.text(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)"))
        admin.dispose()
