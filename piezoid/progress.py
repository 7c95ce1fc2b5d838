"""Progress of long work, as a callback the numeric code calls (no click, no printing).

The command line installs a reporter for the duration of a command (:func:`reporting`);
library code marks its stages with :func:`stage` (a named step of unknown length) and
:func:`advance` (step ``done`` of ``total``). Without a reporter both cost one context
variable lookup and do nothing, so library users see no output.

>>> seen = []
>>> with reporting(lambda name, done, total: seen.append((name, done, total))):
...     stage("plant")
...     advance("controllers", 1, 2)
>>> seen
[('plant', None, None), ('controllers', 1, 2)]
"""

from __future__ import annotations

import contextvars
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["ProgressCallback", "advance", "reporting", "stage"]

#: ``callback(stage, done, total)``: a stage name, and for a counted stage the steps done
#: so far and the total (both None for a stage of unknown length).
ProgressCallback = Callable[[str, "int | None", "int | None"], None]

_CURRENT: contextvars.ContextVar[ProgressCallback | None] = contextvars.ContextVar(
    "piezoid_progress", default=None
)


@contextmanager
def reporting(callback: ProgressCallback | None) -> Iterator[None]:
    """Send the progress of the work inside the ``with`` block to ``callback`` (None: off)."""
    token = _CURRENT.set(callback)
    try:
        yield
    finally:
        _CURRENT.reset(token)


def stage(name: str) -> None:
    """A stage of unknown length starts (e.g. ``"plant: fit"``)."""
    cb = _CURRENT.get()
    if cb is not None:
        cb(name, None, None)


def advance(name: str, done: int, total: int) -> None:
    """``done`` of ``total`` steps of stage ``name`` are finished (0 <= done <= total)."""
    cb = _CURRENT.get()
    if cb is not None:
        cb(name, done, total)
