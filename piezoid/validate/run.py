"""Loading the inputs of a validation, running it and building the report (no printing)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from piezoid.errors import ParameterError

__all__ = ["run_report"]


def run_report(
    *,
    plant_path: str,
    controller_paths: list[str],
    hysteresis_paths: list[str],
    stage: str | None,
    reference_path: str | None,
    noise_rms: float,
    seed: int,
    criteria: dict[str, float],
) -> tuple[dict[str, Any], str]:
    """Run a validation from artifact files; returns the report artifact and its HTML."""
    from piezoid.artifacts import load_artifact, make_artifact
    from piezoid.data import read_reference
    from piezoid.hysteresis.fitting import model_from_artifact
    from piezoid.validate.plots import report_images
    from piezoid.validate.report import references, render_html, report_document, run_validation

    plant_doc = load_artifact(plant_path, "plant-model")
    controllers = [load_artifact(p, "controller") for p in controller_paths]
    hdocs = [load_artifact(p, "hysteresis-model") for p in hysteresis_paths]
    forward = inverse = None
    for d in hdocs:
        if d["direction"] == "forward":
            forward = model_from_artifact(d, "forward")
            if d["model"] in ("pi", "mpi") and inverse is None:
                inverse = model_from_artifact(d, "inverse")
        else:
            inverse = model_from_artifact(d, "inverse")
    ts = plant_doc.get("provenance", {}).get("dt_s")
    if ts is None and controllers:
        ts = controllers[0]["discrete"]["ts"]
    if ts is None:
        raise ParameterError(f"{plant_path}: no sample period in the plant or the controllers")
    for c in controllers:
        if abs(c["discrete"]["ts"] - ts) > 1e-12 * ts:
            raise ParameterError(
                f"controller {c['method']} was discretised at {c['discrete']['ts']:g} s, "
                f"the plant at {ts:g} s"
            )
    st = None
    if stage:
        from piezoid.simulate import load_stage

        st = load_stage(stage)
    plant = ([float(v) for v in plant_doc["tf"]["num"]], [float(v) for v in plant_doc["tf"]["den"]])
    dc = plant[0][-1] / plant[1][-1]
    low = 0.05 * dc * 150.0
    high = 0.45 * dc * 150.0
    refs = references(ts, low, high)
    if reference_path:
        ref = read_reference(reference_path)
        if abs(ref.dt - ts) > 1e-6 * ts:
            raise ParameterError(
                f"{ref.source}: sampled at {ref.dt:g} s, the loops run at {ts:g} s"
            )
        refs[Path(reference_path).stem] = ref.r
    val = run_validation(
        plant,
        ts,
        controllers=controllers,
        hysteresis=forward,
        feedforward=inverse,
        refs=refs,
        stage=st,
        noise_rms=noise_rms,
        seed=seed,
    )
    body = report_document(
        val,
        plant_doc=plant_doc,
        controllers=controllers,
        hysteresis_docs=hdocs,
        criteria=criteria,
        inputs={"plant": Path(plant_path).name},
    )
    images = report_images(val, plant_doc, controllers, forward, ts)
    prov = {
        "plant": Path(plant_path).name,
        "controllers": [Path(p).name for p in controller_paths],
        "hysteresis": [Path(p).name for p in hysteresis_paths],
        "stage": stage,
        "noise_rms_um": noise_rms,
        "seed": seed,
        "ts": ts,
    }
    doc = make_artifact("report", body, provenance=prov)
    return doc, render_html(doc, images)
