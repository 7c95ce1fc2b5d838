"""API functions that make files: simulated logs, drives, predictions, C sources, summaries.

``piezoid simulate``, ``excitation``, ``predict``, ``export-c`` and ``info`` parse their
options and call one function here; the function does the work and returns a result
whose ``save(path)`` writes the command's bytes. They are re-exported by
:mod:`piezoid.api` (``pz.simulate``, ``pz.excitation``, ...).
"""

from __future__ import annotations

import hashlib
import re
import shlex
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from piezoid.errors import ArtifactError, OutputExistsError, ParameterError

__all__ = [
    "CExportSet",
    "CsvLog",
    "ExcitationPlan",
    "FrfFile",
    "convert",
    "excitation",
    "excitation_plan",
    "export_c",
    "info",
    "predict",
    "simulate",
]

#: The column line of every drive file's header.
DRIVE_COLUMNS_COMMENT = (
    "t_s: time [s]; u_V: command voltage [V] (17 significant digits); "
    "frequency_hz: stepped-sine segment [Hz], 0 on ramps"
)


@dataclass
class CsvLog:
    """A log or drive file as piezoid writes it: columns, print formats, header comments.

    Not an artifact: a CSV file, written by :meth:`save`.
    """

    #: Column name -> samples, in file order.
    columns: dict[str, Any]
    #: Column name -> printf format of its values.
    formats: dict[str, str]
    #: Header comment lines (the first one says how the file was made).
    comments: list[str]
    #: What the command prints (counts, rates [Hz], ranges [V], metrics).
    summary: dict[str, Any] = field(default_factory=dict)
    #: Warnings to show the user (e.g. clipped samples), one line each.
    warnings: list[str] = field(default_factory=list)

    def save(self, path: str | Path) -> Path:
        """Write the CSV atomically; returns the path."""
        from piezoid.data import write_log

        write_log(str(path), self.columns, self.formats, comments=self.comments)
        return Path(path)


@dataclass
class FrfFile:
    """A frequency response as piezoid writes it (``freq_hz, re, im, mag_db, phase_deg``)."""

    #: The response (:class:`piezoid.plant.frfio` FRF: frequencies [Hz], complex values).
    frf: Any
    #: Header comment lines.
    comments: list[str]
    #: What the command prints (kind, points).
    summary: dict[str, Any] = field(default_factory=dict)

    def save(self, path: str | Path) -> Path:
        """Write the CSV atomically; returns the path."""
        from piezoid.plant.frfio import write_frf

        write_frf(str(path), self.frf, comments=self.comments)
        return Path(path)


def convert(path: str | Path, *, read: Callable[[str], Any] | None = None) -> CsvLog | FrfFile:
    """A log or an FRF in any supported layout, under piezoid's own names (``convert``).

    Parameters
    ----------
    path : str or Path
        A log (CSV, instrument export, .mat) or an FRF (CSV or .mat).
    read : callable, optional
        Reads a log given by path (default :func:`piezoid.api.read_log`).

    Returns
    -------
    CsvLog or FrfFile
        A log as ``t_s``, ``u_*`` [V], ``y_*`` [µm] (``summary``: n, fs_hz [Hz]); an FRF
        as ``freq_hz, re, im, mag_db, phase_deg`` (``summary``: points). The header
        names the source (and a log's sha256).
    """
    from piezoid.plant.frfio import is_frf_file

    text = str(path)
    if is_frf_file(text):
        from piezoid.plant.frfio import read_frf

        frf = read_frf(text)
        comments = [f"converted by piezoid from {text}"]
        return FrfFile(frf, comments, {"kind": "frf", "points": int(frf.freq_hz.size)})
    from piezoid.data import canonical_columns

    if read is None:
        from piezoid.api import read_log as read
    log = read(text)
    cols, fmt = canonical_columns(log)
    note = "resampled onto a uniform grid; " if log.resampled else ""
    if log.origin:
        note = f"{log.origin}; {note}"
    comments = [f"converted by piezoid from {log.source}; {note}sha256 {log.sha256}"]
    return CsvLog(cols, fmt, comments, {"kind": "log", "n": log.n, "fs_hz": log.fs})


