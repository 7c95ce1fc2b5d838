"""Running a command once per actuator channel (``--channel all``)."""

from __future__ import annotations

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


def run_channels(
    channels: list[str | None], work: Callable[[str | None], Any]
) -> dict[str | None, Any]:
    """Run ``work`` for every channel; a failing channel is reported and the others still run.

    Raises
    ------
    PiezoidError
        After all channels ran, naming the failed ones.
    """
    results: dict[str | None, Any] = {}
    failed: list[str] = []
    for ch in channels:
        try:
            results[ch] = work(ch)
        except Exception as exc:  # one channel's failure must not hide the others
            if len(channels) == 1:
                raise
            what = str(exc) if isinstance(exc, PiezoidError) else f"{type(exc).__name__}: {exc}"
            failed.append(f"channel {ch}: {what}")
            click.echo(f"piezoid: error: channel {ch}: {what}", err=True)
    if failed:
        ok = ", ".join(str(c) for c in results) or "none"
        raise PiezoidError(f"{len(failed)} channel(s) failed ({'; '.join(failed)}); done: {ok}")
    return results


def column_table(
    title: str, rows: list[tuple[str, list[Any]]], channels: list[str], fmt: str = "{:.4g}"
) -> None:
    """A table with one column per actuator, as seed 000's Tables 1-3."""
    click.echo(title)
    click.echo(f"  {'':<24}" + "".join(f"{c:>14}" for c in channels))
    for name, values in rows:
        cells = "".join(
            f"{(fmt.format(v) if isinstance(v, (int, float)) else str(v)):>14}" for v in values
        )
        click.echo(f"  {name[:24]:<24}{cells}")
