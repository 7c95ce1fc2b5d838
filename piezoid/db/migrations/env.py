"""Alembic environment: migrate the connection :mod:`piezoid.db.engine` hands over.

piezoid runs the migrations itself when it opens a database (``config.attributes
["connection"]``); there is no alembic.ini and no offline (SQL script) mode.
"""

from __future__ import annotations

from alembic import context

connection = context.config.attributes["connection"]
context.configure(connection=connection, render_as_batch=True)
with context.begin_transaction():
    context.run_migrations()