# ---------------------------------------------------------------- simulate


def simulate(
    stage: Any,
    *,
    signal: Any = None,
    drive: str | Path | None = None,
    fs: float | None = None,
    allow_jitter: bool = False,
    seed: int = 0,
    command: str = "piezoid simulate",
) -> CsvLog:
    """Run an excitation or a drive file through a virtual stage (``piezoid simulate``).

    Parameters
    ----------
    stage : str, Path or piezoid.stage.StageSpec
        A built-in stage name (``stack-a``, ``ttp``, ``walking``), a stage file or a spec.
    signal : piezoid.excitation.SignalSpec, optional
        The excitation (its ``fs_hz`` [Hz] is the sample rate). Give this or ``drive``.
    drive : str or Path, optional
        A drive file (``t_s``, ``u_V`` or ``u_<channel>_V``, e.g. from ``piezoid excitation``).
    fs : float, optional
        Sample rate [Hz] of a drive file without a time column.
    allow_jitter : bool
        Resample a drive whose sample period varies by more than 1 %.
    seed : int
        Seed of the sensor noise.
    command : str
        First header line of the log (the command that made it).

    Returns
    -------
    CsvLog
        ``t_s``, ``u_V`` [V], ``y_um`` [µm] (per actuator on a multi-actuator stage);
        ``summary`` has stage, signal, drive, n, fs_hz, channels, clipped (samples per
        channel) and the signal's parameters.
    """
    from piezoid.stage import StageSpec, check_sample_rate, load_stage, log_columns
    from piezoid.stage import simulate as run_stage

    if (signal is None) == (drive is None):
        raise ParameterError("simulate needs one of signal= or drive=")
    st = stage if isinstance(stage, StageSpec) else load_stage(str(stage))
    if drive is not None:
        from piezoid.excitation import check_drive, read_drive

        dr = read_drive(str(drive), fs_hz=fs, allow_jitter=allow_jitter)
        u_cmd = check_drive(dr, st)
        rate, freq = dr.fs_hz, dr.frequency_hz
        what = [f"drive {dr.source} (sha256 {dr.params['sha256']})"]
        params: dict[str, Any] = {"drive": dr.source, "columns": dr.params["columns"]}
    else:
        rate = float(signal.fs_hz)
        check_sample_rate(st, rate)
        exc = signal.generate()
        u_cmd, freq = exc.u, exc.frequency_hz
        what, params = [], exc.params
    result = run_stage(st, u_cmd, rate, seed=seed)
    cols, fmt = log_columns(result, freq)
    comments = [
        command,
        f"stage {st.name}; {len(result.channels)} actuator(s); fs {rate!r} Hz; seed {seed}",
        *what,
        "t_s: time [s]; u: applied (clipped) voltage [V]; y: measured displacement [um]",
    ]
    clipped = dict(zip(result.channels, result.n_clipped, strict=True))
    summary = {
        "stage": st.name,
        "signal": None if drive is not None else signal.name,
        "drive": None if drive is None else str(drive),
        "n": int(result.t.size),
        "fs_hz": rate,
        "channels": list(result.channels),
        "clipped": clipped,
        "params": params,
    }
    warnings = [
        f"{n} samples of {ch} clipped to the amplifier range" for ch, n in clipped.items() if n
    ]
    return CsvLog(cols, fmt, comments, summary, warnings)


# ---------------------------------------------------------------- excitation


