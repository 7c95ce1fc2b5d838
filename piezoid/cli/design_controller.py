"""``piezoid design-controller``: gains, discretised forms and checks from a plant model."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from piezoid.cli.options import check_outputs, echo_json, json_option, note, output_option

METHODS = ("pavpf", "pvpf", "pid", "smc", "backstepping", "rc", "fhan", "multirate")


def method_path(path: str, method: str) -> str:
    """Where ``--method all`` writes one method's artifact: ``NAME.<method>.json``."""
    p = Path(path)
    return str(p.with_name(f"{p.stem}.{method}{p.suffix or '.json'}"))


@click.command("design-controller")
@click.argument("plant_path", metavar="PLANT.json", type=click.Path(dir_okay=False))
@click.option(
    "--method",
    type=click.Choice([*METHODS, "all"]),
    default="pavpf",
    show_default=True,
    help="Design method; all writes NAME.<method>.json for each.",
)
@click.option("--wb", type=float, help="Butterworth radius omega_b [rad/s] (pavpf, pvpf).")
@click.option("--ts", type=float, help="Sample period [s] (default: the plant log's).")
@click.option(
    "--discretise", type=click.Choice(["tustin", "zoh"]), default="tustin", show_default=True
)
@click.option(
    "--period", type=float, default=0.2, show_default=True, help="Reference period [s] (rc)."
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
    "--allow-unstable", is_flag=True, help="Write a design that is unstable on the full plant."
)
@output_option()
@json_option
@click.pass_context
def design_controller_cmd(ctx: click.Context, plant_path: str, **opts: Any) -> None:
    """Design a controller on PLANT.json and write a controller artifact.

    Gains by the papers' rules; continuous and discretised forms; predicted
    closed-loop poles, bandwidth and margins on the design model and on the full
    identified plant; nonlinear laws checked by closed-loop simulation.
    """
    methods = list(METHODS) if opts["method"] == "all" else [opts["method"]]
    outputs = {
        m: (method_path(opts["output"], m) if opts["method"] == "all" else opts["output"])
        for m in methods
    }
    check_outputs(*outputs.values(), overwrite=opts["overwrite"])
    from piezoid.artifacts import load_artifact, make_artifact, save_artifact
    from piezoid.design.api import controller_body, design_method
    from piezoid.errors import FitError, ParameterError

    doc = load_artifact(plant_path, "plant-model")
    ts = opts["ts"] if opts["ts"] is not None else doc.get("provenance", {}).get("dt_s")
    if ts is None:
        raise ParameterError(
            f"{plant_path}: the plant came from an FRF file with no sample period; pass --ts"
        )
    hyst = None
    if opts["hysteresis"]:
        load_artifact(opts["hysteresis"], "hysteresis-model")
        hyst = Path(opts["hysteresis"]).name
    docs, rows = [], []
    for m in methods:
        try:
            design = design_method(
                doc,
                m,
                float(ts),
                omega_b=opts["wb"],
                period_s=opts["period"],
                v_range=(opts["vmin"], opts["vmax"]),
                hysteresis=hyst,
                multirate_n=opts["multirate_n"],
            )
        except (FitError, ParameterError) as exc:
            if len(methods) == 1:
                raise
            note(ctx, f"warning: {m}: {exc}")
            rows.append({"method": m, "error": str(exc)})
            continue
        body = controller_body(design, doc, float(ts), opts["discretise"])
        for w in body["warnings"]:
            note(ctx, f"warning: {m}: {w}")
        if body["stable_on_full_plant"] is False and not opts["allow_unstable"]:
            msg = (
                f"{m}: the design is unstable on the full identified plant; "
                "pass --allow-unstable to keep it"
            )
            if len(methods) == 1:
                raise FitError(msg)
            note(ctx, f"warning: {msg}")
            rows.append({"method": m, "error": msg})
            continue
        prov = {
            "plant": Path(plant_path).name,
            "plant_provenance": doc.get("provenance", {}),
            "ts": ts,
        }
        docs.append((outputs[m], make_artifact("controller", body, provenance=prov)))
        rows.append(_row(body, outputs[m]))
    if not docs:
        raise FitError("no design succeeded")
    for path, d in docs:
        save_artifact(path, d)
    if opts["as_json"]:
        echo_json({"designs": rows})
        return
    _table(rows, float(ts))


def _row(body: dict[str, Any], path: str) -> dict[str, Any]:
    full = body["predicted"]["full"] or {}
    return {
        "method": body["method"],
        "output": path,
        "gains": body["gains"],
        "bandwidth_hz": full.get("bandwidth_hz"),
        "gain_margin_db": full.get("gain_margin_db"),
        "phase_margin_deg": full.get("phase_margin_deg"),
        "stable_on_full_plant": body["stable_on_full_plant"],
        "simulation": body["simulation"],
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
