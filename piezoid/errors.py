"""Exception types that the command-line interface turns into messages and exit codes.

Library code raises these with a one-line message that names the place (file, row,
column or parameter). The CLI prints the message without a traceback and exits with
``exit_code``; ``-v`` adds the traceback.
"""

from __future__ import annotations

__all__ = [
    "AcceptanceError",
    "ArtifactError",
    "DataError",
    "FitError",
    "OutputExistsError",
    "ParameterError",
    "PiezoidError",
]


class PiezoidError(Exception):
    """Base class of every error piezoid reports to the user (exit code 1)."""

    exit_code: int = 1


class DataError(PiezoidError):
    """A log cannot be read or fails validation."""


class ArtifactError(PiezoidError):
    """An artifact cannot be written, or a file is not a valid artifact of the expected kind."""


class ParameterError(PiezoidError, ValueError):
    """A parameter of a library function or a stage description is out of range."""


class FitError(PiezoidError):
    """A fit or a design failed to produce a usable result."""


class OutputExistsError(PiezoidError):
    """An output file exists and overwriting was not requested."""


class AcceptanceError(PiezoidError):
    """A validation ran and its acceptance criteria failed (exit code 3)."""

    exit_code = 3
