"""Options shared by several commands, and the output-file conventions."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

import click

F = Callable[..., Any]


class Bounded(click.ParamType):
    """A number checked for range while the command line is parsed (before any work).

    One instance per option meaning (:data:`SEED`, :data:`SAMPLE_RATE`, ...), shared by
    every command that has the option, so each range is written once. Out of range,
    NaN or infinite values are refused with one line naming the option (exit 2, via
    :class:`~piezoid.errors.OptionError`).
    """

    def __init__(
        self,
        kind: type,
        low: float | None = None,
        high: float | None = None,
        *,
        low_open: bool = False,
        unit: str = "",
    ) -> None:
        self.kind, self.low, self.high, self.low_open, self.unit = kind, low, high, low_open, unit
        self.name = "integer" if kind is int else "float"

    def describe(self) -> str:
        """The range in words, e.g. ``> 0 and <= 1e+07 Hz``."""

        def num(x: float) -> str:
            return str(int(x)) if self.kind is int else f"{x:g}"

        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {num(self.low)}")
        if self.high is not None:
            parts.append(f"<= {num(self.high)}")
        text = " and ".join(parts) or "finite"
        return f"{text} {self.unit}".rstrip()

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        from piezoid.errors import OptionError

        name = max(param.opts, key=len) if param is not None and param.opts else "value"
        if isinstance(value, self.kind) and not isinstance(value, bool):
            v = value
        else:
            try:
                v = self.kind(str(value).strip())
            except ValueError:
                what = "an integer" if self.kind is int else "a number"
                raise OptionError(f"{name} must be {what}, got {value!r}") from None
        bad = not math.isfinite(v)
        if not bad and self.low is not None:
            bad = v <= self.low if self.low_open else v < self.low
        if not bad and self.high is not None:
            bad = v > self.high
        if bad:
            raise OptionError(f"{name} must be {self.describe()}, got {value}")
        return v


#: A seed: what every common generator accepts (0 .. 2^32 - 1, as MATLAB's rng).
SEED = Bounded(int, 0, 2**32 - 1)
#: A sample rate [Hz]: piezo logs and controllers run from below 1 Hz to a few MHz.
SAMPLE_RATE = Bounded(float, 0.0, 1e7, low_open=True, unit="Hz")
#: A controller sample period [s]: 1 µs (1 MHz) to 20 ms (50 Hz; the PID tuning
#: simulation has too few samples per step beyond it).
SAMPLE_PERIOD = Bounded(float, 1e-6, 0.02, unit="s")
#: A duration [s] of a generated signal (its sample count is checked with the rate:
#: :func:`piezoid.checks.check_samples`).
DURATION = Bounded(float, 0.0, low_open=True, unit="s")
#: An RMS sensor noise [µm].
NOISE_RMS = Bounded(float, 0.0, unit="um")
#: A strictly positive length [µm] (bands, tolerances).
POSITIVE_UM = Bounded(float, 0.0, low_open=True, unit="um")
#: Gaussian smoothing σ [samples] (its kernel is 8 σ + 1 samples long).
SMOOTH_SAMPLES = Bounded(float, 0.0, 1e5, unit="samples")
#: A reference period [s] (rc); its length in samples is checked against the sample period.
PERIOD_S = Bounded(float, 0.0, low_open=True, unit="s")
#: A stepped-sine log grid size.
GRID_SIZE = Bounded(int, 2, 100_000)


def seed_option(help_text: str) -> Callable[[F], F]:
    """``--seed`` (0 .. 2^32 - 1, default 0) with a command's own help text."""
    return click.option("--seed", type=SEED, default=0, show_default=True, help=help_text)


def log_options(f: F) -> F:
    """Column and sampling options of every command that reads a log."""
    opts = [
        click.option("--time-col", help="Time column [s] (default: auto-detect t|time)."),
        click.option(
            "--input-col",
            help="Input (voltage) column; comma-separated for channels (default: auto).",
        ),
        click.option(
            "--output-col",
            help="Output (displacement) column; comma-separated for channels (default: auto).",
        ),
        click.option(
            "--fs", type=SAMPLE_RATE, help="Sample rate [Hz] when the log has no time column."
        ),
        click.option(
            "--channel",
            help="Channel of a multi-channel log (e.g. PEA2), or all where a command supports it.",
        ),
        click.option(
            "--allow-jitter",
            is_flag=True,
            help="Resample onto a uniform grid instead of rejecting > 1 % period jitter.",
        ),
        click.option(
            "--input-unit",
            help="Unit of the input column when its name does not say (mV, V, kV are "
            "converted to V; any other is kept as it is).",
        ),
        click.option(
            "--output-unit",
            help="Unit of the output column when its name does not say (nm, um, mm, m are "
            "converted to um; any other is kept as it is).",
        ),
        click.option(
            "--skip-rows",
            type=click.IntRange(min=0),
            help="File lines before the header (default: a preamble is found).",
        ),
        click.option(
            "--table",
            type=click.IntRange(min=1),
            help="Table N of a file with several: the one the file labels 'Table N' "
            "(instrument exports), else the N-th from the top, counted from 1 (default: the "
            "first with known columns).",
        ),
        click.option(
            "--concatenated",
            is_flag=True,
            help="The log is several logs written one after the other, each with the same "
            "header line: read them as one (a part whose time starts again is shifted to "
            "go on one sample period after the previous part). Without it a repeated "
            "header is an error naming its line.",
        ),
    ]
    for opt in reversed(opts):
        f = opt(f)
    return f


