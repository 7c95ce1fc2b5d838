"""``piezoid simulate``: a log from the virtual stage."""

from __future__ import annotations

import json
import shlex
from typing import Any

import click

from piezoid.cli.options import (
    DURATION,
    GRID_SIZE,
    SAMPLE_RATE,
    SEED,
    check_outputs,
    echo_json,
    json_option,
    note,
    output_option,
)
from piezoid.cli.progress import progress_option
from piezoid.registry import EXCITATIONS as SIGNALS


def _floats(text: str | None, option: str) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise click.BadParameter(
            f"expected comma-separated numbers, got {text!r}", param_hint=option
        ) from None


def _dense(text: str | None) -> tuple[tuple[float, float, float], ...]:
    """``F0:F1:STEP`` grids, comma-separated."""
    if not text:
        return ()
    grids = []
    for part in text.split(","):
        try:
            f0, f1, step = (float(p) for p in part.split(":"))
        except ValueError:
            raise click.BadParameter(
                f"expected F0:F1:STEP in Hz, got {part!r}", param_hint="--dense"
            ) from None
        grids.append((f0, f1, step))
    return tuple(grids)


def _band(text: str) -> tuple[float, float]:
    parts = text.split(":")
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise click.BadParameter(
            f"expected F0:F1 in Hz, got {text!r}", param_hint="--band"
        ) from None
    return lo, hi


#: The options that shape a signal (shared with ``piezoid excitation``).
SIGNAL_OPTIONS = (
    "signal",
    "freq",
    "freqs",
    "grid",
    "n_freqs",
    "dense",
    "duration",
    "fs",
    "low",
    "high",
    "decay",
    "band",
    "levels",
    "hold",
    "seed",
)


def signal_options(default_signal: str | None) -> Any:
    """The signal options of ``simulate`` and ``excitation``, in one fixed order."""

    def deco(f: Any) -> Any:
        opts = [
            click.option(
                "--signal",
                type=click.Choice(SIGNALS),
                default=default_signal,
                show_default=default_signal is not None,
                help="Excitation.",
            ),
            click.option(
                "--freq", type=float, default=1.0, show_default=True, help="Frequency [Hz]."
            ),
            click.option(
                "--freqs",
                help="Frequencies [Hz], comma-separated, for bursts (default 2,8,30,80) "
                "and stepped-sine.",
            ),
            click.option(
                "--grid",
                type=click.Choice(["li2019", "log"]),
                help="Stepped-sine grid: the 76 frequencies of Li et al. (Mech. Syst. Signal "
                "Process. 2019), or --n log-spaced in --band.",
            ),
            click.option(
                "--n",
                "n_freqs",
                type=GRID_SIZE,
                default=40,
                show_default=True,
                help="Grid size (log).",
            ),
            click.option(
                "--dense",
                help="Add linear stepped-sine grids F0:F1:STEP [Hz], comma-separated "
                "(e.g. around a resonance).",
            ),
            click.option(
                "--duration",
                type=DURATION,
                default=2.0,
                show_default=True,
                help="Duration [s] (not stepped).",
            ),
            click.option(
                "--fs",
                type=SAMPLE_RATE,
                default=5000.0,
                show_default=True,
                help="Sample rate [Hz].",
            ),
            click.option(
                "--low", type=float, help="Lowest drive [V] (default: amplifier minimum)."
            ),
            click.option(
                "--high", type=float, help="Highest drive [V] (default: amplifier maximum)."
            ),
            click.option(
                "--decay",
                type=float,
                default=0.8,
                show_default=True,
                help="Minor-loop peak ratio from one period to the next [-].",
            ),
            click.option(
                "--band",
                default="0:1000",
                show_default=True,
                help="Noise band or log grid F0:F1 [Hz].",
            ),
            click.option("--levels", help="Step levels [V], comma-separated."),
            click.option(
                "--hold", type=float, default=0.2, show_default=True, help="Step hold time [s]."
            ),
            click.option(
                "--seed",
                type=SEED,
                default=0,
                show_default=True,
                help="Seed of the noise signal (in simulate also of the sensor noise).",
            ),
        ]
        for opt in reversed(opts):
            f = opt(f)
        return f

    return deco


def signal_spec(opts: dict[str, Any], v_min: float, v_max: float) -> Any:
    """The :class:`~piezoid.excitation.SignalSpec` the signal options describe.

    ``--low`` / ``--high`` default to the amplifier range ``v_min`` .. ``v_max`` [V].
    """
    from piezoid.excitation import SignalSpec, resolve_freqs

    low = v_min if opts["low"] is None else float(opts["low"])
    high = v_max if opts["high"] is None else float(opts["high"])
    band = _band(str(opts["band"]))
    name = str(opts["signal"])
    freqs = resolve_freqs(
        name,
        _floats(opts["freqs"], "--freqs"),
        grid=opts["grid"],
        band_hz=band,
        n_freqs=int(opts["n_freqs"]),
        dense=_dense(opts["dense"]),
    )
    levels = _floats(opts["levels"], "--levels")
    from piezoid.checks import check_samples
    from piezoid.signals import signal_samples

    fs = float(opts["fs"])
    if name == "stepped-sine":
        what = f"a stepped sine over {len(freqs)} frequencies at {fs:g} Hz"
    else:
        what = f"--duration {float(opts['duration']):g} s at {fs:g} Hz"
    check_samples(signal_samples(name, fs, float(opts["duration"]), freqs), what)
    return SignalSpec(
        name=name,
        fs_hz=float(opts["fs"]),
        low=low,
        high=high,
        duration_s=float(opts["duration"]),
        freq_hz=float(opts["freq"]),
        freqs_hz=freqs,
        decay=float(opts["decay"]),
        band_hz=band,
        levels=levels,
        hold_s=float(opts["hold"]),
        seed=int(opts["seed"]),
    )


