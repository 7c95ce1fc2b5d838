"""``piezoid design-controller``: gains, discretised forms and checks from a plant model."""

from __future__ import annotations

from typing import Any

import click

from piezoid.cli.channels import channel_error, column_table, tagged_path
from piezoid.cli.options import (
    PERIOD_S,
    SAMPLE_PERIOD,
    check_outputs,
    echo_json,
    frf_options,
    json_option,
    note,
    output_option,
)
from piezoid.cli.progress import progress_option
from piezoid.cli.record import recordable
from piezoid.registry import DESIGN_METHODS

METHODS = tuple(DESIGN_METHODS)


@click.command("design-controller")
@click.argument(
    "plant_paths",
    metavar="PLANT.json [PLANT2.json ...]",
    nargs=-1,
    required=True,
    type=click.Path(dir_okay=False),
)
@click.option(
    "--method",
    type=click.Choice([*METHODS, "all"]),
    default="pavpf",
    show_default=True,
    help="Design method; all writes NAME.<method>.json for each.",
)
@click.option("--wb", type=float, help="Butterworth radius omega_b [rad/s] (pavpf, pvpf).")
@click.option("--ts", type=SAMPLE_PERIOD, help="Sample period [s] (default: the plant log's).")
@click.option(
    "--discretise",
    type=click.Choice(["tustin", "zoh"]),
    default="tustin",
    show_default=True,
    help="How the continuous controller becomes a difference equation at --ts: tustin "
    "(bilinear, keeps the frequency response up to Nyquist) or zoh (zero-order hold).",
)
@click.option(
    "--period", type=PERIOD_S, default=0.2, show_default=True, help="Reference period [s] (rc)."
)
@click.option("--vmin", type=float, default=0.0, show_default=True, help="Amplifier minimum [V].")
@click.option("--vmax", type=float, default=150.0, show_default=True, help="Amplifier maximum [V].")
@click.option(
    "--hysteresis",
    type=click.Path(dir_okay=False),
    help="Hysteresis model for the feedforward (multirate).",
)
@click.option(
    "--multirate-n",
    type=int,
    default=10,
    show_default=True,
    help="Feedforward updates per feedback sample.",
)
@click.option(
    "--sensor-lowpass",
    type=float,
    help="Sensor low-pass cut-off [Hz] in the feedback path, part of every margin check "
    "(pid, rc on a type-1 plant).",
)
@click.option(
    "--max-accel", type=float, help="fhan acceleration limit a [um/s^2] (default: from the plant)."
)
@click.option(
    "--max-velocity",
    type=float,
    help="fhan velocity limit [um/s] (type-1 plants; default: half the drive's).",
)
@click.option(
    "--allow-unstable", is_flag=True, help="Write a design that is unstable on the full plant."
)
@click.option(
    "--min-gm",
    type=float,
    default=6.0,
    show_default=True,
    help="Gain margin [dB] a design must keep on the sampled loop with the plant's delay and "
    "on the measured points.",
)
@click.option(
    "--min-pm",
    type=float,
    default=45.0,
    show_default=True,
    help="Phase margin [deg] a design must keep (same loops as --min-gm).",
)
@frf_options("the designs")
@click.option(
    "--allow-low-margins",
    is_flag=True,
    help="Write a design short of --min-gm / --min-pm (the shortfall is in its margins).",
)
@click.option(
    "--bootstrap-plant",
    is_flag=True,
    help="Also design on each bootstrap replicate of the plant (fit-plant --bootstrap N) and "
    "report the spread of the gains, bandwidth and margins (artifact: uncertainty).",
)
@output_option()
@json_option
@progress_option
@recordable("design-controller")
@click.pass_context
def design_controller_cmd(ctx: click.Context, plant_paths: tuple[str, ...], **opts: Any) -> None:
    """Design a controller on PLANT.json and write a controller artifact.

    With several plants (one per actuator, e.g. from fit-plant --channel all), each is
    designed on its own and written to NAME.<channel>.json; the table has one column
    per actuator.

    Gains by the papers' rules; continuous and discretised forms; predicted
    closed-loop poles, bandwidth and margins on the design model and on the full
    identified plant; nonlinear laws checked by closed-loop simulation.
    """
    methods = list(METHODS) if opts["method"] == "all" else [opts["method"]]
    from piezoid.checks import check_positive, check_range_order

    check_range_order(opts["vmin"], opts["vmax"], "--vmin", "--vmax")
    check_positive(opts["wb"], "--wb")
    import math

    for name in ("min_gm", "min_pm"):
        if not math.isfinite(opts[name]):
            raise click.BadParameter(
                "must be a finite number", param_hint=f"--{name.replace('_', '-')}"
            )
    from piezoid.api import design_controller_all, label_plants

    several = len(plant_paths) > 1
    plants = label_plants(plant_paths)
    if "rc" in methods:
        from piezoid.checks import check_rc_period

        for plant in plants.values():  # N = period / Ts, before any design allocates it
            check_rc_period(opts["period"], opts["ts"] if opts["ts"] is not None else plant.dt)

    def outputs_for(label: str) -> dict[str, str]:
        base = tagged_path(opts["output"], label) if several else opts["output"]
        return {m: (tagged_path(base, m) if opts["method"] == "all" else base) for m in methods}

    check_outputs(
        *[p for label in plants for p in outputs_for(label).values()],
        overwrite=opts["overwrite"],
        inputs=[*plant_paths, opts["hysteresis"], opts["frf_path"]],
    )
    done = design_controller_all(
        plants,
        methods,
        ts=opts["ts"],
        omega_b=opts["wb"],
        period_s=opts["period"],
        v_range=(opts["vmin"], opts["vmax"]),
        hysteresis=opts["hysteresis"],
        multirate_n=opts["multirate_n"],
        discretisation=opts["discretise"],
        allow_unstable=opts["allow_unstable"],
        sensor_hz=opts["sensor_lowpass"],
        max_accel=opts["max_accel"],
        max_velocity=opts["max_velocity"],
        bootstrap_plant=opts["bootstrap_plant"],
        min_gain_margin_db=opts["min_gm"],
        min_phase_margin_deg=opts["min_pm"],
        frf=opts["frf_path"],
        frf_carries=opts["frf_carries"],
        allow_low_margins=opts["allow_low_margins"],
        report=lambda message: note(ctx, message),
        outputs=lambda label, m: outputs_for(label)[m],
        on_channel_error=channel_error,
    )
    rows = {
        label: [
            {"method": m, "error": d} if isinstance(d, str) else _row(d.doc, outputs_for(label)[m])
            for m, d in designs.items()
        ]
        for label, designs in done.items()
    }
    if opts["as_json"]:
        if several:
            echo_json({"designs": rows})
        else:
            echo_json({"designs": next(iter(rows.values()))})
        return
    if not several:
        label = next(iter(done))
        plant = plants[label]
        ts = opts["ts"] if opts["ts"] is not None else plant.dt
        _table(rows[label], float(ts))
        return
    for k, m in enumerate(methods):
        per = [r[k] for r in rows.values()]
        if any("error" in r for r in per):
            for label, r in zip(done, per, strict=True):
                if "error" in r:
                    click.echo(f"  {m} {label}: failed: {r['error']}")
            continue
        keys = [g for g, v in per[0]["gains"].items() if isinstance(v, (int, float))]
        table = [(g, [r["gains"].get(g) for r in per]) for g in keys]
        table += [
            ("bandwidth [Hz]", [r["bandwidth_hz"] for r in per]),
            ("stable on full plant", [str(r["stable_on_full_plant"]) for r in per]),
        ]
        column_table(
            f"{m}, one column per actuator (Zhu et al. 2024 Table 3 for pavpf)", table, list(done)
        )
        for label, r in zip(done, per, strict=True):
            click.echo(f"  {label}: {r['output']}")


