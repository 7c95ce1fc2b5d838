"""``piezoid export-c``: C99 source of a controller and its inverse-hysteresis feedforward."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import click

from piezoid.cli.options import echo_json, json_option


def _label(doc: dict[str, Any], k: int) -> str:
    chans = [
        c for c in doc.get("provenance", {}).get("plant_provenance", {}).get("channels", []) if c
    ]
    name = chans[0] if len(chans) == 1 else f"axis{k + 1}"
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_") or f"axis{k + 1}"


def _channel_files(
    controllers: tuple[str, ...], hysteresis: tuple[str, ...]
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``NAME.json`` -> every ``NAME.<channel>.json`` beside it; hysteresis paths alike."""
    from piezoid.cli.channels import per_channel_path
    from piezoid.errors import ParameterError

    if len(controllers) != 1 or len(hysteresis) > 1:
        raise ParameterError("--channel all takes one CONTROLLER.json and at most one --hysteresis")
    base = Path(controllers[0])
    suffix = base.suffix or ".json"
    found = sorted(base.parent.glob(f"{base.stem}.*{suffix}"))
    chans = [p.name[len(base.stem) + 1 : -len(suffix)] for p in found]
    chans = [c for c in chans if c and "." not in c]
    if not chans:
        raise ParameterError(
            f"{base}: --channel all found no {base.stem}.<channel>{suffix} beside it"
        )
    ctl = tuple(per_channel_path(str(base), c) for c in chans)
    hyst = tuple(per_channel_path(hysteresis[0], c) for c in chans) if hysteresis else ()
    return ctl, hyst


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
    import hashlib

    from piezoid.artifacts import load_artifact, write_atomic
    from piezoid.errors import OutputExistsError, ParameterError
    from piezoid.export import Source, export_c

    if channel == "all":
        controller_paths, hysteresis_paths = _channel_files(controller_paths, hysteresis_paths)
    if hysteresis_paths and len(hysteresis_paths) != len(controller_paths):
        raise ParameterError(
            f"--hysteresis given {len(hysteresis_paths)} times for {len(controller_paths)} "
            "controllers; give one per controller, in the same order"
        )
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out}: exists and is not a directory")
    if not out.parent.is_dir():
        raise OutputExistsError(f"{out}: directory {out.parent} does not exist")

    def source(path: str, doc: dict[str, Any], name: str) -> Source:
        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        return Source(Path(path).name, doc["piezoid"], name, digest)

    several = len(controller_paths) > 1
    exports, labels = [], []
    for k, path in enumerate(controller_paths):
        ctl = load_artifact(path, "controller")
        srcs = [source(path, ctl, str(ctl.get("method")))]
        hyst = None
        hpath = hysteresis_paths[k] if hysteresis_paths else None
        if hpath is not None:
            hyst = load_artifact(hpath, "hysteresis-model")
            srcs.append(source(hpath, hyst, f"{hyst.get('model')} {hyst.get('direction')}"))
        label = _label(ctl, k)
        while several and label in labels:
            label = f"{label}_{k + 1}"
        labels.append(label)
        try:
            exports.append(
                export_c(
                    ctl,
                    hyst,
                    single=single,
                    prefix=f"piezoid_{label}" if several else "piezoid",
                    sources=tuple(srcs),
                    hysteresis_where=str(hpath),
                )
            )
        except ParameterError as exc:
            raise ParameterError(f"{path}: {exc}") from None
    from piezoid.cli.outputs import plan_outputs

    # an input may sit in DIR under a generated name: refused even with --overwrite
    plan_outputs(
        [str(out / n) for e in exports for n in (e.header_name, e.source_name)],
        inputs=[*controller_paths, *(hysteresis_paths or [])],
        overwrite=overwrite,
        create_dirs=True,
    )
    out.mkdir(exist_ok=True)
    for e in exports:
        write_atomic(out / e.header_name, e.header)
        write_atomic(out / e.source_name, e.source)
    rows = [
        {
            "controller": p,
            "hysteresis": hysteresis_paths[k] if hysteresis_paths else None,
            "header": str(out / e.header_name),
            "source": str(out / e.source_name),
            "step": f"{e.prefix}_ctl_step",
            "ff_step": f"{e.prefix}_ff_step" if e.multirate else None,
            "precision": "float" if single else "double",
        }
        for k, (p, e) in enumerate(zip(controller_paths, exports, strict=True))
    ]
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
