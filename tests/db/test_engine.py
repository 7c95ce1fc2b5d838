"""Opening the database: migrations, schema version, SQLite settings."""

from __future__ import annotations

import pytest
import sqlalchemy as sa
from dbkit import db_url_fixture  # noqa: F401 (the db_url fixture)

from piezoid.db.engine import open_db, sqlite_path
from piezoid.db.schema import HEAD, metadata
from piezoid.errors import DatabaseError


def test_open_migrates_to_head_and_reopen_is_a_no_op(db_url):
    engine = open_db(db_url)
    with engine.connect() as conn:
        rev = conn.execute(sa.text("SELECT version_num FROM alembic_version")).scalar_one()
        tables = set(sa.inspect(conn).get_table_names())
    engine.dispose()
    assert rev == HEAD
    assert {"runs", "inputs", "artifacts", "figures"} <= tables
    open_db(db_url).dispose()  # already at head: no second migration, no error


def test_migration_scripts_match_the_tables(db_url):
    """schema.py and the Alembic scripts describe one schema (autogenerate finds nothing)."""
    from alembic.autogenerate import compare_metadata
    from alembic.runtime.migration import MigrationContext

    engine = open_db(db_url)
    with engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), metadata)
    engine.dispose()
    assert diff == []


def test_newer_schema_is_refused(db_url):
    engine = open_db(db_url)
    with engine.begin() as conn:
        conn.execute(sa.text("UPDATE alembic_version SET version_num = '9999'"))
    engine.dispose()
    with pytest.raises(DatabaseError, match="schema revision 9999 is newer"):
        open_db(db_url)


def test_sqlite_runs_in_wal_mode(tmp_path):
    engine = open_db(str(tmp_path / "w.db"))
    with engine.connect() as conn:
        mode = conn.exec_driver_sql("PRAGMA journal_mode").scalar_one()
        timeout = conn.exec_driver_sql("PRAGMA busy_timeout").scalar_one()
    engine.dispose()
    assert mode == "wal"
    assert timeout >= 10_000


def test_missing_file_refused_when_reading(tmp_path):
    with pytest.raises(DatabaseError, match="no such database"):
        open_db(str(tmp_path / "none.db"), create=False)
    assert not (tmp_path / "none.db").exists()


def test_bad_url_is_one_line_error(tmp_path):
    with pytest.raises(DatabaseError, match="not a usable database URL"):
        open_db("nosuchdialect://x/y")


@pytest.mark.parametrize(
    ("spec", "path"),
    [
        ("calib.db", "calib.db"),
        ("sqlite:///rel/c.db", "rel/c.db"),
        ("sqlite:////abs/c.db", "/abs/c.db"),
        ("sqlite://", None),
        ("postgresql+psycopg://u@h/db", None),
    ],
)
def test_sqlite_path(spec, path):
    got = sqlite_path(spec)
    assert (None if got is None else str(got)) == path
