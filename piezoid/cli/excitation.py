"""``piezoid excitation``: drive files for a real bench, one signal or a whole plan."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Any

import click

from piezoid.cli.options import check_outputs, echo_json, json_option, note
from piezoid.cli.simulate import SIGNAL_OPTIONS, _given, signal_options, signal_spec


@click.command("excitation")
@signal_options(None)
@click.option(
    "--plan",
    type=click.Choice(["identification"]),
    help="Write the whole set of drives an identification needs into the -o directory.",
)
@click.option("--vmin", type=float, default=0.0, show_default=True, help="Amplifier minimum [V].")
@click.option("--vmax", type=float, default=150.0, show_default=True, help="Amplifier maximum [V].")
@click.option("--max-slew", type=float, help="Largest |du/dt| [V/s] (default: no limit).")
@click.option(
    "--max-freq",
    type=float,
    help="Highest fundamental, grid or band frequency [Hz] (default: no limit).",
)
@click.option(
    "--limit",
    is_flag=True,
    help="Change a signal that exceeds a limit (scale, drop, clip, ramp) instead of refusing it.",
)
@click.option(
    "--ramp",
    type=float,
    default=0.0,
    show_default=True,
    help="Raised-cosine soft start and stop from and to --rest [s].",
)
@click.option("--rest", type=float, help="Rest voltage before and after the drive [V] (--vmin).")
@click.option("--quick", is_flag=True, help="With --plan: short signals and a coarse grid.")
@click.option(
    "--refine",
    type=click.Path(dir_okay=False),
    help="With --plan: a plant artifact of a first fit; adds dense stepped-sine grids "
    "around its resonances.",
)
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(),
    help="Drive file (CSV), or the directory of a --plan.",
)
@click.option("--overwrite", is_flag=True, help="Replace existing outputs.")
@json_option
@click.pass_context
def excitation_cmd(ctx: click.Context, **opts: Any) -> None:
    """Write drive signals to play on a real stage, within the amplifier's limits.

    One signal (--signal, the same signals and options as `piezoid simulate`) gives a
    CSV with t_s, u_V (and frequency_hz for a stepped sine); the first comment line is
    the command. --plan identification writes every drive the pipeline needs and a
    plan.json. A signal beyond --vmin/--vmax, --max-slew or --max-freq is refused
    with the reason, or changed with --limit, saying by how much.
    """
    from piezoid.excitation import BenchLimits

    if (opts["signal"] is None) == (opts["plan"] is None):
        raise click.UsageError("give one of --signal NAME or --plan identification")
    if opts["plan"] is None:
        for name in ("quick", "refine"):
            if _given(ctx, name):
                raise click.UsageError(f"--{name} applies to --plan only")
    limits = BenchLimits(
        v_min=float(opts["vmin"]),
        v_max=float(opts["vmax"]),
        max_slew_v_per_s=opts["max_slew"],
        max_freq_hz=opts["max_freq"],
    )
    rest = limits.v_min if opts["rest"] is None else float(opts["rest"])
    if opts["plan"] is not None:
        _write_plan(ctx, opts, limits, rest)
    else:
        _write_signal(ctx, opts, limits, rest)


def _write_signal(ctx: click.Context, opts: dict[str, Any], limits: Any, rest: float) -> None:
    from piezoid import api

    out = str(opts["output"])
    check_outputs(out, overwrite=bool(opts["overwrite"]))
    made = api.excitation(
        signal_spec(opts, limits.v_min, limits.v_max),
        limits,
        limit=bool(opts["limit"]),
        rest_v=rest,
        ramp_s=float(opts["ramp"]),
        command=f"piezoid excitation {_recipe(ctx)}",
    )
    made.save(out)
    for w in made.warnings:
        note(ctx, w)
    summary = {"output": out, **made.summary}
    if opts["as_json"]:
        echo_json(summary)
        return
    lo, hi = summary["range_v"]
    click.echo(
        f"wrote {out}: {summary['signal']}, {summary['n']} samples at {summary['fs_hz']:g} Hz "
        f"({summary['duration_s']:.4g} s), {lo:.4g} to {hi:.4g} V, "
        f"max |du/dt| {summary['max_slew_v_per_s']:.6g} V/s"
    )


def _recipe(ctx: click.Context) -> str:
    """The options that shaped the drive, in a fixed order (no output path)."""
    skip = {"output", "overwrite", "as_json"}
    parts = []
    for p in ctx.command.params:
        if p.name in skip or not isinstance(p, click.Option) or not _given(ctx, str(p.name)):
            continue
        flag = max(p.opts, key=len)
        value = ctx.params[p.name]
        parts.append(flag if p.is_flag else f"{flag} {shlex.quote(str(value))}")
    return " ".join(parts)


def _write_plan(ctx: click.Context, opts: dict[str, Any], limits: Any, rest: float) -> None:
    from piezoid import api
    from piezoid.errors import OutputExistsError

    # every signal option but --fs shapes one signal; --dense is named last
    given = [n for n in SIGNAL_OPTIONS if n != "fs" and _given(ctx, n)]
    shaped = sorted(given, key=lambda n: n == "dense")
    if shaped:
        flag = "--" + shaped[0].replace("n_freqs", "n")
        raise click.UsageError(f"{flag} shapes a single --signal; a plan chooses its own signals")
    out = Path(str(opts["output"]))
    if out.exists() and not out.is_dir():
        raise click.UsageError(f"{out} exists and is not a directory (a plan needs one)")

    def check(names: list[str]) -> None:
        if out.is_dir():
            check_outputs(
                *[str(out / n) for n in names],
                overwrite=bool(opts["overwrite"]),
                inputs=[opts["refine"]],
            )
        elif not out.parent.is_dir() and str(out.parent):
            raise OutputExistsError(f"{out}: directory {out.parent} does not exist")

    plan = api.excitation_plan(
        limits,
        fs=float(opts["fs"]),
        quick=bool(opts["quick"]),
        refine=opts["refine"],
        limit=bool(opts["limit"]),
        rest_v=rest,
        ramp_s=float(opts["ramp"]),
        check=check,
    )
    plan.save(out)
    for w in plan.warnings:
        note(ctx, w)
    if opts["as_json"]:
        echo_json(plan.doc)
        return
    _print_plan(plan.doc, out)


def _print_plan(doc: dict[str, Any], out: Path) -> None:
    lim = doc["limits"]
    click.echo(f"# Identification plan: {len(doc['files'])} drives in {out}")
    click.echo("")
    slew = lim["max_slew_v_per_s"]
    fmax = lim["max_freq_hz"]
    click.echo(
        f"{doc['total_duration_s']:.1f} s of drive in total at {doc['fs_hz']:g} Hz; amplifier "
        f"{lim['v_min']:g} to {lim['v_max']:g} V; "
        + ("no slew limit" if slew is None else f"|du/dt| <= {slew:g} V/s")
        + "; "
        + ("no frequency limit" if fmax is None else f"frequencies <= {fmax:g} Hz")
        + "; "
        + (
            f"{doc['ramp_s']:g} s ramps from and to {doc['rest_v']:g} V."
            if doc["ramp_s"]
            else "no ramps."
        )
    )
    jumps = [f["drive"] for f in doc["files"] if f["starts_v"] != doc["rest_v"]]
    if jumps and not doc["ramp_s"]:
        click.echo(
            f"Note: {len(jumps)} drives start away from the rest voltage {doc['rest_v']:g} V "
            f"(e.g. {jumps[0]}); the amplifier jumps there when playback starts. Add --ramp S "
            "for a soft start and stop."
        )
    if doc.get("refine"):
        r = doc["refine"]
        grids = ", ".join(f"{a:g}-{b:g} Hz step {s:g}" for a, b, s in r["dense_hz"])
        click.echo(f"Refined around the resonances of {r['plant']}: {grids}.")
    click.echo("")
    click.echo(f"| {'drive file':<28} | {'duration':>8} | {'serves':<19} | purpose")
    click.echo(f"|{'-' * 30}|{'-' * 10}|{'-' * 21}|---------")
    for f in doc["files"]:
        click.echo(
            f"| {f['drive']:<28} | {f['duration_s']:>6.2f} s | {', '.join(f['models']):<19} "
            f"| {f['purpose']}"
        )
    click.echo("")
    click.echo(
        "Play each <name>.drive.csv, record t, u, y (columns t_s, u_V, y_um) as <name>.csv "
        f"in {out}, then: piezoid pipeline {out} -o RESULTS"
    )
    first = doc["files"][0]
    click.echo(
        f"Preview on a virtual stage: piezoid simulate --drive {out / first['drive']} "
        f"-o {out / first['log']}"
    )
