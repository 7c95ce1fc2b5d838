"""Alembic migration scripts of the calibration database (run by :mod:`piezoid.db.engine`)."""