def _drive_file(drive: Any, command: str) -> CsvLog:
    """Columns, header and summary of one drive; its range [V] and slew [V/s] computed once."""
    from piezoid.excitation import drive_columns, max_slew

    cols, fmt = drive_columns(drive)
    lo, hi = float(drive.u.min()), float(drive.u.max())
    slew = max_slew(drive.u, drive.fs_hz)
    comments = [
        command,
        f"fs {drive.fs_hz!r} Hz; {drive.t.size} samples ({drive.duration_s:.6g} s); "
        f"u {lo:.6g} to {hi:.6g} V; max |du/dt| {slew:.6g} V/s",
        DRIVE_COLUMNS_COMMENT,
        *(f"limited: {a}" for a in drive.adjustments),
    ]
    summary = {
        "n": int(drive.t.size),
        "fs_hz": drive.fs_hz,
        "duration_s": drive.duration_s,
        "range_v": [lo, hi],
        "max_slew_v_per_s": slew,
        "adjustments": list(drive.adjustments),
        "params": drive.params,
    }
    return CsvLog(cols, fmt, comments, summary, [f"limited: {a}" for a in drive.adjustments])


def excitation(
    signal: Any,
    limits: Any,
    *,
    limit: bool = False,
    rest_v: float | None = None,
    ramp_s: float = 0.0,
    command: str = "piezoid excitation",
) -> CsvLog:
    """A drive file to play on a real stage, within the bench's limits (``piezoid excitation``).

    Parameters
    ----------
    signal : piezoid.excitation.SignalSpec
        The excitation: name, sample rate [Hz], range [V], frequencies [Hz], ...
    limits : piezoid.excitation.BenchLimits
        Amplifier range [V], largest slew [V/s] and frequency [Hz].
    limit : bool
        Change a signal beyond a limit (scale, drop, clip, rate-limit) instead of
        refusing it; every change is listed in ``summary["adjustments"]``.
    rest_v : float, optional
        Rest voltage [V] before and after the drive (default: ``limits.v_min``).
    ramp_s : float
        Raised-cosine soft start and stop [s] from and to ``rest_v``.
    command : str
        First header line of the file.

    Returns
    -------
    CsvLog
        ``t_s``, ``u_V`` (and ``frequency_hz`` for a stepped sine); ``summary`` has signal,
        n, fs_hz, duration_s, range_v, max_slew_v_per_s, adjustments and params.

    Raises
    ------
    ParameterError
        The signal exceeds a limit and ``limit`` is False (the message says by how much).
    """
    from piezoid.excitation import apply_limits

    rest = limits.v_min if rest_v is None else float(rest_v)
    drive = apply_limits(signal, limits, limit=limit, rest_v=rest, ramp_s=ramp_s)
    out = _drive_file(drive, command)
    out.summary = {"signal": signal.name, **out.summary}
    return out


@dataclass
class ExcitationPlan:
    """The drives of an identification and its ``plan.json`` (``excitation --plan``)."""

    #: The ``excitation-plan`` document (files, limits, durations, commands).
    doc: dict[str, Any]
    #: File name -> drive, in plan order.
    drives: dict[str, CsvLog]

    @property
    def warnings(self) -> list[str]:
        """Every change a limit made, as ``limited: <stem>: <change>``."""
        return [
            f"limited: {name.removesuffix('.drive.csv')}: {a}"
            for name, d in self.drives.items()
            for a in d.summary["adjustments"]
        ]

    def save(self, out_dir: str | Path) -> Path:
        """Write every drive and ``plan.json`` into ``out_dir`` (created); returns it."""
        import json

        from piezoid.artifacts import write_atomic

        out = Path(out_dir)
        out.mkdir(exist_ok=True)
        for name, d in self.drives.items():
            d.save(out / name)
        write_atomic(out / "plan.json", json.dumps(self.doc, indent=2, allow_nan=False) + "\n")
        return out


