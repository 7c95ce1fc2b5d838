"""Logs: reading, validating and holding sampled actuator data.

A log is a table sampled at a constant period: time ``t`` [s], drive voltage ``u`` [V]
and displacement ``y`` [µm], optionally with several channels (``u_PEA1``, ``y_PEA1``,
...) and a ``frequency_hz`` column that marks stepped-sine segments.

Column names are matched after removing a unit suffix (``t_s``, ``voltage_V``,
``y [um]``, ``disp (µm)``) and, for multi-channel logs, a channel suffix
(``y_PEA2`` is channel ``PEA2`` of the output). Rows in messages are data rows counted
from 1, the header and comment lines not counted.

The package has three parts: :mod:`piezoid.data.log` (the ``Log``, ``Reference`` and
``Pose`` types), :mod:`piezoid.data.columns` (roles, channels and units from column
names) and :mod:`piezoid.data.csvio` (the CSV readers and writers).
"""

from __future__ import annotations

from piezoid.data.columns import canonical_columns, detect_columns
from piezoid.data.csvio import (
    numeric_column,
    read_log,
    read_pose,
    read_reference,
    read_table,
    summarize_log,
    write_log,
)
from piezoid.data.log import JITTER_LIMIT, REFERENCE_NAMES, ROLE_NAMES, Log, Pose, Reference

__all__ = [
    "JITTER_LIMIT",
    "REFERENCE_NAMES",
    "ROLE_NAMES",
    "Log",
    "Pose",
    "Reference",
    "canonical_columns",
    "detect_columns",
    "numeric_column",
    "read_log",
    "read_pose",
    "read_reference",
    "read_table",
    "summarize_log",
    "write_log",
]
