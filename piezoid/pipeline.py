"""The one-command pipeline: logs in, report out (the layer ``piezoid pipeline`` calls).

Stages: fit the hysteresis (rate-dependent PI, forward and inverse, on the multi-rate
identification log, validated on the sines and minor loops), fit the plant (stepped-sine
log, else the noise log), design every controller, validate. Every artifact is written
on the way.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from piezoid import progress
from piezoid.errors import DataError, FitError, ParameterError
from piezoid.registry import DESIGN_METHODS

__all__ = [
    "Dataset",
    "PipelineResult",
    "finish_pipeline",
    "pipeline_outputs",
    "read_dataset",
    "run_pipeline",
]

CONTROLLERS = tuple(DESIGN_METHODS)
#: A plan's limits when none were given: the designs' own defaults, nothing recorded.
DEFAULT_LIMITS = {"v_min": 0.0, "v_max": 150.0, "max_slew_v_per_s": None}


@dataclass
class PipelineResult:
    """Written files and per-stage wall times [s]."""

    outputs: dict[str, str]
    timings: list[tuple[str, float]]
    warnings: list[str] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)


def pipeline_outputs(
    out_dir: str | Path,
    channels: list[str] | None = None,
    controllers: tuple[str, ...] | None = None,
) -> dict[str, Path]:
    """Every file the pipeline writes, by role (per channel ``NAME.<channel>.json``).

    ``controllers`` are the methods designed (default every one, :data:`CONTROLLERS`).
    """
    out = Path(out_dir)
    files = {"report": out / "report.html", "report_json": out / "report.json"}
    for ch in channels or [None]:
        tag = f".{ch}" if ch else ""
        key = f"_{ch}" if ch else ""
        files[f"hysteresis{key}"] = out / f"hysteresis{tag}.json"
        files[f"hysteresis_inverse{key}"] = out / f"hysteresis{tag}.inverse.json"
        files[f"plant{key}"] = out / f"plant{tag}.json"
        for m in controllers or CONTROLLERS:
            files[f"controller{key}_{m}"] = out / f"controller{tag}.{m}.json"
    return files


@dataclass
class Dataset:
    """The logs of a dataset directory, read and checked once.

    A walking-drive dataset (:func:`piezoid.walking_pipeline.is_walking_dataset`) is
    read by its own pipeline: its ``ident`` is None.
    """

    #: The directory.
    directory: Path
    #: Hysteresis identification log (None for a walking-drive dataset).
    ident: Any = None
    #: Held-out logs (sines, minor loops, steps).
    held: list[Any] = field(default_factory=list)
    #: Plant identification log (stepped sine, else noise).
    plant_log: Any = None
    #: Wall time of the reading [s] (counted in the pipeline's total).
    read_s: float = 0.0
    #: The bench limits of the directory's plan.json (``v_min``, ``v_max`` [V],
    #: ``max_slew_v_per_s``), None without a plan: the designs, the validation loop and
    #: an exported controller keep them.
    limits: dict[str, Any] | None = None

    @property
    def channels(self) -> list[str] | None:
        """The actuator channels (None for a single-actuator or walking dataset)."""
        if self.ident is None or self.ident.n_channels <= 1:
            return None
        return list(self.ident.channels)


def read_dataset(dataset_dir: str | Path) -> Dataset:
    """Read and check every log of a dataset directory (the pipeline reads nothing else).

    Raises
    ------
    DataError
        Not a directory, a log missing, or a log that does not read (naming the file).
    """
    from piezoid.walking_pipeline import is_walking_dataset

    d = Path(dataset_dir)
    if not d.is_dir():
        raise DataError(f"{d}: not a dataset directory")
    if is_walking_dataset(d):
        return Dataset(d)
    t0 = time.perf_counter()
    ident, held, plant_log = _read_dataset(d)
    return Dataset(d, ident, held, plant_log, time.perf_counter() - t0, _plan_limits(d))


def _plan_limits(d: Path) -> dict[str, Any] | None:
    """``v_min``, ``v_max`` [V] and ``max_slew_v_per_s`` of the directory's plan.json, if any."""
    if not (d / "plan.json").is_file():
        return None
    from piezoid.excitation import load_plan

    lim = load_plan(d / "plan.json").get("limits") or {}
    try:
        lo, hi = float(lim.get("v_min", 0.0)), float(lim.get("v_max", 150.0))
        slew = lim.get("max_slew_v_per_s")
        slew = None if slew is None else float(slew)
    except (TypeError, ValueError):
        raise DataError(f"{d}/plan.json: limits must be numbers, got {lim!r}") from None
    if not hi > lo or (slew is not None and not slew > 0):
        raise DataError(f"{d}/plan.json: limits {lim!r} need v_max > v_min and a slew > 0")
    return {"v_min": lo, "v_max": hi, "max_slew_v_per_s": slew}


