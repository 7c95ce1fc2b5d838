"""Progress on stderr: a line per stage with the elapsed time, a bar for counted stages.

Shown when stderr is a terminal, unless ``piezoid -q``; ``--progress`` shows it on any
stderr (a log file, CI), ``--no-progress`` never. Lines, not bars, when stderr is not a
terminal, so a log file reads top to bottom.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from functools import wraps
from typing import IO, Any

import click

F = Callable[..., Any]

#: Width of the bar [characters].
BAR_WIDTH = 24
#: A terminal bar is redrawn at most this often [s] (redrawing costs time too).
REDRAW_S = 0.1


class StderrProgress:
    """A :data:`piezoid.progress.ProgressCallback` that writes to a stream (stderr)."""

    def __init__(self, stream: IO[str] | None = None, *, bar: bool | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.bar = self.stream.isatty() if bar is None else bar
        self.t0 = time.perf_counter()
        self._open = False  # a bar line without its newline yet
        self._last: tuple[str, float] = ("", -1.0)

    def _elapsed(self) -> str:
        return f"[{time.perf_counter() - self.t0:6.1f} s]"

    def __call__(self, name: str, done: int | None, total: int | None) -> None:
        if total is None or done is None:
            self._close()
            self.stream.write(f"{self._elapsed()} {name}\n")
        elif self.bar:
            now = time.perf_counter()
            if done < total and name == self._last[0] and now - self._last[1] < REDRAW_S:
                return
            self._last = (name, now)
            k = round(BAR_WIDTH * done / max(total, 1))
            bar = "#" * k + "." * (BAR_WIDTH - k)
            self.stream.write(f"\r{self._elapsed()} {name} [{bar}] {done}/{total}\x1b[K")
            self._open = done < total
            if not self._open:
                self.stream.write("\n")
        else:
            # a log file gets a line at the start, at every tenth and at the end
            tenth = 10 * done // max(total, 1)
            if done not in (0, total) and name == self._last[0] and tenth == self._last[1]:
                return
            self._last = (name, tenth)
            self.stream.write(f"{self._elapsed()} {name} {done}/{total}\n")
        self.stream.flush()

    def _close(self) -> None:
        if self._open:
            self.stream.write("\n")
            self._open = False

    def close(self) -> None:
        """End an unfinished bar line (the command finished or failed)."""
        self._close()
        self.stream.flush()


def progress_enabled(flag: bool | None, verbose: int, stream: IO[str] | None = None) -> bool:
    """Whether to show progress: ``--progress``/``--no-progress``, else a terminal and no -q."""
    if flag is not None:
        return flag
    stream = stream if stream is not None else sys.stderr
    return verbose >= 0 and stream.isatty()


def progress_option(f: F) -> F:
    """``--progress/--no-progress`` on a long command, and its reporter around the command."""
    from piezoid import progress

    @wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        flag = kwargs.pop("progress")
        verbose = (click.get_current_context().find_root().obj or {}).get("verbose", 0)
        if not progress_enabled(flag, verbose):
            return f(*args, **kwargs)
        printer = StderrProgress()
        try:
            with progress.reporting(printer):
                return f(*args, **kwargs)
        finally:
            printer.close()

    return click.option(
        "--progress/--no-progress",
        default=None,
        help="Progress on stderr, a line per stage with the elapsed time [s] "
        "(default: when stderr is a terminal and not piezoid -q).",
    )(wrapper)
