"""Exception types that the command-line interface turns into messages and exit codes.

Library code raises these with a one-line message that names the place (file, row,
column or parameter). The CLI prints the message without a traceback and exits with
``exit_code``; ``-v`` adds the traceback.
"""

from __future__ import annotations

__all__ = [
    "AcceptanceError",
    "ArtifactError",
    "ArtifactFieldError",
    "ChannelsFailedError",
    "DataError",
    "DatabaseError",
    "FitError",
    "NotRegularError",
    "OptionError",
    "OutputConflictError",
    "OutputExistsError",
    "ParameterError",
    "PiezoidError",
    "PoorFitError",
]


class PiezoidError(Exception):
    """Base class of every error piezoid reports to the user (exit code 1)."""

    exit_code: int = 1
    #: The command's outputs written before the error are still published (a run that
    #: produced its results and then reports a failed verdict, or failed channels).
    keeps_outputs: bool = False


class DataError(PiezoidError):
    """A log cannot be read or fails validation."""


class ArtifactError(PiezoidError):
    """An artifact cannot be written, or a file is not a valid artifact of the expected kind."""


class ArtifactFieldError(ArtifactError):
    """An artifact field is out of its range, or the JSON is one piezoid refuses (exit 2).

    Duplicate keys, integers of more than 30 digits, nesting deeper than 100 levels, a
    kind that is not a string, or a field value no design produces (``gains.N`` 1e300,
    ``q_order`` 1e9, ``tf.delay_s`` 1e6): like an option out of range, the input is
    refused before any work.
    """

    exit_code = 2


class ParameterError(PiezoidError, ValueError):
    """A parameter of a library function or a stage description is out of range."""


class FitError(PiezoidError):
    """A fit or a design failed to produce a usable result."""


class PoorFitError(FitError):
    """A fit ran but explains too little of the data to trust (``--accept-poor-fit`` keeps it)."""


class OutputExistsError(PiezoidError):
    """An output file exists and overwriting was not requested (or appeared during the run)."""


class OutputConflictError(PiezoidError):
    """Two outputs of one command are the same file, or an output is one of its inputs (exit 2)."""

    exit_code = 2


class OptionError(PiezoidError, ValueError):
    """An option value is out of range or inconsistent with another one (exit 2).

    Raised before any data are read, so a bad command line costs no computation.
    """

    exit_code = 2


class AcceptanceError(PiezoidError):
    """A validation ran and its acceptance criteria failed (exit code 3)."""

    exit_code = 3
    keeps_outputs = True


class ChannelsFailedError(PiezoidError):
    """Some channels failed and the others succeeded: their outputs are published."""

    keeps_outputs = True


class NotRegularError(PiezoidError):
    """An output names a device, a FIFO, a socket or a directory (exit 2)."""

    exit_code = 2


class DatabaseError(PiezoidError):
    """The calibration database cannot be opened, migrated, read or written."""