def dataset_channels(dataset_dir: str | Path) -> list[str] | None:
    """The actuator channels of a dataset (None for a single-actuator one)."""
    return read_dataset(dataset_dir).channels


def _pick(directory: Path, *names: str) -> Path:
    for n in names:
        if (directory / n).is_file():
            return directory / n
    raise DataError(f"{directory}: none of {', '.join(names)} found")


def _plan_paths(d: Path) -> tuple[Path, list[Path], Path] | None:
    """Identification, held-out and plant logs named by the directory's plan.json, or None.

    A directory recorded from ``piezoid excitation --plan`` may name its logs freely.
    """
    if not (d / "plan.json").is_file():
        return None
    from piezoid.excitation import plan_logs

    return plan_logs(d)


def _read_dataset(d: Path) -> tuple[Any, list[Any], Any]:
    """Identification log, held-out logs and plant log of a dataset directory."""
    from piezoid.data import read_log

    plan = _plan_paths(d)
    if plan is not None:
        return read_log(plan[0]), [read_log(p) for p in plan[1]], read_log(plan[2])
    ident = read_log(_pick(d, "ident_multirate.csv", "ident_two_tone.csv"))
    names = ("sine_*hz.csv", "minor_loops.csv", "steps.csv")
    held = [read_log(p) for pattern in names for p in sorted(d.glob(pattern))]
    plant_log = read_log(_pick(d, "stepped_sine.csv", "noise.csv"))
    return ident, held, plant_log


def _identify_and_design(
    ident: Any,
    held: list[Any],
    plant_log: Any,
    channel: str | None,
    files: dict[str, Path],
    timings: list[tuple[str, float]],
    warnings: list[str],
    limits: dict[str, Any] | None = None,
    controllers: tuple[str, ...] | None = None,
) -> tuple[list[dict], dict, list[dict]]:
    """Hysteresis (RDPI forward + inverse), plant and every controller of one actuator.

    Writes the artifacts named in ``files`` and appends stage timings and warnings.
    Returns the hysteresis documents (forward, inverse), the plant and the controllers.
    """
    from piezoid.artifacts import save_artifact
    from piezoid.checks import hysteresis_fit_problems, plant_fit_problems, require_usable_fit
    from piezoid.design.api import controller_artifact, controller_body, design_method
    from piezoid.hysteresis.fitting import fit_log
    from piezoid.plant.identify import fit_plant, frf_from_log
    from piezoid.results import hysteresis_artifact, plant_artifact

    key = f"_{channel}" if channel else ""
    label = f"{channel}: " if channel else ""

    def pick(lg: Any) -> Any:
        return lg.channel(channel) if channel and lg.n_channels > 1 else lg

    t0 = time.perf_counter()
    lg = pick(ident)
    hdocs = []
    for direction, name in (("forward", "hysteresis"), ("inverse", "hysteresis_inverse")):
        progress.stage(f"{label}hysteresis: fitting rdpi {direction}")
        fit = fit_log(lg, "rdpi", direction)
        require_usable_fit(hysteresis_fit_problems(fit.train), f"{lg.source}: {direction} rdpi")
        doc = hysteresis_artifact(fit, lg, [pick(v) for v in held])
        save_artifact(files[f"{name}{key}"], doc)
        hdocs.append(doc)
    timings.append((f"{label}hysteresis (rdpi forward + inverse)", time.perf_counter() - t0))

    t1 = time.perf_counter()
    progress.stage(f"{label}plant: frequency response and transfer-function fit")
    pl = pick(plant_log)
    method = "stepped-sine" if pl.frequency_hz is not None else "broadband"
    frf = frf_from_log(pl, method)
    pf = fit_plant(frf, 2, 3)
    require_usable_fit(plant_fit_problems(pf.fit.rel_error, frf.coherence), pl.source)
    pdoc = plant_artifact(pf, method, pl.provenance(), weights="ones", extra={"delay": "none"})
    save_artifact(files[f"plant{key}"], pdoc)
    timings.append((f"{label}plant ({method}, nb=2, na=3)", time.perf_counter() - t1))

    t2 = time.perf_counter()
    ts = pl.dt
    cdocs = []
    v_range = (0.0, 150.0) if limits is None else (limits["v_min"], limits["v_max"])
    slew = None if limits is None else limits["max_slew_v_per_s"]
    methods = controllers or CONTROLLERS
    for k, m in enumerate(methods):
        progress.advance(f"{label}controllers: {m}", k, len(methods))
        if slew is not None and m == "multirate":
            warnings.append(
                f"{label}{m}: left out: the plan's slew limit is not implemented for multirate"
            )
            continue
        try:
            design = design_method(
                pdoc, m, ts, hysteresis=files[f"hysteresis_inverse{key}"].name, v_range=v_range
            )
            body = controller_body(design, pdoc, ts, "tustin")
            if limits is not None and limits != DEFAULT_LIMITS:  # for validation, export-c
                body["extra"] = {**body["extra"], "v_range": list(v_range)}
                if slew is not None:
                    body["extra"]["max_slew_v_per_s"] = slew
        except (FitError, ParameterError) as exc:
            warnings.append(f"{label}{m}: {exc}")
            continue
        if body["stable_on_full_plant"] is False:
            warnings.append(f"{label}{m}: unstable on the full plant; left out")
            continue
        margins = body.get("margins")
        if margins and not margins["pass"]:
            warnings.append(
                f"{label}{m}: short of the margins ({'; '.join(margins['shortfalls'])}); left out"
            )
            continue
        cdoc = controller_artifact(body, pdoc, files[f"plant{key}"].name, ts)
        save_artifact(files[f"controller{key}_{m}"], cdoc)
        cdocs.append(cdoc)
    progress.advance(f"{label}controllers", len(methods), len(methods))
    timings.append((f"{label}controllers ({len(cdocs)} designs)", time.perf_counter() - t2))
    return hdocs, pdoc, cdocs


