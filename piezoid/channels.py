"""Per-actuator work: which channels a run covers, and running them (``--channel all``).

Shared by the API functions that fit every channel of a multi-actuator log and by the
commands over them. No printing: failures are handed to a callback.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from piezoid.errors import ChannelsFailedError, PiezoidError

__all__ = ["channel_names", "run_per_channel", "tagged_path"]


def channel_names(log: Any, option: str | None) -> list[str | None]:
    """The channels to process: every one for ``"all"``, else the log as it is (None).

    A single-channel log is one run (None) even with ``"all"``.
    """
    if option != "all":
        return [None]
    if log.n_channels == 1:
        return [None]
    return list(log.channels)


def tagged_path(path: str | Path, tag: str) -> str:
    """``NAME.json`` -> ``NAME.<tag>.json``: where one channel, direction or method goes.

    The one rule for derived output names (``--channel all``, ``--direction both``,
    ``--method all``) and for finding them again (``export-c --channel all``).
    """
    p = Path(path)
    return str(p.with_name(f"{p.stem}.{tag}{p.suffix or '.json'}"))


def _describe(exc: Exception) -> str:
    return str(exc) if isinstance(exc, PiezoidError) else f"{type(exc).__name__}: {exc}"


def run_per_channel(
    channels: list[str | None],
    work: Callable[[str | None], Any],
    jobs: int = 1,
    on_error: Callable[[str | None, str], None] | None = None,
) -> dict[str | None, Any]:
    """Run ``work`` for every channel; a failing channel is reported and the others still run.

    With ``jobs > 1`` (and fork available) the channels run in worker processes; each
    computes exactly what the sequential run computes, so the artifacts are the same
    bytes. Results come back in channel order either way.

    Parameters
    ----------
    channels : list of str or None
        From :func:`channel_names`.
    work : callable
        ``work(channel)`` for one channel.
    jobs : int
        Worker processes.
    on_error : callable, optional
        ``on_error(channel, message)`` for each failed channel: as it fails when run in
        turn, after all ran when run in workers.

    Raises
    ------
    PiezoidError
        After all channels ran, naming the failed ones. A single channel's exception is
        raised as it is.
    """
    from piezoid.parallel import can_fork, map_outcomes

    results: dict[str | None, Any] = {}
    failed: list[str] = []
    parallel = jobs > 1 and len(channels) > 1 and can_fork()
    if parallel:
        outcomes = [(ok, v if ok else _describe(v)) for ok, v in map_outcomes(work, channels, jobs)]
    else:
        outcomes = []
        for ch in channels:
            try:
                outcomes.append((True, work(ch)))
            except Exception as exc:  # one channel's failure must not hide the others
                if len(channels) == 1:
                    raise
                outcomes.append((False, _describe(exc)))
                if on_error is not None:
                    on_error(ch, outcomes[-1][1])
    for ch, (ok, value) in zip(channels, outcomes, strict=True):
        if ok:
            results[ch] = value
            continue
        failed.append(f"channel {ch}: {value}")
        if parallel and on_error is not None:
            on_error(ch, value)
    if failed:
        ok_names = ", ".join(str(c) for c in results) or "none"
        raise ChannelsFailedError(
            f"{len(failed)} channel(s) failed ({'; '.join(failed)}); done: {ok_names}"
        )
    return results
