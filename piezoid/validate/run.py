"""Loading the inputs of a validation, running it and building the report (no printing)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from piezoid.errors import ParameterError

__all__ = ["report_from_documents", "run_pose_report", "run_report"]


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
    feedback_ts: float | None = None,
) -> tuple[dict[str, Any], str]:
    """Run a validation from artifact files; returns the report artifact and its HTML.

    ``feedback_ts`` [s]: the slower feedback period of the multirate comparison.
    """
    from piezoid.artifacts import load_artifact

    return report_from_documents(
        plant_doc=load_artifact(plant_path, "plant-model"),
        controllers=[load_artifact(p, "controller") for p in controller_paths],
        hysteresis_docs=[load_artifact(p, "hysteresis-model") for p in hysteresis_paths],
        names={
            "plant": Path(plant_path).name,
            "controllers": [Path(p).name for p in controller_paths],
            "hysteresis": [Path(p).name for p in hysteresis_paths],
        },
        stage=stage,
        reference_path=reference_path,
        noise_rms=noise_rms,
        seed=seed,
        criteria=criteria,
        feedback_ts=feedback_ts,
    )


def report_from_documents(
    *,
    plant_doc: dict[str, Any],
    controllers: list[dict[str, Any]],
    hysteresis_docs: list[dict[str, Any]],
    names: dict[str, Any],
    stage: str | None,
    reference_path: str | None,
    noise_rms: float,
    seed: int,
    criteria: dict[str, float],
    feedback_ts: float | None = None,
) -> tuple[dict[str, Any], str]:
    """:func:`run_report` on loaded artifacts; ``names`` gives the file names to record
    (``plant``: str, ``controllers`` and ``hysteresis``: lists). ``feedback_ts`` [s]: the
    slower feedback period of the multirate comparison."""
    import numpy as np

    from piezoid.artifacts import make_artifact
    from piezoid.data import read_reference
    from piezoid.hysteresis.fitting import model_from_artifact
    from piezoid.registry import hysteresis_spec
    from piezoid.validate.plots import report_images
    from piezoid.validate.report import references, render_html, report_document, run_validation

    hdocs = hysteresis_docs
    plant_path = names["plant"]
    forward = inverse = None
    for d in hdocs:
        if d["direction"] == "forward":
            forward = model_from_artifact(d, "forward")
            if hysteresis_spec(d["model"]).analytic_inverse and inverse is None:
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
    if feedback_ts is not None and not (np.isfinite(feedback_ts) and feedback_ts >= ts):
        raise ParameterError(
            f"--feedback-ts must be at least the plant's sample period {ts:g} s, got {feedback_ts}"
        )
    st = None
    if stage:
        from piezoid.stage import load_stage

        st = load_stage(stage)
    plant = ([float(v) for v in plant_doc["tf"]["num"]], [float(v) for v in plant_doc["tf"]["den"]])
    from piezoid.plant.identify import plant_delay

    dc = plant[0][-1] / plant[1][-1]
    # 10 % of the stroke at the bottom: below it the inverse drive of a hysteretic stack
    # reaches the amplifier's 0 V on the descending branch, an error no controller removes
    low = 0.10 * dc * 150.0
    high = 0.45 * dc * 150.0
    from piezoid.validate.report import step_shaping_accel

    accel = step_shaping_accel(plant, 0.4 * (high - low))
    refs = references(ts, low, high, step_accel=accel)
    if reference_path:
        ref = read_reference(reference_path)
        if abs(ref.dt - ts) > 1e-6 * ts:
            raise ParameterError(
                f"{ref.source}: sampled at {ref.dt:g} s, the loops run at {ts:g} s"
            )
        key = Path(reference_path).stem
        if key in refs or key.startswith("step"):
            # a standard name would replace that reference and be scored by its rule
            # (periodic window, step metrics); keep the file's own name visibly apart
            key = f"file {key}"
        refs[key] = ref.r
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
        feedback_ts=feedback_ts,
        delay_s=plant_delay(plant_doc),
    )
    body = report_document(
        val,
        plant_doc=plant_doc,
        controllers=controllers,
        hysteresis_docs=hdocs,
        criteria=criteria,
        inputs={"plant": names["plant"]},
    )
    from piezoid import progress

    progress.stage("report: figures and HTML")
    images = report_images(val, plant_doc, controllers, forward, ts)
    prov = {
        "plant": names["plant"],
        "controllers": list(names["controllers"]),
        "hysteresis": list(names["hysteresis"]),
        "stage": stage,
        "noise_rms_um": noise_rms,
        "seed": seed,
        "ts": ts,
    }
    doc = make_artifact("report", body, provenance=prov)
    return doc, render_html(doc, images)


def _channel_of(doc: dict[str, Any]) -> str | None:
    prov = doc.get("provenance", {})
    chans = prov.get("channels") or prov.get("plant_provenance", {}).get("channels") or []
    chans = [c for c in chans if c]
    return chans[0] if len(chans) == 1 else None


def run_pose_report(
    *,
    plant_paths: list[str],
    controller_paths: list[str],
    hysteresis_paths: list[str],
    pose_path: str | None,
    stage: str | None,
    noise_rms: float,
    seed: int,
    criteria: dict[str, float],
    l_mm: float,
    h_mm: float,
) -> tuple[dict[str, Any], str]:
    """Multi-axis validation from artifact files, grouped by their channel (PEA1..3)."""
    import numpy as np

    from piezoid.artifacts import load_artifact, make_artifact
    from piezoid.data import read_pose
    from piezoid.hysteresis.fitting import model_from_artifact
    from piezoid.plant.identify import plant_delay
    from piezoid.registry import hysteresis_spec
    from piezoid.validate.pose import (
        default_pose,
        pose_images,
        pose_report_document,
        run_pose_validation,
    )
    from piezoid.validate.report import render_html

    plants = [load_artifact(p, "plant-model") for p in plant_paths]
    if len(plants) != 3:
        raise ParameterError(
            f"a pose validation needs three plants (one per actuator), got {len(plants)}"
        )
    names = [_channel_of(d) or f"PEA{i + 1}" for i, d in enumerate(plants)]
    if len(set(names)) != 3:
        raise ParameterError(f"the three plants must belong to three channels, got {names}")
    ctl = [load_artifact(p, "controller") for p in controller_paths]
    hys = [load_artifact(p, "hysteresis-model") for p in hysteresis_paths]
    ts = plants[0].get("provenance", {}).get("dt_s")
    if ts is None:
        raise ParameterError("the plants carry no sample period")
    per, cdocs, hdocs = [], [], []
    for name, pdoc in zip(names, plants, strict=True):
        cs = [c for c in ctl if _channel_of(c) == name]
        hs = [h for h in hys if _channel_of(h) == name]
        fwd = next(
            (model_from_artifact(h, "forward") for h in hs if h["direction"] == "forward"), None
        )
        inv = next(
            (model_from_artifact(h, "inverse") for h in hs if h["direction"] == "inverse"), None
        )
        if inv is None:
            inv = next(
                (
                    model_from_artifact(h, "inverse")
                    for h in hs
                    if hysteresis_spec(h["model"]).analytic_inverse
                ),
                None,
            )
        per.append(
            {
                "plant": (pdoc["tf"]["num"], pdoc["tf"]["den"]),
                "delay_s": plant_delay(pdoc),
                "controllers": cs,
                "hysteresis": fwd,
                "feedforward": inv,
            }
        )
        cdocs.append(cs)
        hdocs.append(hs)
    if pose_path:
        pr = read_pose(pose_path)
        if abs(pr.dt - ts) > 1e-6 * ts:
            raise ParameterError(f"{pr.source}: sampled at {pr.dt:g} s, the loops run at {ts:g} s")
        pose = pr.pose
    else:
        pose = default_pose(ts)
    st = None
    if stage:
        from piezoid.stage import load_stage

        st = load_stage(stage)
    vals, pmetrics, traces = run_pose_validation(
        per, np.asarray(pose), ts, stage=st, noise_rms=noise_rms, seed=seed, l_mm=l_mm, h_mm=h_mm
    )
    body = pose_report_document(
        names,
        vals,
        pmetrics,
        plant_docs=plants,
        controllers=cdocs,
        hysteresis_docs=hdocs,
        criteria=criteria,
    )
    prov = {
        "plants": [Path(p).name for p in plant_paths],
        "pose": Path(pose_path).name if pose_path else None,
        "stage": stage,
        "ts": ts,
        "l_mm": l_mm,
        "h_mm": h_mm,
    }
    doc = make_artifact("report", body, provenance=prov)
    return doc, render_html(doc, pose_images(names, vals, np.asarray(pose), traces, plants, ts))
