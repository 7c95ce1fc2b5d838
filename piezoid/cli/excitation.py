"""``piezoid excitation``: drive files for a real bench, one signal or a whole plan."""

from __future__ import annotations

import json
import shlex
from pathlib import Path
from typing import Any

import click

from piezoid.cli.options import check_outputs, echo_json, json_option, note
from piezoid.cli.simulate import _given, signal_options, signal_spec

_COMMENT_COLUMNS = (
    "t_s: time [s]; u_V: command voltage [V] (17 significant digits); "
    "frequency_hz: stepped-sine segment [Hz], 0 on ramps"
)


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
    from piezoid.data import write_log
    from piezoid.excitation import apply_limits, drive_columns, max_slew

    out = str(opts["output"])
    check_outputs(out, overwrite=bool(opts["overwrite"]))
    low = limits.v_min if opts["low"] is None else float(opts["low"])
    high = limits.v_max if opts["high"] is None else float(opts["high"])
    spec = signal_spec(opts, low, high)
    drive = apply_limits(
        spec, limits, limit=bool(opts["limit"]), rest_v=rest, ramp_s=float(opts["ramp"])
    )
    cols, fmt = drive_columns(drive)
    write_log(out, cols, fmt, comments=_comments(f"piezoid excitation {_recipe(ctx)}", drive))
    for a in drive.adjustments:
        note(ctx, f"limited: {a}")
    slew = max_slew(drive.u, drive.fs_hz)
    summary = {
        "output": out,
        "signal": spec.name,
        "n": int(drive.t.size),
        "fs_hz": drive.fs_hz,
        "duration_s": drive.duration_s,
        "range_v": [float(drive.u.min()), float(drive.u.max())],
        "max_slew_v_per_s": slew,
        "adjustments": list(drive.adjustments),
        "params": drive.params,
    }
    if opts["as_json"]:
        echo_json(summary)
        return
    click.echo(
        f"wrote {out}: {spec.name}, {drive.t.size} samples at {drive.fs_hz:g} Hz "
        f"({drive.duration_s:.4g} s), {drive.u.min():.4g} to {drive.u.max():.4g} V, "
        f"max |du/dt| {slew:.6g} V/s"
    )


def _comments(first: str, drive: Any) -> list[str]:
    from piezoid.excitation import max_slew

    lines = [
        first,
        f"fs {drive.fs_hz!r} Hz; {drive.t.size} samples ({drive.duration_s:.6g} s); "
        f"u {drive.u.min():.6g} to {drive.u.max():.6g} V; "
        f"max |du/dt| {max_slew(drive.u, drive.fs_hz):.6g} V/s",
        _COMMENT_COLUMNS,
    ]
    return lines + [f"limited: {a}" for a in drive.adjustments]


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


