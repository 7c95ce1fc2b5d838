"""Running independent per-actuator work in forked worker processes.

Each worker computes exactly what the sequential loop computes (same code, same data,
inherited by fork), so results, and the artifacts written from them, are the same
bytes; they come back in input order. Where fork is unavailable the work runs in turn.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["can_fork", "map_outcomes"]

#: The function of the running :func:`map_outcomes`, inherited by the forked workers.
_FN: Callable[[Any], Any] | None = None


def can_fork() -> bool:
    """True where worker processes can be forked (Linux, macOS)."""
    return "fork" in multiprocessing.get_all_start_methods()


def _worker_start() -> None:
    """A worker ends when the pool ends it: SIGTERM kills it, SIGINT is left to the parent.

    The parent turns either signal into its own clean-up (see :mod:`piezoid.publish`);
    a worker inheriting that handler would print a traceback instead of ending.
    """
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _call(item: Any) -> tuple[bool, Any, list[Any]]:
    """One item in a worker; also what it staged for the parent's output set."""
    from piezoid.publish import active_set

    pub = active_set()
    try:
        out: tuple[bool, Any] = (True, _FN(item))  # type: ignore[misc]
    except Exception as exc:  # handed back to the parent, item by item
        out = (False, exc)
    return (*out, pub.entries() if pub is not None else [])


def map_outcomes(
    fn: Callable[[Any], Any], items: Sequence[Any], jobs: int
) -> list[tuple[bool, Any]]:
    """``[(True, fn(item)) or (False, exception), ...]`` in the order of ``items``.

    Parameters
    ----------
    fn : callable
        The work for one item; it may close over any data (nothing is pickled but the
        items and the results).
    items : sequence
    jobs : int
        Worker processes (1: in this process, in turn).
    """
    global _FN
    if jobs <= 1 or len(items) <= 1 or not can_fork():
        out: list[tuple[bool, Any]] = []
        for it in items:
            try:
                out.append((True, fn(it)))
            except Exception as exc:
                out.append((False, exc))
        return out
    from piezoid.publish import active_set

    pub = active_set()
    if pub is not None:
        pub.prepare()  # the workers stage into a folder this process locks
    _FN = fn
    try:
        with multiprocessing.get_context("fork").Pool(min(jobs, len(items)), _worker_start) as pool:
            done = pool.map(_call, list(items), chunksize=1)
    finally:
        _FN = None
    if pub is not None:  # files the workers staged are published with the parent's set
        for _, _, staged in done:
            pub.adopt(staged)
    return [(ok, value) for ok, value, _ in done]