def _row(body: dict[str, Any], path: str) -> dict[str, Any]:
    from piezoid.design.prediction import Prediction

    pred = Prediction.of(body)
    full = pred.full
    return {
        "method": body["method"],
        "output": path,
        "gains": body["gains"],
        "bandwidth_hz": full.get("bandwidth_hz"),
        "gain_margin_db": full.get("gain_margin_db"),
        "phase_margin_deg": full.get("phase_margin_deg"),
        "stable_on_full_plant": body["stable_on_full_plant"],
        "sampled": full.get("sampled"),
        "measured": pred.measured or None,
        "margins": body.get("margins"),
        "notes": body.get("notes", []),
        "simulation": body["simulation"],
        "uncertainty": body.get("uncertainty"),
    }


def _fmt(v: Any, spec: str = "8.4g") -> str:
    width = int(spec.split(".")[0])
    return "-".rjust(width) if v is None else format(v, spec)


def _table(rows: list[dict[str, Any]], ts: float) -> None:
    click.echo(f"controller designs (Ts = {ts:g} s)")
    click.echo(
        f"  {'method':<13} {'bw [Hz]':>8} {'GM [dB]':>8} {'PM [deg]':>9} {'stable':>7}  gains"
    )
    for r in rows:
        if "error" in r:
            click.echo(f"  {r['method']:<13} failed: {r['error']}")
            continue
        stable = {True: "yes", False: "NO", None: "n/a"}[r["stable_on_full_plant"]]
        gains = ", ".join(
            f"{k} {v:.4g}" for k, v in r["gains"].items() if isinstance(v, (int, float))
        )
        click.echo(
            f"  {r['method']:<13} {_fmt(r['bandwidth_hz'], '8.4g')} "
            f"{_fmt(r['gain_margin_db'], '8.3g')} "
            f"{_fmt(r['phase_margin_deg'], '9.3g')} {stable:>7}  {gains}"
        )
        _margin_lines(r)
        unc = r.get("uncertainty")
        if unc:
            click.echo(
                f"    {100 * unc['level']:.0f} % over {unc['n']} bootstrap plants "
                f"({unc['n_failed']} failed, {unc['n_unstable']} unstable on their plant):"
            )
            for name, iv in unc["params"].items():
                click.echo(f"      {name:<22} [{iv['low']:.4g}, {iv['high']:.4g}]")