def _fmt(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        if value and isinstance(value[0], (list, tuple)):
            return ",".join(":".join(_fmt(v) for v in d) for d in value)
        sep = ":" if len(value) == 2 and not isinstance(value, list) else ","
        return sep.join(_fmt(v) for v in value)
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


def _item_command(item: Any, opts: dict[str, Any], limits: Any, rest: float) -> str:
    """A ``piezoid excitation`` command that makes this plan file on its own."""
    parts = ["piezoid", "excitation"]
    for key, value in item.options.items():
        flag = {"band": "--band", "n": "--n"}.get(key, f"--{key}")
        parts += [flag, _fmt(value)]
    parts += ["--fs", _fmt(float(opts["fs"]))]
    parts += ["--vmin", _fmt(limits.v_min), "--vmax", _fmt(limits.v_max)]
    if limits.max_slew_v_per_s is not None:
        parts += ["--max-slew", _fmt(limits.max_slew_v_per_s)]
    if limits.max_freq_hz is not None:
        parts += ["--max-freq", _fmt(limits.max_freq_hz)]
    if opts["limit"]:
        parts.append("--limit")
    if float(opts["ramp"]) > 0:
        parts += ["--ramp", _fmt(float(opts["ramp"])), "--rest", _fmt(rest)]
    return " ".join(shlex.quote(p) for p in parts)


def _resonances(path: str, fs_hz: float) -> tuple[list[float], str]:
    """Lightly damped resonances [Hz] of a plant artifact, below 0.4 fs, and its sha256."""
    import hashlib

    from piezoid.artifacts import load_artifact
    from piezoid.errors import ArtifactError

    doc = load_artifact(path, "plant-model")
    res = doc.get("resonances") or []
    freqs = sorted(
        float(r["freq_hz"])
        for r in res
        if isinstance(r, dict)
        and float(r.get("zeta", 1.0)) < 0.3
        and 0 < r["freq_hz"] < 0.4 * fs_hz
    )
    if not freqs:
        raise ArtifactError(
            f"{Path(path).name}: no lightly damped resonance (zeta < 0.3) below 0.4 fs = "
            f"{0.4 * fs_hz:g} Hz to refine around"
        )
    return freqs, hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _write_plan(ctx: click.Context, opts: dict[str, Any], limits: Any, rest: float) -> None:
    from piezoid.artifacts import write_atomic
    from piezoid.data import write_log
    from piezoid.errors import OutputExistsError, ParameterError
    from piezoid.excitation import (
        apply_limits,
        dense_grid,
        drive_columns,
        identification_plan,
        plan_document,
    )

    shaped = [
        n
        for n in (
            "signal",
            "freq",
            "freqs",
            "grid",
            "n_freqs",
            "duration",
            "low",
            "high",
            "decay",
            "band",
            "levels",
            "hold",
            "seed",
            "dense",
        )
        if _given(ctx, n)
    ]
    if shaped:
        flag = "--" + shaped[0].replace("n_freqs", "n")
        raise click.UsageError(f"{flag} shapes a single --signal; a plan chooses its own signals")
    out = Path(str(opts["output"]))
    if out.exists() and not out.is_dir():
        raise click.UsageError(f"{out} exists and is not a directory (a plan needs one)")
    fs = float(opts["fs"])
    refine = None
    dense: list[tuple[float, float, float]] = []
    if opts["refine"]:
        freqs, sha = _resonances(str(opts["refine"]), fs)
        dense = [dense_grid(f, fs) for f in freqs]
        refine = {
            "plant": Path(str(opts["refine"])).name,
            "sha256": sha,
            "resonances_hz": freqs,
            "dense_hz": [list(d) for d in dense],
        }
    items = identification_plan(fs, limits, quick=bool(opts["quick"]), dense=dense)
    paths = [out / f"{it.stem}.drive.csv" for it in items] + [out / "plan.json"]
    if out.is_dir():
        check_outputs(
            *[str(p) for p in paths], overwrite=bool(opts["overwrite"]), inputs=[opts["refine"]]
        )
    elif not out.parent.is_dir() and str(out.parent):
        raise OutputExistsError(f"{out}: directory {out.parent} does not exist")
    drives = []
    for it in items:
        try:
            drives.append(
                apply_limits(
                    it.spec,
                    limits,
                    limit=bool(opts["limit"]),
                    rest_v=rest,
                    ramp_s=float(opts["ramp"]),
                )
            )
        except ParameterError as exc:
            raise ParameterError(f"plan file {it.stem}.drive.csv: {exc}") from None
    commands = [_item_command(it, opts, limits, rest) for it in items]
    doc = plan_document(
        str(opts["plan"]),
        items,
        drives,
        limits=limits,
        rest_v=rest,
        ramp_s=float(opts["ramp"]),
        commands=commands,
        refine=refine,
    )
    out.mkdir(exist_ok=True)
    for it, dr, cmd in zip(items, drives, commands, strict=True):
        cols, fmt = drive_columns(dr)
        write_log(out / f"{it.stem}.drive.csv", cols, fmt, comments=_comments(cmd, dr))
        for a in dr.adjustments:
            note(ctx, f"limited: {it.stem}: {a}")
    write_atomic(out / "plan.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    if opts["as_json"]:
        echo_json(doc)
        return
    _print_plan(doc, out)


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