@click.command("simulate")
@click.option(
    "--stage",
    default="stack-a",
    show_default=True,
    help="Built-in stage (stack-a, ttp, walking) or a stage description file (.json, .toml).",
)
@signal_options("sine")
@click.option(
    "--drive",
    type=click.Path(dir_okay=False),
    help="Run this drive file (t, u or u_<channel> per actuator, e.g. from `piezoid "
    "excitation`) instead of --signal; --fs is then only used when it has no time column.",
)
@click.option(
    "--allow-jitter",
    is_flag=True,
    help="With --drive: resample a drive whose period varies by > 1 % instead of refusing it.",
)
@click.option(
    "--age",
    "age_days",
    type=click.FloatRange(min=0),
    help="Age the stage by this many days [days] under its ageing law (stroke loss, resonance "
    "shift, more creep; piezoid.stage.Ageing) before simulating.",
)
@click.option(
    "--recorded",
    help="Time of the data (ISO 8601, e.g. 2026-03-01T09:00:00Z), written in the file's "
    "header where the calibration database reads it.",
)
@click.option("--describe", is_flag=True, help="Print the stage description (JSON) and exit.")
@output_option(required=False)
@json_option
@progress_option
@click.pass_context
def simulate_cmd(ctx: click.Context, **opts: Any) -> None:
    """Run an excitation or a drive file through a virtual stage and write the log as CSV.

    The stage's hysteresis is Bouc-Wen (a class piezoid does not fit), with rate
    effects, creep, the third-order dynamics of Zhu et al. (Actuators 2024), amplifier
    clipping, sensor noise and 7 nm quantisation. The file records the command that made
    it. A drive made by `piezoid excitation` gives the same log, sample for sample, as
    the same --signal options here.
    """
    from piezoid import api, progress
    from piezoid.stage import load_stage

    stage = load_stage(str(opts["stage"]))
    if opts["age_days"]:
        from piezoid.stage import aged_stage

        stage = aged_stage(stage, float(opts["age_days"]))
    if opts["recorded"] is not None:
        _check_recorded(str(opts["recorded"]))
    if opts["describe"]:
        click.echo(json.dumps(stage.to_dict(), indent=2))
        return
    out = opts["output"]
    if out is None:
        raise click.UsageError("missing option '-o' / '--output' (or pass --describe)")
    given = [n for n in SIGNAL_OPTIONS if _given(ctx, n) and n not in ("fs", "seed")]
    if opts["drive"] is not None and given:
        flags = ", ".join(f"--{n.replace('n_freqs', 'n')}" for n in given)
        raise click.UsageError(f"--drive takes the signal from the file; drop {flags}")
    if opts["allow_jitter"] and opts["drive"] is None:
        raise click.UsageError("--allow-jitter applies to --drive only")
    check_outputs(
        str(out), overwrite=bool(opts["overwrite"]), inputs=[opts["stage"], opts["drive"]]
    )
    spec = None
    if opts["drive"] is None:
        spec = signal_spec(opts, stage.v_min, stage.v_max)
    progress.stage(f"simulating stage {stage.name}")
    made = api.simulate(
        stage,
        signal=spec,
        drive=opts["drive"],
        fs=float(opts["fs"]) if opts["drive"] is None or _given(ctx, "fs") else None,
        allow_jitter=bool(opts["allow_jitter"]),
        seed=int(opts["seed"]),
        command=f"piezoid simulate {_recipe(ctx)}",
    )
    progress.stage(f"writing {out}")
    made.save(str(out))
    for w in made.warnings:
        note(ctx, f"warning: {w}")
    summary = {"output": str(out), **made.summary}
    if opts["as_json"]:
        echo_json(summary)
    else:
        shown = f"drive {opts['drive']}" if opts["drive"] is not None else f"signal {spec.name}"
        click.echo(
            f"wrote {out}: {summary['n']} samples at {summary['fs_hz']:g} Hz, "
            f"stage {stage.name}, {shown}"
        )


def _check_recorded(text: str) -> None:
    """Refuse a --recorded value that is no ISO 8601 date or date-time (exit 2)."""
    import datetime as dt

    t = text[:-1] + "+00:00" if text.endswith("Z") else text
    try:
        dt.datetime.fromisoformat(t)
    except ValueError:
        raise click.BadParameter(
            f"expected an ISO 8601 date-time such as 2026-03-01T09:00:00Z, got {text!r}",
            param_hint="--recorded",
        ) from None


def _given(ctx: click.Context, name: str) -> bool:
    src = ctx.get_parameter_source(name)
    return src is not None and src.name != "DEFAULT"


def _recipe(ctx: click.Context) -> str:
    """The options that shaped the data, in a fixed order (no output path)."""
    skip = {"output", "overwrite", "as_json", "describe", "progress"}
    parts = []
    for p in ctx.command.params:
        if p.name in skip or not isinstance(p, click.Option):
            continue
        src = ctx.get_parameter_source(p.name)
        if src is not None and src.name == "DEFAULT":
            continue
        flag = max(p.opts, key=len)
        parts.append(f"{flag} {shlex.quote(str(ctx.params[p.name]))}")
    return " ".join(parts)