def _split(value: str | None) -> str | tuple[str, ...] | None:
    if value is None or "," not in value:
        return value
    return tuple(v.strip() for v in value.split(","))


def read_log_from_options(path: str, opts: dict[str, Any]) -> Any:
    """Call :func:`piezoid.data.read_log` with the options of :func:`log_options`."""
    from piezoid.checks import check_column_units, check_log_magnitudes
    from piezoid.data import read_log

    check_column_units(
        opts.get("input_col"),
        opts.get("output_col"),
        opts.get("input_unit"),
        opts.get("output_unit"),
    )
    log = read_log(
        path,
        time_col=opts.get("time_col"),
        input_col=_split(opts.get("input_col")),
        output_col=_split(opts.get("output_col")),
        fs=opts.get("fs"),
        allow_jitter=bool(opts.get("allow_jitter")),
        input_unit=opts.get("input_unit"),
        output_unit=opts.get("output_unit"),
        skip_rows=opts.get("skip_rows"),
        table=opts.get("table"),
        concatenated=bool(opts.get("concatenated")),
    )
    check_log_magnitudes(log)
    for w in log.warnings:
        click.echo(f"warning: {w}", err=True)
    channel = opts.get("channel")
    return log.channel(channel) if channel and channel != "all" else log


def parse_range(text: str | None, option: str) -> tuple[float | None, float | None]:
    """``A:B`` (either side may be empty) as two floats or None.

    Raises
    ------
    OptionError
        One line naming the option (exit 2): not ``A:B``, not numbers, or ``B <= A``.
    """
    from piezoid.errors import OptionError

    if text is None:
        return None, None
    parts = text.split(":")
    if len(parts) != 2:
        raise OptionError(f"{option}: expected START:END, got {text!r}")
    try:
        lo, hi = (float(p) if p.strip() else None for p in parts)
    except ValueError:
        raise OptionError(f"{option}: expected numbers START:END, got {text!r}") from None
    for v in (lo, hi):
        if v is not None and not math.isfinite(v):
            raise OptionError(f"{option}: expected finite numbers, got {text!r}")
    if lo is not None and hi is not None and not hi > lo:
        raise OptionError(f"{option}: END must exceed START, got {text!r} (an empty range)")
    return lo, hi


def output_option(required: bool = True) -> Callable[[F], F]:
    """``-o/--output`` and ``--overwrite``."""

    def deco(f: F) -> F:
        f = click.option("--overwrite", is_flag=True, help="Replace the output file if it exists.")(
            f
        )
        return click.option(
            "-o",
            "--output",
            type=click.Path(dir_okay=False),
            required=required,
            help="Output file (written atomically).",
        )(f)

    return deco


def level_option(f: F) -> F:
    """``--level``: coverage of the bootstrap intervals (fit-hysteresis, fit-plant)."""
    return click.option(
        "--level",
        type=click.FloatRange(0.0, 1.0, min_open=True, max_open=True),
        default=0.9,
        show_default=True,
        help="Coverage of the bootstrap intervals [-] (0.9: 5th to 95th percentile).",
    )(f)


def json_option(f: F) -> F:
    """``--json``: print one JSON document on stdout instead of the table."""
    return click.option("--json", "as_json", is_flag=True, help="Print one JSON document.")(f)


def check_outputs(
    *paths: str | None, overwrite: bool, inputs: tuple[str | None, ...] | list[str | None] = ()
) -> None:
    """Plan the outputs before any work (see :mod:`piezoid.cli.outputs`).

    Refuses outputs that are one file or an input (exit 2, with or without
    ``overwrite``), existing outputs without ``overwrite``, and missing or unwritable
    directories.
    """
    from piezoid.cli.outputs import plan_outputs

    plan_outputs(list(paths), inputs=inputs, overwrite=overwrite)


def echo_json(doc: Any) -> None:
    """Print one JSON document on stdout."""
    click.echo(json.dumps(doc, indent=2, allow_nan=False))


def note(ctx: click.Context, message: str, level: int = 0) -> None:
    """A message on stderr, shown when the verbosity is at least ``level``."""
    verbose = (ctx.find_root().obj or {}).get("verbose", 0)
    if verbose >= level:
        click.echo(message, err=True)


def frf_options(purpose: str) -> Callable[[F], F]:
    """``--frf FILE`` and ``--frf-carries`` of the commands that check loops on measured points.

    The choices are :data:`piezoid.design.measured.CARRIES` (kept literal here so that
    ``--help`` imports no numerics; a test holds the two equal).
    """

    def deco(f: F) -> F:
        f = click.option(
            "--frf-carries",
            type=click.Choice(["both", "hold", "delay", "none"]),
            default="both",
            show_default=True,
            help="What the measured FRF already carries of the sampled loop: both (measured "
            "through the loop's own DAQ), only the ZOH hold, only the plant's dead time, or "
            "none; the rest is added.",
        )(f)
        return click.option(
            "--frf",
            "frf_path",
            type=click.Path(dir_okay=False),
            help=f"Measured FRF (CSV as fit-plant reads) to check {purpose} on, instead of the "
            "plant's own.",
        )(f)

    return deco