def run_pipeline(
    dataset_dir: str | Path,
    out_dir: str | Path,
    *,
    stage: str | None = None,
    jobs: int = 1,
    dataset: Dataset | None = None,
    controllers: tuple[str, ...] | None = None,
    criteria: dict[str, float] | None = None,
) -> PipelineResult:
    """Run every stage (see the module docstring) and write the artifacts into ``out_dir``.

    ``jobs`` worker processes identify and design the actuators of a multi-actuator
    dataset side by side (the artifacts are the same bytes as with one). ``dataset``
    is the directory's logs from :func:`read_dataset` when the caller has read them
    already (to plan the outputs); otherwise they are read here. ``controllers``
    limits the designs to these methods (default every one); ``criteria`` are the
    report's acceptance limits (``max_rmse`` ... [µm], default none).
    """
    from piezoid.validate.run import run_report

    t0 = time.perf_counter()
    if dataset is None:
        dataset = read_dataset(dataset_dir)
    t0 -= dataset.read_s
    d = dataset.directory
    if dataset.ident is None:
        from piezoid.walking_pipeline import run_walking_pipeline

        return run_walking_pipeline(d, out_dir, stage=stage)
    ident, held, plant_log = dataset.ident, dataset.held, dataset.plant_log
    if ident.n_channels > 1:
        return _run_multi(
            d,
            Path(out_dir),
            (ident, held, plant_log),
            stage,
            t0,
            jobs,
            dataset.limits,
            controllers=controllers,
            criteria=criteria,
        )
    files = pipeline_outputs(out_dir, None, controllers)
    timings: list[tuple[str, float]] = []
    warnings: list[str] = []
    _, _, cdocs = _identify_and_design(
        ident, held, plant_log, None, files, timings, warnings, dataset.limits, controllers
    )
    controllers = [str(files[f"controller_{c['method']}"]) for c in cdocs]

    t3 = time.perf_counter()
    progress.stage("validation: closed loops on every reference")
    if stage is None and d.name in ("stack-a",):
        stage = d.name
    doc, html_text = run_report(
        plant_path=str(files["plant"]),
        controller_paths=controllers,
        hysteresis_paths=[str(files["hysteresis"]), str(files["hysteresis_inverse"])],
        stage=stage,
        reference_path=None,
        noise_rms=0.015,
        seed=0,
        criteria=dict(criteria or {}),
    )
    return finish_pipeline(
        files, doc, html_text, timings, warnings, stage=stage, t_report=t3, t0=t0
    )


