"""Opening the calibration database: URL resolution, SQLite settings, migrations.

A URL with ``://`` is any SQLAlchemy URL (``postgresql+psycopg://user@host/db``); anything
else is the path of an SQLite file. SQLite runs in WAL mode (readers do not block the
writer) with a busy timeout, and every write transaction starts with ``BEGIN IMMEDIATE``
so concurrent writers queue for the lock instead of failing half-way. On PostgreSQL the
migration takes an advisory lock, so two processes opening a new database at once
migrate it once.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from piezoid.errors import DatabaseError

__all__ = [
    "BUSY_TIMEOUT_S",
    "default_db_path",
    "is_url",
    "open_db",
    "sqlite_path",
    "write_transaction",
]

#: How long an SQLite writer waits for another writer's lock [s].
BUSY_TIMEOUT_S = 60.0
#: Advisory-lock key of the PostgreSQL migration (any constant shared by all piezoids).
_PG_LOCK = 7_426_830_281
#: Execution option that marks a write transaction (see :func:`write_transaction`).
_WRITE = "piezoid_write"
#: The environment variable naming the default database.
ENV_VAR = "PIEZOID_DB"
#: The default database file name in an output folder.
DEFAULT_NAME = "piezoid.db"


def is_url(spec: str) -> bool:
    """True for an SQLAlchemy URL (``scheme://...``), False for a file path."""
    return "://" in spec


def sqlite_path(spec: str) -> Path | None:
    """The file an SQLite database lives in (None for a server URL or ``:memory:``)."""
    if not is_url(spec):
        return Path(spec)
    if spec.startswith("sqlite"):
        rest = spec.split("://", 1)[1]
        path = rest[1:] if rest.startswith("/") else rest
        path = path.split("?", 1)[0]
        return Path(path) if path and path != ":memory:" else None
    return None


def default_db_path(out_dir: str | Path) -> str:
    """Where ``--db`` without a value records: ``$PIEZOID_DB``, else ``OUT/piezoid.db``."""
    env = os.environ.get(ENV_VAR)
    if env:
        return env
    return str(Path(out_dir) / DEFAULT_NAME)


def _url(spec: str) -> str:
    if is_url(spec):
        return spec
    return "sqlite:///" + os.path.abspath(spec)


def _sqlite_events(engine: Any) -> None:
    from sqlalchemy import event

    @event.listens_for(engine, "connect")
    def _connect(dbapi_conn: Any, _record: Any) -> None:
        dbapi_conn.isolation_level = None  # piezoid issues BEGIN itself (below)
        cur = dbapi_conn.cursor()
        cur.execute(f"PRAGMA busy_timeout = {int(BUSY_TIMEOUT_S * 1000)}")
        cur.execute("PRAGMA journal_mode = WAL")
        cur.execute("PRAGMA foreign_keys = ON")
        cur.close()

    @event.listens_for(engine, "begin")
    def _begin(conn: Any) -> None:
        # writers take the lock up front (and queue for it); readers never block in WAL
        write = conn.get_execution_options().get(_WRITE, False)
        conn.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")


@contextmanager
def write_transaction(engine: Any) -> Iterator[Any]:
    """A connection in one write transaction (committed at exit, rolled back on error).

    On SQLite it starts with ``BEGIN IMMEDIATE``: the writer waits for the write lock
    (up to :data:`BUSY_TIMEOUT_S`) before its first statement, so two writers never
    both start and then collide at the commit.
    """
    with engine.connect() as conn:
        conn.execution_options(**{_WRITE: True})
        with conn.begin():
            yield conn


def _alembic_config(connection: Any) -> Any:
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(Path(__file__).with_name("migrations")))
    cfg.attributes["connection"] = connection
    return cfg


def _current_revision(conn: Any) -> str | None:
    """The schema revision recorded in the database (None for a new one), without Alembic."""
    from sqlalchemy import inspect, text

    if not inspect(conn).has_table("alembic_version"):
        return None
    return conn.execute(text("SELECT version_num FROM alembic_version")).scalar()


def _migrate(engine: Any, where: str) -> None:
    """Bring the schema to :data:`~piezoid.db.schema.HEAD` (nothing when it is there).

    Alembic is imported only when there is something to migrate: a database at the
    newest revision opens in the time of one query.
    """
    from sqlalchemy import text

    from piezoid.db.schema import HEAD

    with engine.connect() as conn:  # the common case: already at head, read-only check
        if _current_revision(conn) == HEAD:
            return
    with write_transaction(engine) as conn:
        if engine.dialect.name == "postgresql":
            conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": _PG_LOCK})
        current = _current_revision(conn)
        if current == HEAD:
            return  # another process migrated it meanwhile
        from alembic import command
        from alembic.script import ScriptDirectory

        cfg = _alembic_config(conn)
        known = {s.revision for s in ScriptDirectory.from_config(cfg).walk_revisions()}
        if current is not None and current not in known:
            raise DatabaseError(
                f"{where}: schema revision {current} is newer than this piezoid knows "
                f"(newest {HEAD}); upgrade piezoid"
            )
        command.upgrade(cfg, "head")


def open_db(spec: str, *, create: bool = True) -> Any:
    """An SQLAlchemy engine on the database ``spec``, migrated to the newest schema.

    Parameters
    ----------
    spec : str
        SQLAlchemy URL, or the path of an SQLite file.
    create : bool
        Create a missing SQLite file (False: refuse, for the reading commands).

    Raises
    ------
    DatabaseError
        The extra is not installed, the file is missing (``create=False``), the server
        refuses the connection, or the schema is newer than this piezoid.
    """
    try:
        import sqlalchemy
    except ImportError:  # pragma: no cover - the extra is part of make test
        raise DatabaseError(
            "the calibration database needs the db extra: pip install 'piezoid[db]'"
        ) from None
    path = sqlite_path(spec)
    shown = str(path) if path is not None else _redact(spec)
    if path is not None:
        if not create and not path.is_file():
            raise DatabaseError(f"{path}: no such database")
        if not path.parent.is_dir():
            raise DatabaseError(f"{path}: directory {path.parent} does not exist")
    try:
        engine = sqlalchemy.create_engine(_url(spec), future=True)
    except (sqlalchemy.exc.ArgumentError, ImportError) as exc:
        raise DatabaseError(f"{shown}: not a usable database URL ({exc})") from None
    if engine.dialect.name == "sqlite":
        _sqlite_events(engine)
    try:
        _migrate(engine, shown)
    except sqlalchemy.exc.SQLAlchemyError as exc:
        engine.dispose()
        msg = str(exc.orig if getattr(exc, "orig", None) is not None else exc).splitlines()[0]
        raise DatabaseError(f"{shown}: cannot open the database ({msg})") from None
    except BaseException:
        engine.dispose()
        raise
    return engine


def _redact(url: str) -> str:
    """The URL without its password, for messages."""
    head, sep, rest = url.partition("://")
    if "@" in rest:
        cred, _, host = rest.rpartition("@")
        user = cred.split(":", 1)[0]
        return f"{head}{sep}{user}@{host}"
    return url