def _margin_lines(r: dict[str, Any]) -> None:
    """The sampled-loop and measured-point margins of a design, beside each other."""
    rows = [("sampled model", r.get("sampled")), ("measured FRF", r.get("measured"))]
    rows = [(k, v) for k, v in rows if v]
    if not rows:
        return
    for label, f in rows:
        extra = ""
        if label == "measured FRF":
            extra = (
                f"; {f['n_points']} points {f['band_hz'][0]:.4g}-{f['band_hz'][1]:.4g} Hz, "
                f"FRF carries {f['frf_carries']}"
            )

        def inf(v: Any) -> str:  # no crossover: an unbounded margin
            return "inf".rjust(6) if v is None else format(v, "6.3g")

        click.echo(
            f"    {label:<14} GM {inf(f['gain_margin_db'])} dB  "
            f"PM {inf(f['phase_margin_deg'])} deg  "
            f"Ms {_fmt(f['sensitivity_peak_db'], '5.3g')} dB  "
            f"{'stable' if f['stable'] else 'UNSTABLE'} ({f['encirclements']} encirclements){extra}"
        )
        for n in f.get("notes", []) if label == "measured FRF" else []:
            click.echo(f"      {n}")
    m = r.get("margins")
    if m:
        verdict = "meets" if m["pass"] else "SHORT of"
        crit = m["criteria"]
        click.echo(
            f"    {verdict} GM >= {crit['min_gain_margin_db']:g} dB, "
            f"PM >= {crit['min_phase_margin_deg']:g} deg"
            + ("" if m["pass"] else f": {'; '.join(m['shortfalls'])}")
        )
