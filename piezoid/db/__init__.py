"""The calibration database: every recorded run of a stage, its artifacts and figures.

Layout (see ``docs/fleet.md``):

- :mod:`piezoid.db.schema` - the tables (SQLAlchemy Core) and the schema version;
- :mod:`piezoid.db.engine` - opening a database by URL (SQLite file or any SQLAlchemy
  URL), migrating it to the newest schema with the Alembic scripts shipped in
  ``piezoid/db/migrations``, SQLite in WAL mode with a busy timeout;
- :mod:`piezoid.db.figures` - the headline figures of an artifact (pure, no database);
- :mod:`piezoid.db.record` - one run written in one transaction;
- :mod:`piezoid.db.queries` - history of a stage, the fleet, artifacts by id;
- :mod:`piezoid.db.drift` - what changed between runs, fleet statistics (pure).

Importing this package loads nothing heavy; SQLAlchemy and Alembic load with the
modules that need them (``pip install piezoid[db]``).
"""

from __future__ import annotations

__all__: list[str] = []
