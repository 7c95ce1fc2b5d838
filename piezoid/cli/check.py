"""``piezoid check``: do a stage's controllers still hold on its newest models?"""

from __future__ import annotations

import json
from typing import Any

import click

from piezoid.cli.history import db_read_option
from piezoid.cli.options import echo_json, json_option


def _channel_of(doc: dict[str, Any]) -> str:
    from piezoid.db.record import _channel

    return _channel(doc) or ""


@click.command("check")
@db_read_option
@click.option("--stage", "stage", required=True, help="The stage's name in the database.")
@click.option(
    "--controllers-run",
    type=int,
    help="Check the controllers of this run (default: the newest run that designed any).",
)
@click.option(
    "--min-gain-margin",
    type=float,
    default=6.0,
    show_default=True,
    help="Least gain margin [dB] on the newest plant.",
)
@click.option(
    "--min-phase-margin",
    type=float,
    default=30.0,
    show_default=True,
    help="Least phase margin [deg] on the newest plant.",
)
@click.option(
    "--max-ff-error",
    type=click.FloatRange(min=0),
    default=5.0,
    show_default=True,
    help="Largest RMS error [% of stroke] of the feedforward (inverse model in use) on the "
    "newest forward hysteresis model.",
)
@json_option
@click.pass_context
def check_cmd(ctx: click.Context, **opts: Any) -> None:
    """Re-evaluate a stage's current controllers on its newest plant and hysteresis model.

    The controllers in use are those of the newest run that designed any (or
    --controllers-run); each linear loop is analysed on the newest plant (stability
    continuous and sampled, gain and phase margins) and the feedforward (inverse
    hysteresis model) is run through the newest forward model. Exit 3 when a criterion no longer
    holds, naming it. The feedforward in use is the newest inverse model recorded up
    to the controllers' run.
    """
    from piezoid.db.check import feedforward_error_pct, recheck_controller
    from piezoid.db.engine import open_db
    from piezoid.db.queries import newest_artifacts
    from piezoid.errors import AcceptanceError, DatabaseError

    stage = opts["stage"]
    engine = open_db(opts["db"], create=False)
    try:
        plants = newest_artifacts(engine, stage, "plant-model")
        ctrls = newest_artifacts(engine, stage, "controller")
        hyst = newest_artifacts(engine, stage, "hysteresis-model")
    finally:
        engine.dispose()
    if not plants:
        raise DatabaseError(f"stage {stage!r} has no recorded plant in the database")
    if not ctrls:
        raise DatabaseError(f"stage {stage!r} has no recorded controller in the database")
    run_id = opts["controllers_run"] or ctrls[0].run_id
    in_use = [a for a in ctrls if a.run_id == run_id]
    if not in_use:
        raise click.BadParameter(
            f"run {run_id} of stage {stage} designed no controller", param_hint="--controllers-run"
        )
    # newest plant and forward model per channel; the run's inverse models (feedforward)
    newest_plant: dict[str, Any] = {}
    for a in plants:
        doc = json.loads(a.content)
        newest_plant.setdefault(_channel_of(doc), (a, doc))
    newest_fwd: dict[str, Any] = {}
    for a in hyst:
        doc = json.loads(a.content)
        if doc.get("direction") == "forward":
            newest_fwd.setdefault(_channel_of(doc), (a, doc))
    results = []
    failures = []
    for a in in_use:
        cdoc = json.loads(a.content)
        ch = _channel_of(cdoc)
        pa, pdoc = newest_plant.get(ch, next(iter(newest_plant.values())))
        res = recheck_controller(
            cdoc,
            pdoc,
            min_gain_margin_db=opts["min_gain_margin"],
            min_phase_margin_deg=opts["min_phase_margin"],
        )
        label = f"{ch}: {res.method}" if ch else res.method
        for f in res.failures:
            failures.append(f"{label}: {f} on the plant of {pa.data_time:%Y-%m-%d}: re-tune")
        results.append((label, res, pa))
    # the feedforward in use: the newest inverse model recorded up to the controllers' run
    in_use_inv: dict[str, Any] = {}
    for a in sorted(hyst, key=lambda x: (x.run_id, x.id), reverse=True):
        if a.run_id > run_id:
            continue
        idoc = json.loads(a.content)
        if idoc.get("direction") == "inverse":
            in_use_inv.setdefault(_channel_of(idoc), idoc)
    ff = []
    for ch, idoc in sorted(in_use_inv.items()):
        if ch not in newest_fwd:
            continue
        fa, fdoc = newest_fwd[ch]
        err = feedforward_error_pct(idoc, fdoc)
        label = f"{ch}: feedforward" if ch else "feedforward"
        ff.append((label, err, fa))
        if err is not None and err > opts["max_ff_error"]:
            failures.append(
                f"{label}: error {err:.3g} % of stroke > {opts['max_ff_error']:g} % on the "
                f"hysteresis model of {fa.data_time:%Y-%m-%d}: re-identify the inverse model"
            )
    if opts["as_json"]:
        echo_json(
            {
                "stage": stage,
                "controllers_run": run_id,
                "controllers": [
                    {
                        "label": label,
                        "plant_run": pa.run_id,
                        "stable": r.stable,
                        "stable_sampled": r.stable_sampled,
                        "gain_margin_db": r.gain_margin_db,
                        "phase_margin_deg": r.phase_margin_deg,
                        "bandwidth_hz": r.bandwidth_hz,
                        "failures": list(r.failures),
                        "skipped": r.skipped,
                    }
                    for label, r, pa in results
                ],
                "feedforward": [
                    {"label": label, "error_pct": e, "hysteresis_run": fa.run_id}
                    for label, e, fa in ff
                ],
                "pass": not failures,
                "failures": failures,
            }
        )
    else:
        pa0 = results[0][2]
        click.echo(
            f"stage {stage}: controllers of run {run_id} on the plant of run {pa0.run_id} "
            f"({pa0.data_time:%Y-%m-%d})"
        )
        for label, r, _ in results:
            if r.skipped:
                click.echo(f"  {label:<22} {r.skipped}: not re-evaluated (validate it)")
                continue
            gm = "-" if r.gain_margin_db is None else f"{r.gain_margin_db:.3g} dB"
            pm = "-" if r.phase_margin_deg is None else f"{r.phase_margin_deg:.3g} deg"
            verdict = "FAIL" if r.failures else "ok"
            click.echo(f"  {label:<22} stable {r.stable!s:<5}  GM {gm:<9} PM {pm:<9} {verdict}")
        for label, e, fa in ff:
            shown = "-" if e is None else f"{e:.3g} % of stroke"
            click.echo(f"  {label:<22} on the model of {fa.data_time:%Y-%m-%d}: {shown}")
        for f in failures:
            click.echo(f"  {f}")
        if not failures:
            click.echo("every criterion holds")
    if failures:
        raise AcceptanceError("; ".join(failures))