def _fmt(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        if value and isinstance(value[0], (list, tuple)):
            return ",".join(":".join(_fmt(v) for v in d) for d in value)
        sep = ":" if len(value) == 2 and not isinstance(value, list) else ","
        return sep.join(_fmt(v) for v in value)
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


def _item_command(
    item: Any, fs: float, limits: Any, limit: bool, rest: float, ramp_s: float
) -> str:
    """A ``piezoid excitation`` command that makes this plan file on its own."""
    parts = ["piezoid", "excitation"]
    for key, value in item.options.items():
        flag = {"band": "--band", "n": "--n"}.get(key, f"--{key}")
        parts += [flag, _fmt(value)]
    parts += ["--fs", _fmt(fs)]
    parts += ["--vmin", _fmt(limits.v_min), "--vmax", _fmt(limits.v_max)]
    if limits.max_slew_v_per_s is not None:
        parts += ["--max-slew", _fmt(limits.max_slew_v_per_s)]
    if limits.max_freq_hz is not None:
        parts += ["--max-freq", _fmt(limits.max_freq_hz)]
    if limit:
        parts.append("--limit")
    if ramp_s > 0:
        parts += ["--ramp", _fmt(ramp_s), "--rest", _fmt(rest)]
    return " ".join(shlex.quote(p) for p in parts)


def _resonances(path: str, fs_hz: float) -> tuple[list[float], str]:
    """Lightly damped resonances [Hz] of a plant artifact, below 0.4 fs, and its sha256."""
    from piezoid.artifacts import load_artifact

    doc = load_artifact(path, "plant-model")
    res = doc.get("resonances") or []
    freqs = sorted(
        float(r["freq_hz"])
        for r in res
        if isinstance(r, dict)
        and float(r.get("zeta", 1.0)) < 0.3
        and 0 < r["freq_hz"] < 0.4 * fs_hz
    )
    if not freqs:
        raise ArtifactError(
            f"{Path(path).name}: no lightly damped resonance (zeta < 0.3) below 0.4 fs = "
            f"{0.4 * fs_hz:g} Hz to refine around"
        )
    return freqs, hashlib.sha256(Path(path).read_bytes()).hexdigest()


def excitation_plan(
    limits: Any,
    *,
    fs: float = 5000.0,
    quick: bool = False,
    refine: str | Path | None = None,
    limit: bool = False,
    rest_v: float | None = None,
    ramp_s: float = 0.0,
    check: Callable[[list[str]], None] | None = None,
) -> ExcitationPlan:
    """Every drive an identification needs (``piezoid excitation --plan identification``).

    Parameters
    ----------
    limits : piezoid.excitation.BenchLimits
        Amplifier range [V], largest slew [V/s] and frequency [Hz].
    fs : float
        Sample rate [Hz] of every drive.
    quick : bool
        Short signals and a coarse stepped-sine grid.
    refine : str or Path, optional
        A plant artifact of a first fit: dense stepped-sine grids are added around its
        lightly damped resonances (zeta < 0.3, below 0.4 fs).
    limit, rest_v, ramp_s
        As in :func:`excitation`.
    check : callable, optional
        Called with the file names the plan writes (drives, then ``plan.json``) before
        any drive is shaped, e.g. to refuse existing outputs first.

    Returns
    -------
    ExcitationPlan
        ``.save(dir)`` writes ``<name>.drive.csv`` per drive and ``plan.json``.
    """
    from piezoid.excitation import dense_grid, identification_plan, plan_document

    rest = limits.v_min if rest_v is None else float(rest_v)
    refined = None
    dense: list[tuple[float, float, float]] = []
    if refine:
        freqs, sha = _resonances(str(refine), fs)
        dense = [dense_grid(f, fs) for f in freqs]
        refined = {
            "plant": Path(str(refine)).name,
            "sha256": sha,
            "resonances_hz": freqs,
            "dense_hz": [list(d) for d in dense],
        }
    items = identification_plan(fs, limits, quick=quick, dense=dense)
    names = [f"{it.stem}.drive.csv" for it in items]
    if check is not None:
        check([*names, "plan.json"])
    from piezoid.excitation import apply_limits

    shaped = []
    for it in items:
        try:
            shaped.append(apply_limits(it.spec, limits, limit=limit, rest_v=rest, ramp_s=ramp_s))
        except ParameterError as exc:
            raise ParameterError(f"plan file {it.stem}.drive.csv: {exc}") from None
    commands = [_item_command(it, fs, limits, limit, rest, ramp_s) for it in items]
    doc = plan_document(
        "identification",
        items,
        shaped,
        limits=limits,
        rest_v=rest,
        ramp_s=ramp_s,
        commands=commands,
        refine=refined,
    )
    drives = {n: _drive_file(d, c) for n, d, c in zip(names, shaped, commands, strict=True)}
    return ExcitationPlan(doc, drives)


# ---------------------------------------------------------------- predict


def predict(
    model: Any,
    log: Any,
    *,
    direction: str | None = None,
    history: Any = None,
    initial: str = "zero",
    score_all: bool = False,
    read: Callable[[str], Any] | None = None,
) -> CsvLog:
    """A hysteresis model's output on a log, next to the measurement (``piezoid predict``).

    Parameters
    ----------
    model : str, Path, dict or piezoid.results.HysteresisFit
        A hysteresis-model artifact (file, document or fit).
    log : str, Path or piezoid.data.Log
        The log to run the model on: drive [V], displacement [µm].
    direction : {"forward", "inverse"}, optional
        Direction to run (default: the model's; PI and MPI run either way).
    history : str, Path or piezoid.data.Log, optional
        An earlier log at the same sample period whose input is run first to set the
        model's state; the prediction covers ``log`` only and is scored from its start.
    initial : {"zero", "periodic"}
        State before ``log`` (or ``history``): the model's own, or ``log``'s input run once
        first (a periodic log).
    score_all : bool
        Score every sample (default: from where the input has visited its minimum and
        maximum, unless the state is set by ``history`` or ``initial="periodic"``).
    read : callable, optional
        Reads a log given by path (default :func:`piezoid.api.read_log`).

    Returns
    -------
    CsvLog
        ``t_s, u_V, y_um, y_model_um`` (inverse: ``t_s, y_um, u_V, u_model_V``);
        ``summary`` has model, direction, source, metrics (RMSE [µm or V], ...),
        scored_from_s [s] and scoring_notes.
    """
    from piezoid.artifacts import load_artifact
    from piezoid.hysteresis.fitting import io_for, model_from_artifact
    from piezoid.hysteresis.scoring import predict_after, score_start
    from piezoid.metrics import fit_metrics

    if isinstance(model, (str, Path)):
        doc, where = load_artifact(str(model), "hysteresis-model"), str(model)
    else:
        doc = model if isinstance(model, dict) else model.to_artifact()
        where = getattr(model, "path", None) or "model"
    if read is None:
        from piezoid.api import read_log as read
    direction = direction or doc["direction"]
    predictor = model_from_artifact(doc, direction)
    lg = read(str(log)) if isinstance(log, (str, Path)) else log
    sigma = float(doc.get("fit", {}).get("smooth_sigma_samples", 0.0))
    x, target = io_for(lg, direction, sigma)
    before = None
    if history is not None:
        earlier = read(str(history)) if isinstance(history, (str, Path)) else history
        if abs(earlier.dt - lg.dt) > 1e-6 * lg.dt:
            raise ParameterError(
                f"{earlier.source}: sampled at {earlier.dt:g} s, {lg.source} at {lg.dt:g} s"
            )
        before = io_for(earlier, direction, sigma)[0]
    periodic = initial == "periodic"
    out = predict_after(predictor, x, lg.dt, history=before, periodic=periodic)
    k0, notes = score_start(
        doc["model"],
        direction,
        x,
        {**doc.get("params", {}), **doc.get("fit", {}).get("tdnn_options", {})},
        score_all=score_all or before is not None or periodic,
    )
    if direction == "forward":
        cols = {"t_s": lg.t, "u_V": lg.u, "y_um": lg.y, "y_model_um": out}
    else:
        cols = {"t_s": lg.t, "y_um": lg.y, "u_V": lg.u, "u_model_V": out}
    summary = {
        "model": doc["model"],
        "direction": direction,
        "source": lg.source,
        "metrics": fit_metrics(target[k0:], out[k0:]),
        "scored_from_s": float(lg.t[k0]),
        "scoring_notes": notes,
    }
    comment = f"piezoid predict: {doc['model']} {direction} model {where} on {lg.source}"
    return CsvLog(cols, dict.fromkeys(cols, "%.10g"), [comment], summary)


# ---------------------------------------------------------------- export-c


def _label(doc: dict[str, Any], k: int) -> str:
    chans = [
        c for c in doc.get("provenance", {}).get("plant_provenance", {}).get("channels", []) if c
    ]
    name = chans[0] if len(chans) == 1 else f"axis{k + 1}"
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_") or f"axis{k + 1}"


def channel_files(
    controllers: Sequence[str], hysteresis: Sequence[str] = ()
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``NAME.json`` -> every ``NAME.<channel>.json`` beside it; hysteresis paths alike."""
    from piezoid.channels import tagged_path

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
    ctl = tuple(tagged_path(str(base), c) for c in chans)
    hyst = tuple(tagged_path(hysteresis[0], c) for c in chans) if hysteresis else ()
    return ctl, hyst


@dataclass
class CExportSet:
    """C99 sources of one or more controllers (``piezoid export-c``)."""

    #: One :class:`piezoid.export.CExport` per controller (header, source, prefix, ...).
    exports: list[Any]
    #: Controller paths, in order.
    controllers: list[str]
    #: Hysteresis paths (one per controller) or empty.
    hysteresis: list[str]
    #: ``float`` or ``double``.
    precision: str

    def file_names(self) -> list[str]:
        """Every file :meth:`save` writes (header, source per controller)."""
        return [n for e in self.exports for n in (e.header_name, e.source_name)]

    def rows(self, out_dir: str | Path) -> list[dict[str, Any]]:
        """Per controller: its files in ``out_dir``, step function names and precision."""
        out = Path(out_dir)
        return [
            {
                "controller": p,
                "hysteresis": self.hysteresis[k] if self.hysteresis else None,
                "header": str(out / e.header_name),
                "source": str(out / e.source_name),
                "step": f"{e.prefix}_ctl_step",
                "ff_step": f"{e.prefix}_ff_step" if e.multirate else None,
                "precision": self.precision,
            }
            for k, (p, e) in enumerate(zip(self.controllers, self.exports, strict=True))
        ]

    def save(self, out_dir: str | Path) -> Path:
        """Write every header and source into ``out_dir`` (created), atomically."""
        from piezoid.artifacts import write_atomic

        out = Path(out_dir)
        out.mkdir(exist_ok=True)
        for e in self.exports:
            write_atomic(out / e.header_name, e.header)
            write_atomic(out / e.source_name, e.source)
        return out


def export_c(
    controllers: Sequence[str | Path],
    hysteresis: Sequence[str | Path] = (),
    *,
    single: bool = False,
    channel_all: bool = False,
    out_dir: str | Path | None = None,
) -> CExportSet:
    """C99 source of controllers and their inverse-hysteresis feedforward (``export-c``).

    Parameters
    ----------
    controllers : sequence of str or Path
        Controller artifacts; with several (one per actuator) each gets its own names,
        ``piezoid_<channel>_ctl_step`` and so on.
    hysteresis : sequence of str or Path
        Hysteresis models whose inverse is the feedforward, one per controller, in the
        same order, identified at the feedforward period [s].
    single : bool
        Single precision (``float``) throughout.
    channel_all : bool
        ``controllers`` is one ``NAME.json``: export every ``NAME.<channel>.json``
        beside it (and ``H.<channel>.json`` for a hysteresis ``H.json``).
    out_dir : str or Path, optional
        The directory the files will go to, checked before any work (it must be a
        directory or not exist yet, in an existing parent).

    Returns
    -------
    CExportSet
        ``.save(dir)`` writes ``<prefix>_ctl.h`` and ``<prefix>_ctl.c`` per controller.
    """
    from piezoid.artifacts import load_artifact
    from piezoid.export import Source
    from piezoid.export import export_c as generate

    ctl_paths = tuple(str(p) for p in controllers)
    hyst_paths = tuple(str(p) for p in hysteresis)
    if channel_all:
        ctl_paths, hyst_paths = channel_files(ctl_paths, hyst_paths)
    if hyst_paths and len(hyst_paths) != len(ctl_paths):
        raise ParameterError(
            f"--hysteresis given {len(hyst_paths)} times for {len(ctl_paths)} "
            "controllers; give one per controller, in the same order"
        )
    if out_dir is not None:
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise OutputExistsError(f"{out}: exists and is not a directory")
        if not out.parent.is_dir():
            raise OutputExistsError(f"{out}: directory {out.parent} does not exist")

    def source(path: str, doc: dict[str, Any], name: str) -> Any:
        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        return Source(Path(path).name, doc["piezoid"], name, digest)

    several = len(ctl_paths) > 1
    exports, labels = [], []
    for k, path in enumerate(ctl_paths):
        ctl = load_artifact(path, "controller")
        srcs = [source(path, ctl, str(ctl.get("method")))]
        hyst = None
        hpath = hyst_paths[k] if hyst_paths else None
        if hpath is not None:
            hyst = load_artifact(hpath, "hysteresis-model")
            srcs.append(source(hpath, hyst, f"{hyst.get('model')} {hyst.get('direction')}"))
        label = _label(ctl, k)
        while several and label in labels:
            label = f"{label}_{k + 1}"
        labels.append(label)
        try:
            exports.append(
                generate(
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
    return CExportSet(exports, list(ctl_paths), list(hyst_paths), "float" if single else "double")


# ---------------------------------------------------------------- info


def info(path: str | Path, *, read: Callable[[str], Any] | None = None) -> dict[str, Any]:
    """What a log, an FRF, a drive file or an artifact holds (``piezoid info``).

    Parameters
    ----------
    path : str or Path
        An artifact (``.json``), an FRF (``freq_hz|w_rad_s, re, im`` or a .mat), a drive
        file of ``piezoid excitation``, or a log (CSV, instrument export, .mat).
    read : callable, optional
        Reads a log given by path (default :func:`piezoid.api.read_log`).

    Returns
    -------
    dict
        Artifact: kind, schema, version, provenance, fields. FRF (``kind`` "frf"):
        points, band [Hz], peak magnitude and its frequency [Hz]. Drive (``kind``
        "drive"): n, fs_hz, duration_s, channels, range_v [V], max_slew_v_per_s.
        Log: n, fs_hz, duration_s, channels, per-signal role, unit, min, max, mean,
        rms(ac). Files are named by ``file``.
    """
    text = str(path)
    if Path(text).suffix.lower() == ".json":
        from piezoid.artifacts import load_artifact, summarize_artifact

        return summarize_artifact(load_artifact(text))
    from piezoid.plant.frfio import is_frf_file

    if is_frf_file(text):
        from piezoid.plant.frfio import frf_summary, read_frf

        return {"file": Path(text).name, "kind": "frf", **frf_summary(read_frf(text))}
    from piezoid.excitation.drivefile import is_drive_file

    if is_drive_file(text):
        from piezoid.excitation.drivefile import drive_summary, read_drive

        return {"file": Path(text).name, **drive_summary(read_drive(text))}
    from piezoid.data import summarize_log

    if read is None:
        from piezoid.api import read_log as read
    return summarize_log(read(text))