def finish_pipeline(
    files: dict[str, Path],
    doc: dict[str, Any],
    html_text: str,
    timings: list[tuple[str, float]],
    warnings: list[str],
    *,
    stage: str | None,
    t_report: float,
    t0: float,
) -> PipelineResult:
    """Write the report (JSON artifact and HTML), close the timings and list what was written.

    ``t_report`` and ``t0`` are ``time.perf_counter()`` readings [s] at the start of the
    validation stage and of the whole run.
    """
    from piezoid.artifacts import save_artifact, write_atomic
    from piezoid.publish import will_exist
    from piezoid.results import html_with_build

    save_artifact(files["report_json"], doc)
    write_atomic(files["report"], html_with_build(html_text))
    timings.append(
        (
            "validation and report" + (f" (on stage {stage})" if stage else ""),
            time.perf_counter() - t_report,
        )
    )
    timings.append(("total", time.perf_counter() - t0))
    written = {k: str(v) for k, v in files.items() if will_exist(v)}
    return PipelineResult(written, timings, warnings, doc["summary"])


def _run_multi(
    d: Path,
    out: Path,
    logs: tuple[Any, list[Any], Any],
    stage: str | None,
    t0: float,
    jobs: int = 1,
    limits: dict[str, Any] | None = None,
    controllers: tuple[str, ...] | None = None,
    criteria: dict[str, float] | None = None,
) -> PipelineResult:
    """The pipeline per actuator, then one pose-level validation (issue 8)."""
    from piezoid.artifacts import make_artifact, save_artifact, write_atomic
    from piezoid.hysteresis.fitting import model_from_artifact
    from piezoid.publish import will_exist
    from piezoid.results import html_with_build
    from piezoid.validate.pose import (
        default_pose,
        pose_images,
        pose_report_document,
        run_pose_validation,
    )
    from piezoid.validate.report import render_html

    ident, held, plant_log = logs
    channels = list(ident.channels)
    files = pipeline_outputs(out, channels, controllers)
    timings: list[tuple[str, float]] = []
    warnings: list[str] = []
    ts = plant_log.dt
    per: list[dict] = []
    hdocs_all, pdocs, cdocs_all = [], [], []

    def one(ch: str) -> tuple[Any, ...]:
        tim: list[tuple[str, float]] = []
        warn: list[str] = []
        done = _identify_and_design(
            ident, held, plant_log, ch, files, tim, warn, limits, controllers
        )
        return (*done, tim, warn)

    from piezoid.parallel import map_outcomes

    outcomes = map_outcomes(one, channels, jobs)
    for ok, value in outcomes:
        if not ok:
            raise value
        hdocs, pdoc, cdocs, tim, warn = value
        timings += tim
        warnings += warn
        per.append(
            {
                "plant": (pdoc["tf"]["num"], pdoc["tf"]["den"]),
                "controllers": cdocs,
                "hysteresis": model_from_artifact(hdocs[0], "forward"),
                "feedforward": model_from_artifact(hdocs[1], "inverse"),
            }
        )
        hdocs_all.append(hdocs)
        pdocs.append(pdoc)
        cdocs_all.append(cdocs)
    t3 = time.perf_counter()
    progress.stage("pose validation")
    if stage is None and d.name in ("ttp",):
        stage = d.name
    st = None
    if stage:
        from piezoid.stage import load_stage

        st = load_stage(stage)
    pose = default_pose(ts)
    l_mm, h_mm = (st.l_mm, st.h_mm) if st is not None else (89.0, 77.0)
    vals, pmetrics, traces = run_pose_validation(per, pose, ts, stage=st, l_mm=l_mm, h_mm=h_mm)
    body = pose_report_document(
        channels,
        vals,
        pmetrics,
        plant_docs=pdocs,
        controllers=cdocs_all,
        hysteresis_docs=hdocs_all,
        criteria=dict(criteria or {}),
    )
    doc = make_artifact(
        "report",
        body,
        provenance={"dataset": d.name, "stage": stage, "ts": ts, "pose": "default_pose"},
    )
    save_artifact(files["report_json"], doc)
    images = pose_images(channels, vals, pose, traces, pdocs, ts)
    write_atomic(files["report"], html_with_build(render_html(doc, images)))
    timings.append(
        (
            "pose validation and report" + (f" (on stage {stage})" if stage else ""),
            time.perf_counter() - t3,
        )
    )
    timings.append(("total", time.perf_counter() - t0))
    written = {k: str(v) for k, v in files.items() if will_exist(v)}
    return PipelineResult(written, timings, warnings, doc["summary"])
