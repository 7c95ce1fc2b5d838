"""``piezoid fit-plant``: frequency response and transfer function from a log or an FRF file."""

from __future__ import annotations

from typing import Any

import click

from piezoid.cli.channels import (
    channel_error,
    channel_names,
    column_table,
    jobs_option,
    tagged_path,
)
from piezoid.cli.options import (
    check_outputs,
    echo_json,
    json_option,
    level_option,
    log_options,
    note,
    output_option,
    parse_range,
    read_log_from_options,
    seed_option,
)
from piezoid.cli.progress import progress_option
from piezoid.cli.record import recordable


@click.command("fit-plant")
@click.argument("path", metavar="LOG", type=click.Path(dir_okay=False))
@click.option(
    "--method",
    type=click.Choice(["auto", "stepped-sine", "correlation", "broadband", "frf"]),
    default="auto",
    show_default=True,
    help="FRF estimator; auto: frf for an FRF file, stepped-sine when the log has "
    "frequency_hz, else broadband (H1).",
)
@click.option("--nb", type=int, default=2, show_default=True, help="Numerator degree.")
@click.option("--na", type=int, default=3, show_default=True, help="Denominator degree.")
@click.option(
    "--iter", "max_iter", type=int, default=50, show_default=True, help="Gauss-Newton iterations."
)
@click.option(
    "--tol", type=float, default=1e-8, show_default=True, help="Relative step tolerance [-]."
)
@click.option(
    "--weights",
    type=click.Choice(["auto", "ones", "coherence", "inv-mag2"]),
    default="auto",
    show_default=True,
    help="Fit weights; auto: coherence for broadband, ones otherwise.",
)
@click.option(
    "--band",
    help="Fit only F0:F1 [Hz] (the full-range fit is one more start: never worse on the band).",
)
@click.option(
    "--delay",
    default="none",
    show_default=True,
    help="Dead time of B(s)/A(s)·e^(-sτ): none, auto (fitted jointly) or SECONDS.",
)
@click.option(
    "--settle",
    type=float,
    default=2.0,
    show_default=True,
    help="Settling time dropped at the start of each stepped-sine segment [periods].",
)
@click.option("--allow-unstable", is_flag=True, help="Keep a model with right-half-plane poles.")
@click.option(
    "--allow-fast-poles",
    is_flag=True,
    help="Keep a model with poles above 10 x the highest measured frequency (the data do "
    "not determine them; refused without this flag or --accept-poor-fit).",
)
@click.option("--frf-out", type=click.Path(dir_okay=False), help="Also write the FRF as CSV.")
@click.option("--plot", type=click.Path(dir_okay=False), help="Write a Bode plot (PNG).")
@click.option(
    "--accept-poor-fit",
    is_flag=True,
    help="Write the artifact (reason in its warnings) even when the fit explains nothing: "
    "relative error > 0.5, or coherence < 0.5 at 90 % or more of the frequencies (no usable "
    "excitation).",
)
@click.option(
    "--bootstrap",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Bootstrap replicates: residual bootstrap on the FRF (relative residuals; blocks of "
    "neighbouring bins for broadband H1), intervals in the artifact's uncertainty.",
)
@level_option
@seed_option("Bootstrap seed.")
@log_options
@jobs_option
@output_option()
@json_option
@progress_option
@recordable("fit-plant")
@click.pass_context
def fit_plant_cmd(ctx: click.Context, path: str, **opts: Any) -> None:
    """Estimate the FRF of LOG (or read an FRF CSV) and fit B(s)/A(s), invfreqs-style.

    Prints the transfer function, poles, resonances, DC gain, fit error and the
    reduced models; writes a plant-model artifact.
    """
    from piezoid.checks import check_positive, plant_order_problem
    from piezoid.errors import OptionError

    order = plant_order_problem(opts["nb"], opts["na"])
    if order:
        raise OptionError(order)
    check_positive(opts["tol"], "--tol")
    check_positive(opts["max_iter"], "--iter")
    check_positive(opts["settle"], "--settle", allow_zero=True)
    all_channels = opts["channel"] == "all"
    if not all_channels:
        check_outputs(
            opts["output"],
            opts["frf_out"],
            opts["plot"],
            overwrite=opts["overwrite"],
            inputs=[path],
        )
    band = parse_range(opts["band"], "--band")
    _parse_delay(opts["delay"])

    from piezoid.api import fit_plant_all
    from piezoid.plant.frfio import is_frf_file

    is_frf = opts["method"] == "frf" or (opts["method"] == "auto" and is_frf_file(path))
    if is_frf:
        if all_channels:
            raise click.UsageError("--channel all needs a log, not an FRF file")
        source: Any = path
        channels: list[str | None] = [None]
    else:
        source = read_log_from_options(path, opts)
        channels = channel_names(source, opts["channel"])
        from piezoid.checks import check_band_in_log

        check_band_in_log(band, source.fs, source.duration)

    def paths_for(ch: str | None) -> dict[str, str | None]:
        return {
            k: tagged_path(opts[k], ch) if (opts[k] and ch) else opts[k]
            for k in ("output", "frf_out", "plot")
        }

    if all_channels:
        check_outputs(
            *[p for ch in channels for p in paths_for(ch).values()],
            overwrite=opts["overwrite"],
            inputs=[path],
        )
    done = fit_plant_all(
        source,
        opts["nb"],
        opts["na"],
        channel="all" if all_channels else None,
        method=opts["method"],
        weights=opts["weights"],
        band_hz=band,
        settle_cycles=opts["settle"],
        max_iter=opts["max_iter"],
        tol=opts["tol"],
        allow_unstable=opts["allow_unstable"],
        allow_fast_poles=opts["allow_fast_poles"],
        delay=opts["delay"],
        bootstrap=opts["bootstrap"],
        level=opts["level"],
        seed=opts["seed"],
        accept_poor_fit=opts["accept_poor_fit"],
        report=lambda message: note(ctx, message),
        outputs=paths_for,
        jobs=opts["jobs"],
        on_channel_error=channel_error,
        name=path,
    )
    if opts["as_json"]:
        entries = [_json_entry(ch, d.doc, paths_for(ch)["output"]) for ch, d in done.items()]
        echo_json(entries[0] if len(entries) == 1 else {"plants": entries})
        return
    if len(done) == 1:
        ch, d = next(iter(done.items()))
        _print(d.doc, paths_for(ch)["output"], d.fit.frf)
        return
    _print_columns({ch: (d.doc, paths_for(ch)["output"]) for ch, d in done.items()})


def _parse_delay(text: str) -> float | str | None:
    """``--delay``: none, auto, or a number of seconds (finite, >= 0)."""
    from piezoid.api import parse_delay
    from piezoid.errors import ParameterError

    try:
        return parse_delay(text)
    except ParameterError as exc:
        raise click.BadParameter(str(exc).removeprefix("delay "), param_hint="--delay") from None


def _json_entry(ch: str | None, doc: dict[str, Any], output: str | None) -> dict[str, Any]:
    return {
        "channel": ch,
        "output": output,
        "tf": doc["tf"],
        "poles": doc["poles"],
        "resonances": doc["resonances"],
        "dc_gain": doc["dc_gain"],
        "gain_limit": doc["gain_limit"],
        "reduced": doc["reduced"],
        "diagnostics": {k: v for k, v in doc["diagnostics"].items() if "per_point" not in k},
    }


def _print_columns(done: dict[str | None, tuple[dict[str, Any], str | None]]) -> None:
    names = [str(c) for c in done]
    docs = [doc for doc, _ in done.values()]

    def red(key: str, field: str) -> list[Any]:
        return [doc["reduced"][key].get(field, "-") for doc in docs]

    rows = [
        ("resonance [Hz]", red("second_order", "freq_hz")),
        ("xi_m", red("second_order", "xi_m")),
        ("DC gain", [doc["dc_gain"] for doc in docs]),
        ("Gamma", red("third_order", "gamma")),
        ("b2", red("third_order", "b2")),
        ("b1", red("third_order", "b1")),
        ("b0", red("third_order", "b0")),
        ("delta", red("second_order", "delta")),
        ("2 xi_m w_m", red("second_order", "two_xi_omega")),
        ("w_m^2", red("second_order", "omega_m2")),
        ("relative fit error", [doc["diagnostics"]["rel_error"] for doc in docs]),
    ]
    column_table("plants, one column per actuator (Zhu et al. 2024 Tables 2 and 4)", rows, names)
    for ch, (_, out) in done.items():
        click.echo(f"  {ch}: {out}")


def _poly(c: list[float]) -> str:
    n = len(c) - 1
    terms = []
    for k, v in enumerate(c):
        p = n - k
        s = "" if p == 0 else ("s" if p == 1 else f"s^{p}")
        terms.append(f"{v:.6g}{' ' + s if s else ''}")
    return " + ".join(terms).replace("+ -", "- ")


def _print(doc: dict[str, Any], out: str | None, frf: Any) -> None:
    d = doc["diagnostics"]
    click.echo(
        f"plant ({doc['method']}, {frf.freq_hz.size} points, "
        f"{frf.freq_hz[0]:.4g}-{frf.freq_hz[-1]:.4g} Hz) -> {out}"
    )
    tau = doc["tf"].get("delay_s", 0.0)
    dead = f" · exp(-s·{tau:.6g})" if tau else ""
    click.echo(f"  G(s) = ({_poly(doc['tf']['num'])}) / ({_poly(doc['tf']['den'])}){dead}")
    if tau:
        click.echo(f"  dead time {1e6 * tau:.4g} µs (fitted with B and A; s in rad/s)")
    click.echo(f"  {'pole':>28} {'wn [rad/s]':>12} {'zeta':>8} {'f [Hz]':>9}")
    for p in doc["poles"]:
        val = f"{p['re']:.6g}" + (f" ± j{abs(p['im']):.6g}" if p["im"] else "")
        click.echo(f"  {val:>28} {p['omega_n']:12.6g} {p['zeta']:8.4f} {p['freq_hz']:9.4g}")
    dc = "integrator" if doc["integrator"] else f"{doc['dc_gain']:.6g}"
    gl = "none" if doc["gain_limit"] is None else f"{doc['gain_limit']:.4g}"
    click.echo(f"  DC gain {dc}; root-locus gain limit {gl}")
    click.echo(
        f"  fit: relative error {d['rel_error']:.4g}, magnitude {d['mag_db_rms']:.3g} dB rms, "
        f"phase {d['phase_deg_rms']:.3g} deg rms; {d['iterations']} iterations ({d['stop_reason']})"
    )
    _print_fit_errors(d)
    r3, r2, r1 = (doc["reduced"][k] for k in ("third_order", "second_order", "first_order"))
    if "error" not in r3:
        click.echo(
            f"  third order: Gamma {r3['gamma']:.4g}, b2 {r3['b2']:.4g}, "
            f"b1 {r3['b1']:.4g}, b0 {r3['b0']:.4g}"
        )
    if "error" not in r2:
        click.echo(
            f"  second order: delta {r2['delta']:.4g}, 2 xi_m w_m {r2['two_xi_omega']:.4g}, "
            f"w_m^2 {r2['omega_m2']:.4g} (f {r2['freq_hz']:.4g} Hz, xi {r2['xi_m']:.4g})"
        )
    if "error" not in r1:
        click.echo(f"  first order: K {r1['K']:.4g}, T {1e3 * r1['T']:.4g} ms")
    unc = doc.get("uncertainty")
    if unc:
        click.echo(
            f"  {100 * unc['level']:.0f} % bootstrap intervals ({unc['n']} replicates, "
            f"{unc['n_failed']} failed):"
        )
        for name in ("resonances.freq_hz", "resonances.zeta", "dc_gain", "poles.re"):
            iv = unc["params"].get(name)
            if iv is None:
                continue
            lo, hi = (v if isinstance(v, list) else [v] for v in (iv["low"], iv["high"]))
            cells = " ".join(f"[{a:.4g}, {b:.4g}]" for a, b in zip(lo, hi, strict=True))
            click.echo(f"    {name}: {cells}")


def _print_fit_errors(d: dict[str, Any]) -> None:
    """Pointwise errors, per band, and the DC gain against the lowest measured points."""
    pw = d.get("pointwise")
    if not pw or not pw.get("n"):
        return
    click.echo(
        f"  pointwise: relative error {pw['rel_error_rms']:.3g} rms, max {pw['rel_error_max']:.3g} "
        f"at {pw['rel_error_max_hz']:.4g} Hz"
    )
    click.echo(f"    {'band':<28} {'points':>6} {'rel rms':>8} {'rel max':>8} {'at [Hz]':>9} "
               f"{'dB rms':>7} {'deg rms':>8}")  # fmt: skip
    for b in d.get("bands", []):
        click.echo(
            f"    {b['band']:<28} {b['n']:6d} {b['rel_error_rms']:8.3g} {b['rel_error_max']:8.3g} "
            f"{b['rel_error_max_hz']:9.4g} {b['mag_db_rms']:7.3g} {b['phase_deg_rms']:8.3g}"
        )
    dc = d.get("dc")
    if dc and dc.get("dc_gain") is not None:
        lows = ", ".join(f"{f:.3g}" for f in dc["lowest_hz"])
        click.echo(
            f"  DC gain {dc['dc_gain']:.4g}; measured |h| {dc['measured_mag']:.4g} at the lowest "
            f"points ({lows} Hz), the model {dc['model_mag']:.4g} there (x{dc['ratio']:.3g})"
        )
    for name, r in d.get("reductions", {}).items():
        click.echo(
            f"  {name.replace('_', '-')} reduction vs measured |h|: {r['max_db']:.3g} dB max at "
            f"{r['at_hz']:.4g} Hz, {r['rms_db']:.3g} dB rms ({r['band_hz'][0]:.4g}-"
            f"{r['band_hz'][1]:.4g} Hz)"
        )
