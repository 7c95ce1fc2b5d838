"""Running a command once per actuator channel (``--channel all``)."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from piezoid.errors import PiezoidError


def per_channel_path(path: str, channel: str) -> str:
    """``NAME.json`` -> ``NAME.<channel>.json``: where channel results go."""
    p = Path(path)
    return str(p.with_name(f"{p.stem}.{channel}{p.suffix or '.json'}"))


def channel_names(log: Any, option: str | None) -> list[str | None]:
    """The channels to process: all of them, one, or the log as it is (None)."""
    if option != "all":
        return [None]
    if log.n_channels == 1:
        return [None]
    return list(log.channels)


def _default_jobs() -> int:
    return max(1, os.cpu_count() or 1)


def jobs_option(f: Callable[..., Any]) -> Callable[..., Any]:
    """``--jobs N``: channels of ``--channel all`` processed by N worker processes."""
    return click.option(
        "--jobs",
        type=click.IntRange(min=1),
        default=_default_jobs,
        show_default="the number of cores",
        help="Worker processes, one actuator each (results identical to --jobs 1).",
    )(f)


def _describe(exc: Exception) -> str:
    return str(exc) if isinstance(exc, PiezoidError) else f"{type(exc).__name__}: {exc}"


def run_channels(
    channels: list[str | None], work: Callable[[str | None], Any], jobs: int = 1
) -> dict[str | None, Any]:
    """Run ``work`` for every channel; a failing channel is reported and the others still run.

    With ``jobs > 1`` (and fork available) the channels run in worker processes; each
    computes exactly what the sequential run computes, so the artifacts are the same
    bytes. Results come back in channel order either way.

    Raises
    ------
    PiezoidError
        After all channels ran, naming the failed ones.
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
                click.echo(f"piezoid: error: channel {ch}: {outcomes[-1][1]}", err=True)
    for ch, (ok, value) in zip(channels, outcomes, strict=True):
        if ok:
            results[ch] = value
            continue
        failed.append(f"channel {ch}: {value}")
        if parallel:
            click.echo(f"piezoid: error: channel {ch}: {value}", err=True)
    if failed:
        ok_names = ", ".join(str(c) for c in results) or "none"
        raise PiezoidError(
            f"{len(failed)} channel(s) failed ({'; '.join(failed)}); done: {ok_names}"
        )
    return results


def column_table(
    title: str, rows: list[tuple[str, list[Any]]], channels: list[str], fmt: str = "{:.4g}"
) -> None:
    """A table with one column per actuator, as Zhu et al. 2024's Tables 1-3."""
    click.echo(title)
    click.echo(f"  {'':<24}" + "".join(f"{c:>14}" for c in channels))
    for name, values in rows:
        cells = "".join(
            f"{(fmt.format(v) if isinstance(v, (int, float)) else str(v)):>14}" for v in values
        )
        click.echo(f"  {name[:24]:<24}{cells}")
