"""Running a command once per actuator channel (``--channel all``)."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import click

from piezoid.channels import channel_names, run_per_channel, tagged_path

__all__ = [
    "channel_error",
    "channel_names",
    "column_table",
    "jobs_option",
    "run_channels",
    "tagged_path",
]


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


def run_channels(
    channels: list[str | None], work: Callable[[str | None], Any], jobs: int = 1
) -> dict[str | None, Any]:
    """:func:`piezoid.channels.run_per_channel`, each failed channel named on stderr."""
    return run_per_channel(channels, work, jobs, on_error=channel_error)


def channel_error(channel: str | None, message: str) -> None:
    """The stderr line of a failed channel (the others still run)."""
    click.echo(f"piezoid: error: channel {channel}: {message}", err=True)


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
