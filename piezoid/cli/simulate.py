"""``piezoid simulate``: a log from the virtual stage."""

from __future__ import annotations

import json
import shlex

import click

from piezoid.cli.options import check_outputs, echo_json, json_option, note, output_option
from piezoid.signals import EXCITATIONS as SIGNALS


def _floats(text: str | None, option: str) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise click.BadParameter(f"expected comma-separated numbers, got {text!r}") from None


def _dense(text: str) -> tuple[float, float, float]:
    try:
        f0, f1, step = (float(p) for p in text.split(":"))
    except ValueError:
        raise click.BadParameter(f"expected F0:F1:STEP in Hz, got {text!r}") from None
    return f0, f1, step


def _band(text: str) -> tuple[float, float]:
    parts = text.split(":")
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise click.BadParameter(f"expected F0:F1 in Hz, got {text!r}") from None
    return lo, hi


@click.command("simulate")
@click.option(
    "--stage",
    default="stack-a",
    show_default=True,
    help="Built-in stage (stack-a, ttp) or a stage description file (.json, .toml).",
)
@click.option(
    "--signal",
    type=click.Choice(SIGNALS),
    default="sine",
    show_default=True,
    help="Excitation.",
)
@click.option("--freq", type=float, default=1.0, show_default=True, help="Frequency [Hz].")
@click.option(
    "--freqs",
    help="Frequencies [Hz], comma-separated, for bursts (default 2,8,30,80) and stepped-sine.",
)
@click.option(
    "--grid",
    type=click.Choice(["li2019", "log"]),
    help="Stepped-sine grid: seed 002's 76 frequencies, or --n log-spaced in --band.",
)
@click.option("--n", "n_freqs", type=int, default=40, show_default=True, help="Grid size (log).")
@click.option(
    "--dense",
    help="Add a linear stepped-sine grid F0:F1:STEP [Hz] (e.g. around a resonance).",
)
@click.option(
    "--duration", type=float, default=2.0, show_default=True, help="Duration [s] (not stepped)."
)
@click.option("--fs", type=float, default=5000.0, show_default=True, help="Sample rate [Hz].")
@click.option("--low", type=float, help="Lowest drive [V] (default: amplifier minimum).")
@click.option("--high", type=float, help="Highest drive [V] (default: amplifier maximum).")
@click.option("--decay", type=float, default=0.8, show_default=True, help="Minor-loop decay.")
@click.option(
    "--band", default="0:1000", show_default=True, help="Noise band or log grid F0:F1 [Hz]."
)
@click.option("--levels", help="Step levels [V], comma-separated.")
@click.option("--hold", type=float, default=0.2, show_default=True, help="Step hold time [s].")
@click.option("--seed", type=int, default=0, show_default=True, help="Noise seed.")
@click.option("--describe", is_flag=True, help="Print the stage description (JSON) and exit.")
@output_option(required=False)
@json_option
@click.pass_context
def simulate_cmd(ctx: click.Context, **opts: object) -> None:
    """Run an excitation through a virtual stage and write the log as CSV.

    The stage's hysteresis is Bouc-Wen (a class piezoid does not fit), with rate
    effects, creep, seed 000's third-order dynamics, amplifier clipping, sensor
    noise and 7 nm quantisation. The file records the command that made it.
    """
    from piezoid.data import write_log
    from piezoid.signals import excitation, grid_li2019, linear_grid, log_grid
    from piezoid.stage import load_stage, log_columns, simulate

    stage = load_stage(str(opts["stage"]))
    if opts["describe"]:
        click.echo(json.dumps(stage.to_dict(), indent=2))
        return
    out = opts["output"]
    if out is None:
        raise click.UsageError("missing option '-o' / '--output' (or pass --describe)")
    check_outputs(str(out), overwrite=bool(opts["overwrite"]), inputs=[opts["stage"]])

    band = _band(str(opts["band"]))
    freqs = _floats(opts["freqs"], "--freqs")  # type: ignore[arg-type]
    if opts["signal"] == "stepped-sine":
        if opts["grid"] == "li2019":
            freqs = tuple(grid_li2019())
        elif opts["grid"] == "log" or freqs is None:
            freqs = tuple(log_grid(max(band[0], 1.0), band[1], int(opts["n_freqs"])))
        if opts["dense"]:
            freqs = tuple(sorted(set(freqs) | set(linear_grid(*_dense(str(opts["dense"]))))))
    low = stage.v_min if opts["low"] is None else float(opts["low"])  # type: ignore[arg-type]
    high = stage.v_max if opts["high"] is None else float(opts["high"])  # type: ignore[arg-type]
    exc = excitation(
        str(opts["signal"]),
        fs_hz=float(opts["fs"]),  # type: ignore[arg-type]
        low=low,
        high=high,
        duration_s=float(opts["duration"]),  # type: ignore[arg-type]
        freq_hz=float(opts["freq"]),  # type: ignore[arg-type]
        freqs_hz=freqs or (2.0, 8.0, 30.0, 80.0),
        decay=float(opts["decay"]),  # type: ignore[arg-type]
        band_hz=band,
        levels=_floats(opts["levels"], "--levels"),  # type: ignore[arg-type]
        hold_s=float(opts["hold"]),  # type: ignore[arg-type]
        seed=int(opts["seed"]),  # type: ignore[call-overload]
    )
    result = simulate(stage, exc.u, float(opts["fs"]), seed=int(opts["seed"]))  # type: ignore[arg-type]
    cols, fmt = log_columns(result, exc.frequency_hz)
    comments = [
        f"piezoid simulate {_recipe(ctx)}",
        f"stage {stage.name}; {len(result.channels)} actuator(s); fs {opts['fs']} Hz; "
        f"seed {opts['seed']}",
        "t_s: time [s]; u: applied (clipped) voltage [V]; y: measured displacement [um]",
    ]
    write_log(str(out), cols, fmt, comments=comments)
    for ch, n in zip(result.channels, result.n_clipped, strict=True):
        if n:
            note(ctx, f"warning: {n} samples of {ch} clipped to the amplifier range")
    summary = {
        "output": str(out),
        "stage": stage.name,
        "signal": opts["signal"],
        "n": int(result.t.size),
        "fs_hz": float(opts["fs"]),  # type: ignore[arg-type]
        "channels": list(result.channels),
        "clipped": dict(zip(result.channels, result.n_clipped, strict=True)),
        "params": exc.params,
    }
    if opts["as_json"]:
        echo_json(summary)
    else:
        click.echo(
            f"wrote {out}: {summary['n']} samples at {summary['fs_hz']:g} Hz, "
            f"stage {stage.name}, signal {opts['signal']}"
        )


def _recipe(ctx: click.Context) -> str:
    """The options that shaped the data, in a fixed order (no output path)."""
    skip = {"output", "overwrite", "as_json", "describe"}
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
