"""``piezoid fit-hysteresis``: fit a PI, modified PI or rate-dependent PI model to a log."""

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
    SMOOTH_SAMPLES,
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
from piezoid.registry import HYSTERESIS_MODELS


class CreepSpec(click.ParamType):
    """``none``, ``auto`` or a positive count of creep time constants."""

    name = "none|auto|N"

    def convert(self, value: Any, param: Any, ctx: Any) -> str | int:
        if isinstance(value, int) or value in ("none", "auto"):
            return value
        try:
            n = int(value)
        except (TypeError, ValueError):
            self.fail(f"must be none, auto or a count >= 1, got {value!r}", param, ctx)
        if n < 0:
            self.fail(f"must be none, auto or a count >= 1, got {n}", param, ctx)
        return "none" if n == 0 else n


#: ``--creep`` help, shared with compare-hysteresis.
CREEP_HELP = (
    "Creep lags identified with the weights (pi, mpi, rdpi): none, auto (time constants "
    "log-spaced 3 per decade from max(10 ms, 5 T) to min(10 s, log length / 3), those the "
    "log has slow content for), or N log-spaced over that range. The creep operator is a "
    "bank of first-order lags of the input with weights >= 0: linear in the weights, so it "
    "is fitted in the same bounded least squares, and the inverse stays exact."
)


