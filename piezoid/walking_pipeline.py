"""The one-command pipeline for a walking-stage dataset (``piezoid pipeline`` calls it).

A walking (type-1) dataset has a stepped-sine log and no hysteresis identification logs.
Stages: fit the plant (nb = 1, na = 6 with relative weights, as Li et al., Mech. Syst.
Signal Process. 2019, fit their Eq. 11), check it has an integrator, design the PI +
velocity feedforward, the RC around it (for the 2.5 Hz validation sine) and fhan, and
validate: point-to-point moves of 1, 10, 100 and 300 µm and the sine.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from piezoid.errors import DataError, FitError, ParameterError

__all__ = ["is_walking_dataset", "run_walking_pipeline"]

#: The RC period of the pipeline: the validation sine's (2.5 Hz).
RC_PERIOD_S = 0.4


def is_walking_dataset(d: str | Path) -> bool:
    """A directory with a stepped-sine log and no hysteresis identification log."""
    d = Path(d)
    ident = any((d / n).is_file() for n in ("ident_multirate.csv", "ident_two_tone.csv"))
    return d.is_dir() and not ident and (d / "stepped_sine.csv").is_file()


def run_walking_pipeline(dataset_dir: str | Path, out_dir: str | Path, *, stage: str | None) -> Any:
    """Fit, design and validate a walking-stage dataset; returns a ``PipelineResult``."""
    from piezoid.artifacts import make_artifact, save_artifact
    from piezoid.data import read_log
    from piezoid.design.api import controller_body, design_method
    from piezoid.design.type1 import integrator_count
    from piezoid.pipeline import finish_pipeline, pipeline_outputs
    from piezoid.plant.identify import fit_plant, frf_from_log, plant_body
    from piezoid.validate.type1 import run_walking_report

    t0 = time.perf_counter()
    d = Path(dataset_dir)
    files = pipeline_outputs(out_dir)
    timings: list[tuple[str, float]] = []
    warnings: list[str] = []
    if stage is None and d.name == "walking":
        stage = "walking"
    v_range = (-10.0, 10.0)
    if stage:
        from piezoid.stage import load_stage

        st = load_stage(stage)
        v_range = (st.v_min, st.v_max)
    else:
        warnings.append("no stage given: drive range assumed -10..10 V")

    log = read_log(d / "stepped_sine.csv")
    if log.frequency_hz is None:
        raise DataError(f"{d / 'stepped_sine.csv'}: no frequency_hz column")
    from piezoid.checks import plant_fit_problems, require_usable_fit

    frf = frf_from_log(log, "stepped-sine")
    pf = fit_plant(frf, 1, 6, weights="inv-mag2")
    require_usable_fit(plant_fit_problems(pf.fit.rel_error, frf.coherence), log.source)
    pdoc = make_artifact(
        "plant-model", {**plant_body(pf), "method": "stepped-sine"}, provenance=log.provenance()
    )
    if integrator_count(pdoc["tf"]["den"]) != 1:
        raise FitError(
            f"{d}: the fitted plant has no integrator; not a walking-stage dataset "
            "(add ident_multirate.csv for a stack actuator)"
        )
    save_artifact(files["plant"], pdoc)
    timings.append(("plant (stepped-sine, nb=1, na=6, inv-mag2)", time.perf_counter() - t0))

    t1 = time.perf_counter()
    ts = log.dt
    paths = []
    for m in ("pid", "rc", "fhan"):
        try:
            design = design_method(pdoc, m, ts, period_s=RC_PERIOD_S, v_range=v_range)
            body = controller_body(design, pdoc, ts, "tustin")
        except (FitError, ParameterError) as exc:
            warnings.append(f"{m}: {exc}")
            continue
        if body["stable_on_full_plant"] is False:
            warnings.append(f"{m}: unstable on the full plant; left out")
            continue
        prov = {"plant": files["plant"].name, "plant_provenance": pdoc["provenance"]}
        save_artifact(files[f"controller_{m}"], make_artifact("controller", body, provenance=prov))
        paths.append(str(files[f"controller_{m}"]))
    timings.append((f"controllers ({len(paths)} designs)", time.perf_counter() - t1))

    t2 = time.perf_counter()
    doc, html_text = run_walking_report(
        plant_path=str(files["plant"]),
        controller_paths=paths,
        gains=None,
        stage=stage,
        reference_path=None,
        moves_um=None,
        band_um=0.025,
        noise_rms=0.006,
        seed=0,
        criteria={},
    )
    return finish_pipeline(
        files, doc, html_text, timings, warnings, stage=stage, t_report=t2, t0=t0
    )
