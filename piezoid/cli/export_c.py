"""``piezoid export-c``: C99 source of a controller and its inverse-hysteresis feedforward."""

from __future__ import annotations

from pathlib import Path

import click

from piezoid.cli.options import echo_json, json_option


@click.command("export-c")
@click.argument(
    "controller_paths",
    metavar="CONTROLLER.json [CONTROLLER2.json ...]",
    nargs=-1,
    required=True,
    type=click.Path(dir_okay=False),
)
@click.option(
    "--hysteresis",
    "hysteresis_paths",
    multiple=True,
    type=click.Path(dir_okay=False),
    help="Hysteresis model whose inverse is the feedforward (PI, MPI, inverse RDPI or TDNN); "
    "repeat once per controller, in the same order.",
)
@click.option(
    "--channel",
    type=click.Choice(["all"]),
    help="all: CONTROLLER.json is the name given to design-controller for several plants; "
    "export every NAME.<channel>.json beside it (and --hysteresis H.json as H.<channel>.json).",
)
@click.option("--float", "single", is_flag=True, help="Single precision (float) throughout.")
@click.option(
    "-o",
    "--output",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False),
    help="Output directory (created if absent; files written atomically).",
)
@click.option("--overwrite", is_flag=True, help="Replace existing files in the directory.")
@json_option
def export_c_cmd(
    controller_paths: tuple[str, ...],
    hysteresis_paths: tuple[str, ...],
    channel: str | None,
    single: bool,
    out_dir: str,
    overwrite: bool,
    as_json: bool,
) -> None:
    """Write DIR/piezoid_ctl.h and DIR/piezoid_ctl.c: the controller's per-sample law in C99.

    piezoid_ctl_step(state, r_um, y_um) returns the saturated drive [V] for one feedback
    sample, with the inverse-hysteresis feedforward of --hysteresis included; a multirate
    controller also gets piezoid_ff_step, called N times per feedback sample. With several
    controllers (one per actuator) each gets its own file pair and names,
    piezoid_<channel>_ctl.{h,c} with piezoid_<channel>_ctl_step and so on.
    """
    from piezoid import api
    from piezoid.cli.outputs import plan_outputs

    made = api.export_c(
        controller_paths,
        hysteresis_paths,
        single=single,
        channel_all=channel == "all",
        out_dir=out_dir,
    )
    out = Path(out_dir)
    # an input may sit in DIR under a generated name: refused even with --overwrite
    plan_outputs(
        [str(out / n) for n in made.file_names()],
        inputs=[*made.controllers, *made.hysteresis],
        overwrite=overwrite,
        create_dirs=True,
    )
    made.save(out)
    rows = made.rows(out)
    if as_json:
        echo_json({"exports": rows})
        return
    for r in rows:
        ff = f", {r['ff_step']} at Ts/N" if r["ff_step"] else ""
        inv = f" + inverse of {r['hysteresis']}" if r["hysteresis"] else ""
        click.echo(
            f"wrote {r['header']} and {r['source']}: {r['controller']}{inv} as {r['step']}{ff} "
            f"({r['precision']})"
        )