@click.command("fit-hysteresis")
@click.argument("log_path", metavar="LOG", type=click.Path(dir_okay=False))
@click.option(
    "--model",
    type=click.Choice(list(HYSTERESIS_MODELS)),
    default="pi",
    show_default=True,
    help="pi: classical PI (the PI + ISMC paper); mpi: modified PI with dead zones "
    "(Zareinejad et al. 2009); rdpi: rate-dependent PI (Zhu et al. 2024); tdnn: time-delay "
    "neural network (del Rio et al. 2025).",
)
@click.option("--delays", type=int, default=25, show_default=True, help="TDNN input delays.")
@click.option("--hidden", type=int, default=10, show_default=True, help="TDNN tanh neurons.")
@click.option("--epochs", type=int, default=1000, show_default=True, help="TDNN epoch limit.")
@seed_option("Seed of the TDNN initialisation and of the bootstrap resampling.")
@click.option(
    "--division",
    type=click.Choice(["contiguous", "random"]),
    default="contiguous",
    show_default=True,
    help="TDNN 70/15/15 train/validation/test division.",
)
@click.option(
    "--memory-operators",
    type=int,
    default=0,
    show_default=True,
    help="TDNN: play-operator outputs added as inputs (memory beyond the delay line).",
)
@click.option("--operators", type=int, help="Play operators (default pi 10, mpi 25, rdpi 10).")
@click.option("--deadzones", type=int, default=15, show_default=True, help="Dead zones (mpi).")
@click.option(
    "--direction",
    type=click.Choice(["forward", "inverse", "both"]),
    default="forward",
    show_default=True,
    help="forward: V -> um; inverse: um -> V (the compensator).",
)
@click.option(
    "--smooth",
    type=SMOOTH_SAMPLES,
    help="Gaussian smoothing of the displacement [samples] (default: 2 for the inverse rdpi, "
    "whose input is differentiated; 0 otherwise).",
)
@click.option("--train-range", help="Fit on T0:T1 [s] of the log only.")
@click.option(
    "--initial",
    type=click.Choice(["zero", "periodic"]),
    default="zero",
    show_default=True,
    help="Initial operator states (pi, mpi).",
)
@click.option(
    "--refine/--no-refine", default=True, show_default=True, help="Output-error refinement (mpi)."
)
@click.option(
    "--validate",
    "validate_paths",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="Held-out log (repeatable).",
)
@click.option("--creep", type=CreepSpec(), default="none", show_default=True, help=CREEP_HELP)
@click.option(
    "--bootstrap",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Bootstrap replicates for parameter intervals (residual moving-block bootstrap: "
    "the input and so every operator state are kept, the residuals are resampled in blocks "
    "that keep their correlation); tdnn: an ensemble of N seeds giving a prediction band. "
    "Uses --seed.",
)
@level_option
@click.option(
    "--score-all",
    is_flag=True,
    help="Score held-out logs from their first sample (default: from where the input has "
    "visited its minimum and maximum, so the unknown initial state no longer matters).",
)
@click.option("--plot", type=click.Path(dir_okay=False), help="Write loop plots (PNG).")
@click.option(
    "--accept-poor-fit",
    is_flag=True,
    help="Write the artifact (reason in its warnings) even when the training R² is below 0.5.",
)
@log_options
@jobs_option
@output_option()
@json_option
@progress_option
@recordable("fit-hysteresis")
@click.pass_context
def fit_hysteresis_cmd(ctx: click.Context, log_path: str, **opts: Any) -> None:
    """Fit a hysteresis model to LOG and write a hysteresis-model artifact.

    Prints RMSE and max error (absolute and in % of the output span) and R² on the
    training data and on each --validate log.
    """
    directions = ["forward", "inverse"] if opts["direction"] == "both" else [opts["direction"]]
    all_channels = opts["channel"] == "all"

    def outputs_for(ch: str | None) -> dict[str, str]:
        base = tagged_path(opts["output"], ch) if ch else opts["output"]
        outs = {directions[0]: base}
        if len(directions) == 2:
            outs["inverse"] = tagged_path(base, "inverse")
        return outs

    from piezoid.checks import check_positive

    for key, name in (("operators", "--operators"), ("deadzones", "--deadzones")):
        check_positive(opts[key], name)
    for key, name in (("delays", "--delays"), ("hidden", "--hidden"), ("epochs", "--epochs")):
        check_positive(opts[key], name)
    inputs = [log_path, *opts["validate_paths"]]
    if not all_channels:
        check_outputs(
            *outputs_for(None).values(), opts["plot"], overwrite=opts["overwrite"], inputs=inputs
        )
    train_range = parse_range(opts["train_range"], "--train-range")

    from piezoid.api import fit_hysteresis_all

    log = read_log_from_options(log_path, opts)
    if all_channels:
        check_outputs(
            *[p for ch in channel_names(log, "all") for p in outputs_for(ch).values()],
            opts["plot"],
            overwrite=opts["overwrite"],
            inputs=inputs,
        )
    held_all = [read_log_from_options(p, opts) for p in opts["validate_paths"]]
    done = fit_hysteresis_all(
        log,
        opts["model"],
        opts["direction"],
        channel="all" if all_channels else None,
        validate=held_all,
        train_range=train_range,
        n_operators=opts["operators"],
        n_deadzones=opts["deadzones"],
        smooth_sigma=opts["smooth"],
        initial=opts["initial"],
        refine=opts["refine"],
        tdnn={k: opts[k] for k in ("delays", "hidden", "epochs", "division", "memory_operators")},
        creep=opts["creep"],
        bootstrap=opts["bootstrap"],
        level=opts["level"],
        seed=opts["seed"],
        score_all=opts["score_all"],
        accept_poor_fit=opts["accept_poor_fit"],
        progress=_progress(opts["epochs"]),
        report=lambda message: note(ctx, message),
        outputs=outputs_for,
        jobs=opts["jobs"],
        on_channel_error=channel_error,
    )
    if opts["plot"]:
        first = next(iter(done.values()))
        _plot(opts["plot"], first)
    if opts["as_json"]:
        echo_json(
            {
                "model": opts["model"],
                "results": [
                    _json_entry(fit, outputs_for(ch)[fit.direction], ch)
                    for ch, fits in done.items()
                    for fit in fits
                ],
            }
        )
        return
    if len(done) == 1:
        ch, fits = next(iter(done.items()))
        for fit in fits:
            _table(fit, outputs_for(ch)[fit.direction])
        return
    names = [str(c) for c in done]
    for k, direction in enumerate(directions):
        unit = "um" if direction == "forward" else "V"
        per = [fits[k] for fits in done.values()]
        rows = [
            ("train RMSE", [f.metrics["train"]["rmse"] for f in per]),
            ("train max", [f.metrics["train"]["max_error"] for f in per]),
        ]
        for i, v in enumerate(per[0].metrics["validation"]):
            rows.append(
                (f"{v['file']} RMSE", [f.metrics["validation"][i]["metrics"]["rmse"] for f in per])
            )
        if all(key in per[0].fit.params for key in RATE_PARAMS):
            for key in RATE_PARAMS:
                rows.append((key, [f.fit.params[key] for f in per]))
        column_table(
            f"{opts['model']} {direction} models [{unit}], one column per actuator", rows, names
        )
        for ch in done:
            click.echo(f"  {ch}: {outputs_for(ch)[direction]}")


#: Rate-dependent PI coefficients shown per actuator (Zhu et al., Actuators 2024).
RATE_PARAMS = ("c1", "c2", "c3", "c4")


def _json_entry(fit: Any, output: str, channel: str | None) -> dict[str, Any]:
    return {
        "output": output,
        "direction": fit.direction,
        "channel": channel,
        "metrics": fit.metrics,
        "fit": fit.fit.info,
        "uncertainty": fit.doc.get("uncertainty"),
    }


def _progress(epochs: int) -> Any:
    """TDNN epochs as a counted stage of the command's progress (shown per --progress)."""
    from piezoid import progress

    def show(epoch: int, mse: float, mu: float) -> None:
        progress.advance("TDNN training epochs (stops early on validation)", epoch, epochs)

    return show


def _table(result: Any, output: str) -> None:
    fit, train = result.fit, result.train_log
    metrics = result.metrics
    unit = "um" if fit.direction == "forward" else "V"
    click.echo(f"{fit.model_name} {fit.direction} model -> {output}")
    click.echo(
        f"  {'data':<24} {'RMSE':>9} {'max':>9} {'RMSE%':>7} {'max%':>7} {'R2':>8}   [{unit}]"
    )
    rows = [(f"train ({train.source})", metrics["train"])]
    rows += [(v["file"], v["metrics"]) for v in metrics["validation"]]
    for name, m in rows:
        click.echo(
            f"  {name[:24]:<24} {m['rmse']:9.4g} {m['max_error']:9.4g} {m['rmse_pct']:7.3f} "
            f"{m['max_error_pct']:7.3f} {m['r2']:8.5f}"
        )
    for v in metrics["validation"]:
        click.echo(f"  {v['file']}: scored from t = {v['scored_from_s']:.6g} s")
    if "training" in fit.info:  # a neural network's training record
        tr = fit.info["training"]
        click.echo(
            f"  {tr['epochs']} epochs, best validation at epoch {tr['best_epoch']}: "
            f"{tr['stop_reason']}"
        )
    p = fit.params
    if all(key in p for key in RATE_PARAMS):
        click.echo(
            f"  c1 {p['c1']:.4g}  c2 {p['c2']:.4g}  c3 {p['c3']:.4g} s  "
            f"c4 {p['c4']:.4g} s  c0 {p['c0']:.4g}"
        )
        click.echo("  d " + " ".join(f"{d:.4g}" for d in p["d"]))
    creep = _creep_params(fit.params)
    if creep is not None and not any(creep["weights"]):
        taus = ", ".join(f"{t:.3g}" for t in creep["time_constants_s"])
        click.echo(
            f"  creep: none found: all {len(creep['weights'])} lags (tau {taus} s) fitted "
            "with weight 0"
        )
    elif creep is not None:
        taus = ", ".join(f"{t:.3g}" for t in creep["time_constants_s"])
        click.echo(
            f"  creep: {len(creep['weights'])} lags (tau {taus} s), dominant tau "
            f"{creep['dominant_time_constant_s']:.3g} s (approximate: located between bank points)"
        )
    elif "creep" in fit.info:
        click.echo("  creep: none fitted")
    if result.doc.get("uncertainty"):
        _intervals(result.doc["uncertainty"])


def _creep_params(params: dict[str, Any]) -> dict[str, Any] | None:
    return params.get("creep") or params.get("play", {}).get("creep")


def _intervals(unc: dict[str, Any]) -> None:
    """One line per bootstrap interval (vectors element by element, compactly)."""
    pct = 100 * unc["level"]
    if unc["method"] == "seed-ensemble":
        band = unc["prediction_band"]
        click.echo(
            f"  {pct:.0f} % band of {unc['n']} networks on {band['file']}: mean width "
            f"{band['mean_width']:.4g}, max {band['max_width']:.4g}; "
            f"{100 * band['share_of_target_inside']:.0f} % of the target inside"
        )
        return
    click.echo(
        f"  {pct:.0f} % bootstrap intervals ({unc['n']} replicates, residual blocks of "
        f"{unc['block_length_samples']} samples):"
    )
    for name, iv in unc["params"].items():
        lo, hi = iv["low"], iv["high"]
        if isinstance(lo, list):
            cells = " ".join(f"[{a:.3g}, {b:.3g}]" for a, b in zip(lo, hi, strict=True))
        else:
            cells = f"[{lo:.4g}, {hi:.4g}]"
        click.echo(f"    {name}: {cells}")


def _plot(path: str, fits: list[Any]) -> None:
    """Loop plots of the first direction's model on the training and held-out logs."""
    from piezoid.artifacts import write_atomic
    from piezoid.hysteresis.fitting import io_for
    from piezoid.validate.plots import figure_png, plot_hysteresis_fits

    fit = fits[0].fit
    panels = []
    for lg in [fits[0].train_log, *fits[0].held_out]:
        x, target = io_for(lg, fit.direction, float(fit.info.get("smooth_sigma_samples", 0.0)))
        panels.append((lg.source, x, target, fit.predictor.predict(x, lg.dt)))
    fwd = fit.direction == "forward"
    fig = plot_hysteresis_fits(
        panels,
        x_label="voltage [V]" if fwd else "displacement [um]",
        y_label="displacement [um]" if fwd else "voltage [V]",
    )
    write_atomic(path, figure_png(fig))
