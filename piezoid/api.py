"""The Python API: ``import piezoid as pz``.

Logs in, typed results out (:mod:`piezoid.results`); every result saves the same
artifact bytes as the matching CLI command for the same inputs.

>>> import piezoid as pz                                      # doctest: +SKIP
>>> log = pz.read_log("datasets/stack-a/ident_multirate.csv")  # doctest: +SKIP
>>> hyst = pz.fit_hysteresis(log, model="pi")                  # doctest: +SKIP
>>> hyst.metrics["train"]["rmse"]                              # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from piezoid.api_files import (
    convert,
    excitation,
    excitation_plan,
    export_c,
    info,
    predict,
    simulate,
)
from piezoid.errors import FitError, ParameterError
from piezoid.progress import advance as progress_advance
from piezoid.progress import stage as progress_stage
from piezoid.results import Design, HysteresisFit, PlantFit, Validation, load

__all__ = [
    "compare_hysteresis",
    "compensate",
    "compensate_pose",
    "convert",
    "design_controller",
    "design_controller_all",
    "excitation",
    "excitation_plan",
    "export_c",
    "fit_hysteresis",
    "fit_hysteresis_all",
    "fit_plant",
    "fit_plant_all",
    "info",
    "label_plants",
    "load",
    "pipeline",
    "predict",
    "read_log",
    "simulate",
    "validate",
]

#: TDNN options of ``fit-hysteresis`` (del Rio et al., Micromachines 2025): the API uses
#: the same defaults so both write the same artifact.
TDNN_DEFAULTS: dict[str, Any] = {
    "delays": 25,
    "hidden": 10,
    "epochs": 1000,
    "seed": 0,
    "division": "contiguous",
    "memory_operators": 0,
}


def read_log(path: str | Path, *, channel: str | None = None, **options: Any) -> Any:
    """Read and validate a CSV log (:func:`piezoid.data.read_log`).

    Parameters
    ----------
    path : str or Path
        The CSV file (time [s], drive voltage [V], displacement [µm], ...).
    channel : str, optional
        Keep only this actuator channel of a multi-channel log.
    **options
        ``time_col``, ``input_col``, ``output_col``, ``frequency_col``, ``fs``,
        ``allow_jitter`` as in :func:`piezoid.data.read_log`.

    Returns
    -------
    piezoid.data.Log
    """
    from piezoid.data import read_log as _read

    log = _read(path, **options)
    return log.channel(channel) if channel else log


def _as_log(log: Any) -> Any:
    return read_log(log) if isinstance(log, (str, Path)) else log


#: What the fit functions hand back as they go (warnings): one line of text each.
Report = Callable[[str], None]
#: ``(channel, message)`` of a failed channel of a multi-channel run.
ChannelError = Callable[[Any, str], None]


def fit_hysteresis(
    log: Any,
    model: str = "pi",
    direction: str = "forward",
    *,
    validate: Sequence[Any] = (),
    train_range: tuple[float | None, float | None] = (None, None),
    n_operators: int | None = None,
    n_deadzones: int = 15,
    smooth_sigma: float | None = None,
    initial: str = "zero",
    refine: bool = True,
    tdnn: dict[str, Any] | None = None,
    creep: str | int = "none",
    bootstrap: int = 0,
    level: float = 0.9,
    seed: int = 0,
    score_all: bool = False,
    accept_poor_fit: bool = False,
    progress: Callable[[int, float, float], None] | None = None,
    report: Report | None = None,
) -> HysteresisFit | tuple[HysteresisFit, HysteresisFit]:
    """Fit a hysteresis model to a log (``piezoid fit-hysteresis``).

    Parameters
    ----------
    log : Log or path
        Identification data, one channel (voltage u [V], displacement y [µm]).
    model : str
        A name of :data:`piezoid.registry.HYSTERESIS_MODELS` (``pi``, ``mpi``, ``rdpi``,
        ``tdnn``).
    direction : {"forward", "inverse", "both"}
        ``forward``: voltage -> displacement; ``inverse``: displacement -> voltage;
        ``both``: the two, returned as ``(forward, inverse)`` (as ``--direction both``:
        the inverse is identified on swapped data for RDPI and TDNN, analytic for PI and
        modified PI).
    validate : sequence of Log or path
        Held-out logs, evaluated into ``metrics["validation"]``.
    train_range : (float or None, float or None)
        Fit on this time window of the log only [s].
    n_operators, n_deadzones, smooth_sigma, initial, refine
        As :func:`piezoid.hysteresis.fitting.fit_log`.
    tdnn : dict, optional
        TDNN options over :data:`TDNN_DEFAULTS` (its ``seed`` defaults to ``seed``).
    creep : "none", "auto" or int
        Creep lags identified with the weights (pi, mpi, rdpi; ``--creep``):
        :func:`piezoid.hysteresis.creep.choose_creep`.
    bootstrap : int
        Bootstrap replicates for parameter intervals (0: none; ``--bootstrap``), stored
        in the artifact's ``uncertainty``.
    level : float
        Coverage of the bootstrap intervals (0.9: 5th to 95th percentile).
    seed : int
        Seed of the bootstrap resampling and, unless ``tdnn`` sets one, of the TDNN
        initialisation (as ``--seed``).
    score_all : bool
        Score held-out logs from their first sample (``--score-all``; default: from
        where the input has visited its extremes, so the unknown initial state no
        longer matters).
    accept_poor_fit : bool
        Keep a fit whose training R² is below 0.5, the reason in the artifact's
        ``warnings`` (``--accept-poor-fit``); without it such a fit raises
        :class:`~piezoid.errors.PoorFitError`.
    progress : callable, optional
        TDNN training progress ``(epoch, mse, mu)``.
    report : callable, optional
        Called with each warning as it arises (creep not identifiable, held-out rates
        beyond the identification's); the artifact records them either way.

    Returns
    -------
    HysteresisFit, or (HysteresisFit, HysteresisFit) for ``direction="both"``
    """
    if direction not in ("forward", "inverse", "both"):
        raise ParameterError(f"direction must be forward, inverse or both, got {direction!r}")
    lg = _as_log(log)
    found = fit_hysteresis_all(
        lg,
        model,
        direction,
        channel=None,
        validate=validate,
        train_range=train_range,
        n_operators=n_operators,
        n_deadzones=n_deadzones,
        smooth_sigma=smooth_sigma,
        initial=initial,
        refine=refine,
        tdnn=tdnn,
        creep=creep,
        bootstrap=bootstrap,
        level=level,
        seed=seed,
        score_all=score_all,
        accept_poor_fit=accept_poor_fit,
        progress=progress,
        report=report,
    )
    fits = found[None]
    return (fits[0], fits[1]) if direction == "both" else fits[0]


def fit_hysteresis_all(
    log: Any,
    model: str = "pi",
    direction: str = "forward",
    *,
    channel: str | None = "all",
    validate: Sequence[Any] = (),
    train_range: tuple[float | None, float | None] = (None, None),
    n_operators: int | None = None,
    n_deadzones: int = 15,
    smooth_sigma: float | None = None,
    initial: str = "zero",
    refine: bool = True,
    tdnn: dict[str, Any] | None = None,
    creep: str | int = "none",
    bootstrap: int = 0,
    level: float = 0.9,
    seed: int = 0,
    score_all: bool = False,
    accept_poor_fit: bool = False,
    progress: Callable[[int, float, float], None] | None = None,
    report: Report | None = None,
    outputs: Callable[[str | None], dict[str, str]] | None = None,
    jobs: int = 1,
    on_channel_error: ChannelError | None = None,
) -> dict[str | None, list[HysteresisFit]]:
    """Fit a hysteresis model to every channel of a log, in one or both directions.

    What ``piezoid fit-hysteresis`` runs (``--channel all``, ``--direction both``,
    ``--jobs``); :func:`fit_hysteresis` is its one-channel, one-direction case. The
    options are those of :func:`fit_hysteresis`; the others:

    Parameters
    ----------
    direction : {"forward", "inverse", "both"}
        ``both``: the forward and the inverse model of each channel (for PI and modified
        PI the bootstrap intervals of the shared forward parameters are computed once).
    channel : str or None
        ``"all"``: every channel of a multi-channel log (a held-out log with the same
        channels is split alike); a name: that channel; None: the log as it is (one
        channel).
    outputs : callable, optional
        ``outputs(channel) -> {direction: path}``: save each channel's artifacts there,
        once all its directions are fitted (so a failed channel writes nothing and the
        others still write theirs).
    jobs : int
        Worker processes, one channel each; the artifacts are the same bytes as with 1.
    on_channel_error : callable, optional
        ``(channel, message)`` for each failed channel (the others still run); a
        :class:`~piezoid.errors.PiezoidError` naming all failures follows.

    Returns
    -------
    dict
        Channel (None for the log as it is) -> the fits, in direction order
        (forward first for ``both``).
    """
    from piezoid.channels import channel_names, run_per_channel
    from piezoid.hysteresis.bootstrap import check_bootstrap

    if direction not in ("forward", "inverse", "both"):
        raise ParameterError(f"direction must be forward, inverse or both, got {direction!r}")
    directions = ["forward", "inverse"] if direction == "both" else [direction]
    check_bootstrap(bootstrap, level)
    lg = _as_log(log)
    held = [_as_log(v) for v in validate]
    if channel not in (None, "all"):
        lg = lg.channel(channel)
        held = [v.channel(channel) if v.n_channels > 1 else v for v in held]
    options = {
        "model": model,
        "directions": directions,
        "train_range": tuple(train_range),
        "fit": {
            "n_operators": n_operators,
            "n_deadzones": n_deadzones,
            "smooth_sigma": smooth_sigma,
            "initial": initial,
            "refine": refine,
            "tdnn": {**TDNN_DEFAULTS, "seed": seed, **(tdnn or {})},
            "creep": creep,
        },
        "bootstrap": bootstrap,
        "level": level,
        "seed": seed,
        "score_all": score_all,
        "accept_poor_fit": accept_poor_fit,
    }
    say = report or (lambda _message: None)

    def work(ch: str | None) -> list[HysteresisFit]:
        train = (lg.channel(ch) if ch else lg).between(*train_range)
        held_out = [v.channel(ch) if ch and v.n_channels > 1 else v for v in held]
        fits = _fit_directions(train, held_out, options, progress, say)
        if outputs is not None:
            paths = outputs(ch)
            for fit in fits:
                fit.save(paths[fit.direction])
        return fits

    return run_per_channel(channel_names(lg, channel), work, jobs, on_error=on_channel_error)


def _fit_directions(
    train: Any,
    held_out: list[Any],
    o: dict[str, Any],
    progress: Any,
    say: Report,
) -> list[HysteresisFit]:
    """One channel's fits, one per direction: fit, check, score, bootstrap, artifact."""
    from piezoid.checks import hysteresis_fit_problems, hysteresis_fit_warnings
    from piezoid.errors import PoorFitError
    from piezoid.hysteresis.fitting import evaluate, fit_log
    from piezoid.registry import hysteresis_spec
    from piezoid.results import hysteresis_artifact

    directions = o["directions"]
    shared: dict[str, Any] = {}
    out = []
    for direction in directions:
        progress_stage(f"fitting {o['model']} {direction} on {train.source}")
        fit = fit_log(train, o["model"], direction, progress=progress, **o["fit"])
        poor = hysteresis_fit_problems(fit.train)
        if poor and not o["accept_poor_fit"]:
            raise PoorFitError(
                f"{train.source}: {direction} {fit.model_name}: {'; '.join(poor)}; "
                "nothing written (--accept-poor-fit keeps it)"
            )
        creep_warning = fit.info.get("creep", {}).get("warning")
        if creep_warning and direction == directions[0]:
            say(f"warning: {train.source}: {creep_warning}")
        fit_warnings = hysteresis_fit_warnings(fit.train) + list(fit.info.get("warnings", []))
        for w in fit_warnings:
            say(f"warning: {train.source}: {direction} {fit.model_name}: {w}")
        if held_out:
            progress_stage(f"scoring {o['model']} {direction} on {len(held_out)} held-out logs")
        for note in fit.info.get("notes", []):
            say(f"note: {train.source}: {direction} {fit.model_name}: {note}")
        validation = [evaluate(fit, v, score_all=o["score_all"]) for v in held_out]
        for v in validation:
            if "warning" in v:
                say(f"warning: {v['file']}: {v['warning']}")
        uncertainty = None
        if o["bootstrap"] and "uncertainty" in shared:
            # an analytic-inverse model stores the forward parameters in both directions
            uncertainty = shared["uncertainty"]
        elif o["bootstrap"]:
            from piezoid.hysteresis.bootstrap import bootstrap_hysteresis

            uncertainty = bootstrap_hysteresis(
                fit,
                train,
                o["bootstrap"],
                level=o["level"],
                seed=o["seed"],
                n_deadzones=o["fit"]["n_deadzones"],
                refine=o["fit"]["refine"],
                tdnn={k: v for k, v in o["fit"]["tdnn"].items() if k != "seed"},
            )
            if hysteresis_spec(o["model"]).analytic_inverse:
                shared["uncertainty"] = uncertainty
        doc = hysteresis_artifact(
            fit,
            train,
            held_out,
            validation,
            o["train_range"],
            uncertainty=uncertainty,
            warnings=poor + fit_warnings,
        )
        out.append(
            HysteresisFit(doc, predictor=fit.predictor, train_log=train, held_out=held_out, fit=fit)
        )
    return out


def compare_hysteresis(
    log: Any,
    models: Sequence[str] = ("pi", "mpi", "rdpi", "tdnn"),
    direction: str = "forward",
    *,
    validate: Sequence[Any] = (),
    score_all: bool = False,
    epochs: int = 1000,
    seed: int = 0,
    creep: str | int = "none",
    report: Report | None = None,
) -> dict[str, Any]:
    """Fit several hysteresis models on one log and score them (``piezoid compare-hysteresis``).

    Every row is kept, also a fit that explains nothing (its ``warnings`` say so).

    Parameters
    ----------
    log : Log or path
        Identification data, one channel.
    models : sequence of str
        Names of :data:`piezoid.registry.HYSTERESIS_MODELS`.
    direction : {"forward", "inverse"}
    validate : sequence of Log or path
        Held-out logs.
    score_all : bool
        Score held-out logs from their first sample (as in :func:`fit_hysteresis`).
    epochs, seed : int
        TDNN epoch limit and initialisation seed.
    creep : "none", "auto" or int
        When not ``none``, each model that can identify creep is fitted twice, without
        and with these lags (rows ``pi`` and ``pi+creep``).
    report : callable, optional
        Called with each warning (a poor fit, creep not identifiable) as it arises.

    Returns
    -------
    dict
        ``train_file``, ``direction`` and ``models``: one row per fit with
        ``fit_seconds`` (wall time [s], approximate: it depends on the machine's
        load), ``train`` and ``validation`` metrics, and the creep time constants.
    """
    import time

    from piezoid.checks import hysteresis_fit_problems
    from piezoid.hysteresis.fitting import evaluate, fit_log
    from piezoid.registry import hysteresis_spec

    for m in models:
        hysteresis_spec(m)
    lg = _as_log(log)
    held = [_as_log(v) for v in validate]
    say = report or (lambda _message: None)
    variants = [(m, "none") for m in models]
    if creep != "none":
        variants = [
            v
            for m in models
            for v in ([(m, "none")] + ([(m, creep)] if hysteresis_spec(m).creep else []))
        ]
        import scipy.signal  # noqa: F401  (the creep lags' filter: imported outside the timing)
    rows = []
    for k, (m, c) in enumerate(variants):
        progress_advance(f"fitting {m}" + ("+creep" if c != "none" else ""), k, len(variants))
        t0 = time.perf_counter()
        fit = fit_log(lg, m, direction, tdnn={"epochs": epochs, "seed": seed}, creep=c)
        seconds = time.perf_counter() - t0
        row: dict[str, Any] = {
            "model": m if c == "none" else f"{m}+creep",
            "creep": str(c),
            "fit_seconds": seconds,
            "train": fit.train,
            "validation": [evaluate(fit, v, score_all=score_all) for v in held],
        }
        poor = hysteresis_fit_problems(fit.train)
        if poor:  # a comparison keeps every row, but says which fits explain nothing
            row["warnings"] = poor
            say(f"warning: {row['model']}: {lg.source}: {'; '.join(poor)}")
        info = fit.info.get("creep")
        if info:
            row["creep_time_constants_s"] = info["time_constants_s"]
            if "warning" in info:
                row["creep_warning"] = info["warning"]
                say(f"warning: {m}: {lg.source}: {info['warning']}")
        rows.append(row)
    progress_advance("models fitted", len(variants), len(variants))
    return {"train_file": lg.source, "direction": direction, "models": rows}


def fit_plant(
    log_or_frf: Any,
    nb: int = 2,
    na: int = 3,
    *,
    method: str = "auto",
    weights: str = "auto",
    band_hz: tuple[float | None, float | None] = (None, None),
    settle_cycles: float = 2.0,
    max_iter: int = 50,
    tol: float = 1e-8,
    allow_unstable: bool = False,
    delay: float | str = "none",
    allow_fast_poles: bool = False,
    bootstrap: int = 0,
    level: float = 0.9,
    seed: int = 0,
    accept_poor_fit: bool = False,
    report: Report | None = None,
) -> PlantFit:
    """Estimate the frequency response and fit ``B(s)/A(s)`` (``piezoid fit-plant``).

    Parameters
    ----------
    log_or_frf : Log, FRF, or path
        A log (voltage [V] in, displacement [µm] out), a measured FRF, or the path of
        either (an FRF CSV is recognised by its columns).
    nb, na : int
        Numerator and denominator degrees.
    method : {"auto", "stepped-sine", "correlation", "broadband", "frf"}
        FRF estimator; ``auto``: stepped-sine when the log has ``frequency_hz``, else
        broadband H1 (``frf`` for an FRF input).
    weights : {"auto", "ones", "coherence", "inv-mag2"}
        Fit weights; ``auto``: coherence when the estimate has one.
    band_hz : (float or None, float or None)
        Fit only this band [Hz].
    settle_cycles, max_iter, tol, allow_unstable
        As the ``fit-plant`` options.
    delay : {"none", "auto"} or float
        Dead time of ``B(s)/A(s)·e^(-sτ)``: none, fitted jointly, or fixed [s].
    allow_fast_poles : bool
        Keep poles above ten times the highest fitted frequency (``--allow-fast-poles``;
        ``accept_poor_fit`` keeps them too); without it such a fit raises
        :class:`~piezoid.errors.FitError`. A fit with fewer
        independent frequency points than parameters always raises
        :class:`~piezoid.plant.support.TooFewPointsError`.
    bootstrap : int
        Replicates of the FRF residual bootstrap (0: none; ``--bootstrap``), stored in
        the artifact's ``uncertainty``.
    level : float
        Coverage of the bootstrap intervals.
    seed : int
        Bootstrap seed.
    accept_poor_fit : bool
        Keep a fit that explains nothing (relative error > 0.5, or coherence < 0.5 at
        90 % of the frequencies), the reason in the artifact's ``warnings``
        (``--accept-poor-fit``); without it such a fit raises
        :class:`~piezoid.errors.PoorFitError`.
    report : callable, optional
        Called with the fit's notes (e.g. an order reduction that does not apply).

    Returns
    -------
    PlantFit
    """
    return fit_plant_all(
        log_or_frf,
        nb,
        na,
        channel=None,
        method=method,
        weights=weights,
        band_hz=band_hz,
        settle_cycles=settle_cycles,
        max_iter=max_iter,
        tol=tol,
        allow_unstable=allow_unstable,
        delay=delay,
        allow_fast_poles=allow_fast_poles,
        bootstrap=bootstrap,
        level=level,
        seed=seed,
        accept_poor_fit=accept_poor_fit,
        report=report,
    )[None]


def parse_delay(delay: float | str) -> float | str | None:
    """``delay=``: None (no dead time), ``"auto"``, or seconds (finite, >= 0)."""
    low = str(delay).strip().lower()
    if low in ("none", "0"):
        return None
    if low == "auto":
        return "auto"
    try:
        tau = float(low)
    except ValueError:
        raise ParameterError(
            f"delay must be none, auto or a number of seconds, got {delay!r}"
        ) from None
    if not (0 <= tau < float("inf")):
        raise ParameterError(f"delay must be a finite number of seconds >= 0, got {delay!r}")
    return tau


def fit_plant_all(
    log_or_frf: Any,
    nb: int = 2,
    na: int = 3,
    *,
    channel: str | None = "all",
    method: str = "auto",
    weights: str = "auto",
    band_hz: tuple[float | None, float | None] = (None, None),
    settle_cycles: float = 2.0,
    max_iter: int = 50,
    tol: float = 1e-8,
    allow_unstable: bool = False,
    delay: float | str = "none",
    allow_fast_poles: bool = False,
    bootstrap: int = 0,
    level: float = 0.9,
    seed: int = 0,
    accept_poor_fit: bool = False,
    report: Report | None = None,
    outputs: Callable[[str | None], dict[str, str | None]] | None = None,
    jobs: int = 1,
    on_channel_error: ChannelError | None = None,
    name: str | None = None,
) -> dict[str | None, PlantFit]:
    """Fit a plant to every channel of a log (``piezoid fit-plant --channel all``).

    :func:`fit_plant` is its one-channel case; the options are the same. The others:

    Parameters
    ----------
    channel : str or None
        ``"all"``: every channel of a multi-channel log; a name: that channel; None:
        the log (or FRF) as it is.
    outputs : callable, optional
        ``outputs(channel) -> {"output": path, "frf_out": path or None, "plot": path or
        None}``: save each channel's artifact there, and its FRF estimate as CSV and a
        Bode plot (PNG) where a path is given.
    jobs : int
        Worker processes, one channel each (same bytes as with 1).
    on_channel_error : callable, optional
        ``(channel, message)`` for each failed channel (the others still run).
    name : str, optional
        How error messages name the input (default its path, or the log's source).

    Returns
    -------
    dict
        Channel (None for the input as it is) -> :class:`~piezoid.results.PlantFit`.
    """
    from piezoid.channels import channel_names, run_per_channel
    from piezoid.checks import check_band_in_log
    from piezoid.plant.frf import FRF
    from piezoid.plant.identify import frf_and_full_range

    band = tuple(band_hz)
    options = {
        "nb": nb,
        "na": na,
        "weights": weights,
        "max_iter": max_iter,
        "tol": tol,
        "allow_unstable": allow_unstable,
        "delay": parse_delay(delay),
        "delay_text": str(delay),
        "allow_fast_poles": allow_fast_poles,
        "bootstrap": bootstrap,
        "level": level,
        "seed": seed,
        "accept_poor_fit": accept_poor_fit,
        "band": band,
    }
    src = log_or_frf
    label = name or (str(src) if isinstance(src, (str, Path)) else getattr(src, "source", ""))
    frf_input: tuple[Any, dict[str, Any]] | None = None
    if isinstance(src, (str, Path)):
        from piezoid.plant.frfio import is_frf_file, read_frf

        if method == "frf" or (method == "auto" and is_frf_file(src)):
            import hashlib

            sha = hashlib.sha256(Path(src).read_bytes()).hexdigest()
            frf_input = (read_frf(src), {"file": Path(src).name, "sha256": sha, "kind": "frf"})
        else:
            src = read_log(src)
    if isinstance(src, FRF):
        frf_input = (src, {"kind": "frf"})
    if frf_input is not None:
        if channel == "all":
            raise ParameterError(f"{label}: channel='all' needs a log, not an FRF")
        method, channels = "frf", [None]
    else:
        if channel not in (None, "all"):
            src = src.channel(channel)
        if method == "auto":
            method = "stepped-sine" if src.frequency_hz is not None else "broadband"
        check_band_in_log(band, src.fs, src.duration)
        channels = channel_names(src, channel)
    say = report or (lambda _message: None)

    def work(ch: str | None) -> PlantFit:
        full = None
        if frf_input is not None:
            frf, prov = frf_input
            if band != (None, None):
                full, frf = frf, frf.band(*band)
        else:
            lg = src.channel(ch) if ch else src
            frf, full = frf_and_full_range(lg, method, settle_cycles=settle_cycles, band_hz=band)
            prov = lg.provenance()
        result = _fit_one_plant(frf, full, method, prov, options, label)
        if outputs is not None:
            _save_plant(result, outputs(ch), method, prov, str(ch or ""))
        for w in result.fit.warnings:
            say(f"note: {w}")
        return result

    return run_per_channel(channels, work, jobs, on_error=on_channel_error)


def _fit_one_plant(
    frf: Any, full: Any, method: str, prov: dict[str, Any], o: dict[str, Any], label: str
) -> PlantFit:
    """Fit, poor-fit check, bootstrap and artifact of one FRF estimate."""
    from piezoid.checks import plant_fit_problems
    from piezoid.errors import PoorFitError
    from piezoid.plant.identify import fit_plant as _fit
    from piezoid.results import plant_artifact

    weights = o["weights"]
    if weights == "auto":
        weights = "coherence" if frf.coherence is not None else "ones"
    fit_opts = {
        "weights": weights,
        "max_iter": o["max_iter"],
        "tol": o["tol"],
        "allow_unstable": o["allow_unstable"],
        "delay": o["delay"],
        # fast poles are judged below, after the poor-fit check (a fit that explains
        # nothing says so first); the bootstrap refits keep theirs like the fit
        "allow_fast_poles": True,
    }
    pf = _fit(frf, o["nb"], o["na"], full=full, **fit_opts)
    poor = plant_fit_problems(pf.fit.rel_error, frf.coherence)
    if poor and not o["accept_poor_fit"]:
        raise PoorFitError(
            f"{label}: {'; '.join(poor)}; nothing written (--accept-poor-fit keeps it)"
        )
    if not (o["allow_fast_poles"] or o["accept_poor_fit"]):
        from piezoid.plant.support import fast_pole_problem

        fast = fast_pole_problem(pf.fit.den, float(frf.freq_hz.max()))
        if fast:
            raise FitError(fast)
    uncertainty = None
    if o["bootstrap"]:
        from piezoid.plant.bootstrap import bootstrap_plant

        uncertainty = bootstrap_plant(
            pf,
            o["bootstrap"],
            nb=o["nb"],
            na=o["na"],
            level=o["level"],
            seed=o["seed"],
            **fit_opts,
        )
    doc = plant_artifact(
        pf,
        method,
        prov,
        weights=weights,
        band_hz=o["band"],
        extra={"delay": o["delay_text"]},
        uncertainty=uncertainty,
        warnings=poor,
    )
    return PlantFit(doc, fit=pf)


def _save_plant(
    result: PlantFit, paths: dict[str, str | None], method: str, prov: dict[str, Any], title: str
) -> None:
    """The artifact, and the FRF estimate (CSV) and Bode plot (PNG) where asked."""
    result.save(paths["output"])  # type: ignore[arg-type]
    pf = result.fit
    if paths.get("frf_out"):
        from piezoid.plant.frfio import write_frf

        write_frf(
            paths["frf_out"],
            pf.frf,
            comments=[f"piezoid fit-plant: {method} FRF of {prov['file']}"],
        )
    if paths.get("plot"):
        from piezoid.artifacts import write_atomic
        from piezoid.validate.plots import figure_png, plot_bode

        fig = plot_bode(pf.frf, pf.fit.num, pf.fit.den, title=title, delay_s=pf.fit.delay_s)
        write_atomic(paths["plot"], figure_png(fig))


def _plant(plant: Any) -> PlantFit:
    if isinstance(plant, PlantFit):
        return plant
    if isinstance(plant, (str, Path)):
        from piezoid.artifacts import load_artifact

        return PlantFit(load_artifact(plant, "plant-model"), path=str(plant))
    if isinstance(plant, dict):
        return PlantFit(plant)
    from piezoid.design.api import plant_document

    return PlantFit(plant_document(plant), fit=plant)


def design_controller(
    plant: Any,
    method: str = "pavpf",
    *,
    ts: float | None = None,
    omega_b: float | None = None,
    period_s: float = 0.2,
    v_range: tuple[float, float] = (0.0, 150.0),
    hysteresis: Any = None,
    multirate_n: int = 10,
    discretisation: str = "tustin",
    allow_unstable: bool = False,
    sensor_hz: float | None = None,
    max_accel: float | None = None,
    max_velocity: float | None = None,
    bootstrap_plant: bool = False,
    report: Report | None = None,
) -> Design:
    """Design a controller on a plant (``piezoid design-controller``).

    Parameters
    ----------
    plant : PlantFit, path, or plant-model artifact dict
    method : str
        A name of :data:`piezoid.registry.DESIGN_METHODS`.
    ts : float, optional
        Sample period [s]; default the plant log's.
    omega_b : float, optional
        Butterworth radius [rad/s] (pavpf, pvpf).
    period_s : float
        Reference period [s] (rc).
    v_range : (float, float)
        Amplifier range [V].
    hysteresis : HysteresisFit or path, optional
        Feedforward model (multirate); its file name is recorded (a path is checked to
        be a hysteresis-model artifact).
    multirate_n : int
        Feedforward updates per feedback sample.
    discretisation : {"tustin", "zoh"}
    allow_unstable : bool
        Keep a design that is unstable on the full identified plant.
    sensor_hz : float, optional
        Sensor low-pass cut-off [Hz] in the feedback path (``--sensor-lowpass``).
    max_accel, max_velocity : float, optional
        fhan limits [µm/s², µm/s] (``--max-accel``, ``--max-velocity``).
    bootstrap_plant : bool
        Also design on each bootstrap replicate of the plant (a plant fitted with
        ``bootstrap=N``); the spread goes to the artifact's ``uncertainty``.
    report : callable, optional
        Called with each design warning as it arises (also kept in the artifact).

    Returns
    -------
    Design
    """
    done = design_controller_all(
        {"": _plant(plant)},
        [method],
        ts=ts,
        omega_b=omega_b,
        period_s=period_s,
        v_range=v_range,
        hysteresis=hysteresis,
        multirate_n=multirate_n,
        discretisation=discretisation,
        allow_unstable=allow_unstable,
        sensor_hz=sensor_hz,
        max_accel=max_accel,
        max_velocity=max_velocity,
        bootstrap_plant=bootstrap_plant,
        report=report,
    )
    return done[""][method]  # type: ignore[return-value]


def label_plants(plants: Sequence[Any]) -> dict[str, PlantFit]:
    """Plants by actuator label: the channel a plant was fitted on, else ``plantK``.

    Parameters
    ----------
    plants : sequence of PlantFit, path or plant-model artifact dict
        Loaded (and checked) in order; the K of ``plantK`` and of a repeated label's
        ``-K`` suffix counts from 1.
    """
    out: dict[str, PlantFit] = {}
    for k, p in enumerate(plants):
        pl = _plant(p)
        chans = [c for c in pl.provenance.get("channels", []) if c]
        label = chans[0] if len(chans) == 1 else f"plant{k + 1}"
        if label in out:
            label = f"{label}-{k + 1}"
        out[label] = pl
    return out


def design_controller_all(
    plants: dict[str, Any],
    methods: Sequence[str],
    *,
    ts: float | None = None,
    omega_b: float | None = None,
    period_s: float = 0.2,
    v_range: tuple[float, float] = (0.0, 150.0),
    hysteresis: Any = None,
    multirate_n: int = 10,
    discretisation: str = "tustin",
    allow_unstable: bool = False,
    sensor_hz: float | None = None,
    max_accel: float | None = None,
    max_velocity: float | None = None,
    bootstrap_plant: bool = False,
    report: Report | None = None,
    outputs: Callable[[str, str], str] | None = None,
    on_channel_error: ChannelError | None = None,
) -> dict[str, dict[str, Design | str]]:
    """Design several methods on several plants (``piezoid design-controller``).

    :func:`design_controller` is its one-plant, one-method case; the options are the
    same. With one method its failure raises; with several, a failed method is reported
    (``report``) and recorded by its reason, and the plant fails only when no method
    succeeded.

    Parameters
    ----------
    plants : dict
        Label -> plant (PlantFit, path or artifact dict), e.g. from
        :func:`label_plants`; each is designed on its own.
    methods : sequence of str
        Names of :data:`piezoid.registry.DESIGN_METHODS`.
    outputs : callable, optional
        ``outputs(label, method) -> path``: save each plant's designs there once all its
        methods ran.
    on_channel_error : callable, optional
        ``(label, message)`` for each failed plant (the others still run).

    Returns
    -------
    dict
        Label -> method -> :class:`~piezoid.results.Design`, or the reason (str) it
        failed.
    """
    from piezoid.channels import run_per_channel

    hyst = hysteresis.name if isinstance(hysteresis, HysteresisFit) else hysteresis
    if isinstance(hyst, (str, Path)):
        from piezoid.artifacts import load_artifact

        load_artifact(hyst, "hysteresis-model")
        hyst = Path(hyst).name
    typed = {label: _plant(p) for label, p in plants.items()}
    design_options = {
        "omega_b": omega_b,
        "period_s": period_s,
        "v_range": v_range,
        "hysteresis": hyst,
        "multirate_n": multirate_n,
    }
    extra = {"sensor_hz": sensor_hz, "max_accel": max_accel, "max_velocity": max_velocity}
    say = report or (lambda _message: None)

    def work(label: str) -> dict[str, Design | str]:
        pl = typed[label]
        step = ts if ts is not None else pl.dt
        if step is None:
            raise ParameterError(
                f"{pl.path or 'plant'}: the plant came from an FRF file with no sample period; "
                "pass --ts"
            )
        out: dict[str, Design | str] = {}
        for k, m in enumerate(methods):
            progress_advance(
                f"{label}: designing {m}" if label else f"designing {m}", k, len(methods)
            )
            try:
                out[m] = _design_one(
                    pl, m, step, design_options, extra, discretisation, bootstrap_plant, say
                )
            except (FitError, ParameterError) as exc:
                if len(methods) == 1:
                    raise
                say(f"warning: {m}: {exc}")
                out[m] = str(exc)
                continue
            body = out[m].doc  # type: ignore[union-attr]
            if body["stable_on_full_plant"] is False and not allow_unstable:
                msg = (
                    f"{m}: the design is unstable on the full identified plant; "
                    "pass --allow-unstable to keep it"
                )
                if len(methods) == 1:
                    raise FitError(msg)
                say(f"warning: {msg}")
                out[m] = msg
        progress_advance(f"{label}: designs" if label else "designs", len(methods), len(methods))
        if not any(isinstance(d, Design) for d in out.values()):
            raise FitError("no design succeeded")
        if outputs is not None:
            for m, d in out.items():
                if isinstance(d, Design):
                    d.save(outputs(label, m))
        return out

    return run_per_channel(list(typed), work, on_error=on_channel_error)


def _design_one(
    pl: PlantFit,
    method: str,
    step: float,
    design_options: dict[str, Any],
    extra: dict[str, Any],
    discretisation: str,
    bootstrap_plant: bool,
    say: Report,
) -> Design:
    """One method on one plant: gains, discretised blocks, checks, artifact."""
    from piezoid.design.api import controller_artifact, controller_body, design_method

    doc = pl.doc
    design = design_method(doc, method, float(step), **design_options, **extra)
    body = controller_body(design, doc, float(step), discretisation)
    if bootstrap_plant:
        from piezoid.design.bootstrap import bootstrap_designs

        body["uncertainty"] = bootstrap_designs(
            doc, method, float(step), discretisation, design_options=design_options
        )
    for w in body["warnings"]:
        say(f"warning: {method}: {w}")
    return Design(controller_artifact(body, doc, pl.name, step))


def _hysteresis_doc(model: Any) -> tuple[dict[str, Any], str]:
    """A hysteresis-model document and how to name it, from a result, path or dict."""
    if isinstance(model, HysteresisFit):
        return model.doc, model.path or f"<{model.model} model>"
    if isinstance(model, dict):
        return model, f"<{model.get('model')} model>"
    from piezoid.artifacts import load_artifact

    return load_artifact(model, "hysteresis-model"), str(model)


def compensate(
    model: Any,
    reference: Any,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
    stage: str | None = None,
    seed: int = 0,
    time_col: str | None = None,
    ref_col: str | None = None,
    fs: float | None = None,
    report: Report | None = None,
) -> Any:
    """Feedforward drive for a desired displacement (``piezoid compensate``).

    PI and modified PI models are inverted analytically; a rate-dependent PI or TDNN
    needs its identified inverse (``direction="inverse"``).

    Parameters
    ----------
    model : HysteresisFit, path or artifact dict
    reference : path or piezoid.data.Reference
        Desired displacement [µm] over time.
    v_range : (float, float)
        Amplifier range [V]; the drive is clamped to it.
    stage : str, optional
        Also run the drive through this virtual stage (name or stage JSON) and report
        the open-loop loop-width reduction.
    seed : int
        Sensor-noise seed of the stage run.
    time_col, ref_col, fs
        How to read a reference file (:func:`piezoid.data.read_reference`).
    report : callable, optional
        Called with each clamping warning (reference beyond the identified range,
        drive beyond the amplifier).

    Returns
    -------
    piezoid.results.Compensation
        ``.save(path)`` writes ``t_s, ref_um, u_V``.
    """
    from piezoid.hysteresis.fitting import model_from_artifact
    from piezoid.results import Compensation

    doc, where = _hysteresis_doc(model)
    model_from_artifact(doc, "inverse")  # refuse a model without an inverse before any work
    st = None
    if stage:
        from piezoid.stage import load_stage

        st = load_stage(stage)
    if isinstance(reference, (str, Path)):
        from piezoid.data import read_reference

        reference = read_reference(reference, time_col=time_col, ref_col=ref_col, fs=fs)
    say = report or (lambda _message: None)
    ff = _feedforward(doc, reference.r, reference.dt, v_range, "", say)
    summary: dict[str, Any] = {
        "model": doc["model"],
        "n": int(reference.r.size),
        "reference_clamped": ff.n_reference_clamped,
        "drive_clamped": ff.n_drive_clamped,
    }
    if st is not None:
        from piezoid.validate.openloop import open_loop_check

        summary["stage"] = st.name
        summary["open_loop"] = open_loop_check(
            st, ff.reference, ff.u, 1.0 / reference.dt, seed=seed
        )
    return Compensation(
        {"t_s": reference.t, "ref_um": reference.r, "u_V": ff.u},
        summary,
        f"piezoid compensate: {doc['model']} inverse of {where}, reference {reference.source}",
    )


def compensate_pose(
    models: Sequence[Any],
    pose: Any,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
    stage: str | None = None,
    seed: int = 0,
    l_mm: float = 89.0,
    h_mm: float = 77.0,
    fs: float | None = None,
    report: Report | None = None,
) -> Any:
    """Feedforward for a three-actuator stage from a pose (``piezoid compensate --pose``).

    Parameters
    ----------
    models : sequence of three HysteresisFit, path or artifact dict
        The actuators' models (PEA1, PEA2, PEA3), each named by the channel it was
        fitted on.
    pose : path or piezoid.data.Pose
        Δz [µm], θx, θy [mrad in a file] over time.
    v_range : (float, float)
        Amplifier range [V].
    stage : str, optional
        A three-actuator virtual stage to run the drives on open loop.
    seed : int
        Sensor-noise seed of the stage run.
    l_mm, h_mm : float
        Stage geometry [mm] (Zhu et al., Actuators 2024).
    fs : float, optional
        Sample rate [Hz] of a pose file without a time column.
    report : callable, optional
        Called with each clamping warning.

    Returns
    -------
    piezoid.results.Compensation
        ``.save(path)`` writes ``t_s``, ``ref_<name>_um`` and ``u_<name>_V`` per actuator.
    """
    from piezoid.kinematics import pose_to_strokes
    from piezoid.results import Compensation

    if len(models) != 3:
        raise ParameterError(f"--pose needs three models (PEA1,PEA2,PEA3), got {len(models)}")
    found = [_hysteresis_doc(m) for m in models]
    if isinstance(pose, (str, Path)):
        from piezoid.data import read_pose

        pose = read_pose(pose, fs=fs)
    strokes = pose_to_strokes(pose.pose, l_mm=l_mm, h_mm=h_mm)
    say = report or (lambda _message: None)
    names = []
    cols: dict[str, Any] = {"t_s": pose.t}
    drives = []
    for i, (doc, _) in enumerate(found):
        chans = [c for c in doc.get("provenance", {}).get("channels", []) if c]
        name = chans[0] if len(chans) == 1 else f"PEA{i + 1}"
        names.append(name)
        ff = _feedforward(doc, strokes[:, i], pose.dt, v_range, f"{name}: ", say)
        cols[f"ref_{name}_um"] = ff.reference
        drives.append(ff.u)
    for name, u in zip(names, drives, strict=True):
        cols[f"u_{name}_V"] = u
    summary: dict[str, Any] = {"actuators": names, "n": int(pose.t.size)}
    if stage:
        from piezoid.stage import load_stage
        from piezoid.validate.openloop import pose_open_loop

        st = load_stage(stage)
        if len(st.actuators) != 3:
            raise ParameterError(
                f"--pose --stage needs a three-actuator stage; {st.name} has {len(st.actuators)}"
            )
        summary.update(
            pose_open_loop(
                st, strokes, drives, 1.0 / pose.dt, names, l_mm=l_mm, h_mm=h_mm, seed=seed
            )
        )
    where = ", ".join(w for _, w in found)
    return Compensation(cols, summary, f"piezoid compensate --pose: {where}; pose {pose.source}")


def _feedforward(
    doc: dict[str, Any], ref: Any, dt: float, v_range: tuple[float, float], who: str, say: Report
) -> Any:
    """The inverse model's drive for a reference, with its clamping warnings."""
    from piezoid.hysteresis.compensation import feedforward
    from piezoid.hysteresis.fitting import displacement_range, model_from_artifact

    ff = feedforward(
        model_from_artifact(doc, "inverse"),
        ref,
        dt,
        v_range=v_range,
        model_range=displacement_range(doc),
    )
    n = len(ref)
    if ff.n_reference_clamped:
        say(
            f"warning: {who}{ff.n_reference_clamped} of {n} reference samples lie outside "
            "the displacement range the model was fitted on; clamped to it"
        )
    if ff.n_drive_clamped:
        say(
            f"warning: {who}{ff.n_drive_clamped} of {n} drive samples clamped to the "
            f"amplifier range {v_range[0]:g}..{v_range[1]:g} V"
        )
    return ff


def validate(
    plant: Any,
    controllers: Sequence[Any] = (),
    *,
    hysteresis: Sequence[Any] = (),
    stage: str | None = None,
    reference: str | Path | None = None,
    noise_rms: float = 0.015,
    seed: int = 0,
    criteria: dict[str, float] | None = None,
    feedback_ts: float | None = None,
    pose: str | Path | None = None,
    l_mm: float = 89.0,
    h_mm: float = 77.0,
    ptp: str | Sequence[float] | None = None,
    settle_band: float = 0.025,
    gains: str | dict[str, float] | None = None,
) -> Validation:
    """Simulate the closed loops and build the report (``piezoid validate``).

    One plant with a finite DC gain: feedforward, each controller and each with the
    feedforward on the standard references. Several plants (or ``pose``): the
    three-actuator stage, per actuator and in pose. A type-1 plant (a walking stage):
    point-to-point moves shaped by fhan and a sine, without hysteresis.

    Parameters
    ----------
    plant : PlantFit or path, or a sequence of them (one per actuator)
    controllers : sequence of Design or path
    hysteresis : sequence of HysteresisFit or path
        Forward model (the simulated actuator) and inverse (the feedforward).
    stage : str, optional
        Virtual stage to run the loops on (name or stage JSON).
    reference : path, optional
        Extra reference trajectory CSV.
    noise_rms : float
        Sensor noise RMS [µm].
    seed : int
        Sensor-noise seed.
    criteria : dict, optional
        ``max_rmse``, ``max_error``, ``max_mean_error`` [µm].
    feedback_ts : float, optional
        Slower feedback period [s] of the multirate comparison (default 5 x the plant's).
    pose : path, optional
        Pose reference CSV (t, dz [µm], theta_x, theta_y [mrad]) for a three-actuator
        stage.
    l_mm, h_mm : float
        Stage geometry [mm] of the pose report.
    ptp : str or sequence of float, optional
        Point-to-point moves [µm] of a type-1 plant (``"1,10,100"`` or numbers).
    settle_band : float
        Settling band [µm] of those moves.
    gains : str or dict, optional
        Extra gains simulated on a type-1 plant (``kp=...,ki=...``, see ``--gains``).

    Several plants, a pose or a type-1 plant need artifact paths (the reports name
    the files).

    Returns
    -------
    Validation
        ``.save("report.html")`` writes the HTML and ``report.json``.
    """
    plants = list(plant) if isinstance(plant, (list, tuple)) else [plant]
    crit = dict(criteria or {})

    def paths(items: Sequence[Any], what: str) -> list[str]:
        if not all(isinstance(x, (str, Path)) for x in items):
            raise ParameterError(f"this report needs the {what} as artifact paths")
        return [str(x) for x in items]

    if pose is not None or len(plants) > 1:
        from piezoid.validate.run import run_pose_report

        doc, html = run_pose_report(
            plant_paths=paths(plants, "plants"),
            controller_paths=paths(controllers, "controllers"),
            hysteresis_paths=paths(hysteresis, "hysteresis models"),
            pose_path=None if pose is None else str(pose),
            stage=stage,
            noise_rms=noise_rms,
            seed=seed,
            criteria=crit,
            l_mm=l_mm,
            h_mm=h_mm,
        )
        return Validation(doc, html=html)
    first = plants[0]
    if isinstance(first, (str, Path)):
        from piezoid.validate.type1 import is_type1_plant

        plant_doc = _plant(first).doc
        if is_type1_plant(plant_doc):
            return _validate_walking(
                str(first), controllers, hysteresis, stage, reference, noise_rms, seed, crit,
                ptp, settle_band, gains,
            )  # fmt: skip
        for name, value in (("ptp", ptp), ("gains", gains)):
            if value:
                raise ParameterError(
                    f"--{name} is for type-1 (walking-stage) plants; {first} has a finite DC gain"
                )
        if all(isinstance(x, (str, Path)) for x in [*controllers, *hysteresis]):
            from piezoid.validate.run import run_report

            doc, html = run_report(
                plant_path=str(first),
                controller_paths=[str(c) for c in controllers],
                hysteresis_paths=[str(h) for h in hysteresis],
                stage=stage,
                reference_path=None if reference is None else str(reference),
                noise_rms=noise_rms,
                seed=seed,
                criteria=crit,
                feedback_ts=feedback_ts,
            )
            return Validation(doc, html=html)
    from piezoid.validate.run import report_from_documents

    def typed(x: Any, cls: type) -> Any:
        out = load(x) if isinstance(x, (str, Path)) else x
        if not isinstance(out, cls):
            raise ParameterError(f"expected a {cls.__name__}, got {type(out).__name__}")
        return out

    pl = typed(first, PlantFit)
    cs = [typed(c, Design) for c in controllers]
    hs = [typed(h, HysteresisFit) for h in hysteresis]
    doc, html = report_from_documents(
        plant_doc=pl.doc,
        controllers=[c.doc for c in cs],
        hysteresis_docs=[h.doc for h in hs],
        names={
            "plant": pl.name,
            "controllers": [c.name for c in cs],
            "hysteresis": [h.name for h in hs],
        },
        stage=stage,
        reference_path=None if reference is None else str(reference),
        noise_rms=noise_rms,
        seed=seed,
        criteria=crit,
        feedback_ts=feedback_ts,
    )
    return Validation(doc, html=html)


def _no_paths(what: str) -> Any:
    raise ParameterError(f"this report needs the {what} as artifact paths")


def _validate_walking(
    plant_path: str,
    controllers: Sequence[Any],
    hysteresis: Sequence[Any],
    stage: str | None,
    reference: Any,
    noise_rms: float,
    seed: int,
    criteria: dict[str, float],
    ptp: str | Sequence[float] | None,
    settle_band: float,
    gains: str | dict[str, float] | None,
) -> Validation:
    """The type-1 (walking stage) report: no hysteresis, PTP moves and the sine."""
    from piezoid.validate.type1 import parse_gains, run_walking_report

    if hysteresis:
        raise ParameterError(
            f"{plant_path} is a type-1 (walking) plant, validated without hysteresis: "
            "drop --hysteresis"
        )
    moves = None
    if ptp:
        try:
            items = str(ptp).split(",") if isinstance(ptp, str) else list(ptp)
            moves = tuple(float(v) for v in items if str(v).strip())
        except ValueError:
            raise ParameterError(f"--ptp must be numbers of um, got {ptp!r}") from None
    doc, html = run_walking_report(
        plant_path=plant_path,
        controller_paths=[str(c) for c in controllers if isinstance(c, (str, Path))]
        if all(isinstance(c, (str, Path)) for c in controllers)
        else _no_paths("controllers"),
        gains=parse_gains(gains) if isinstance(gains, str) and gains else (gains or None),
        stage=stage,
        reference_path=None if reference is None else str(reference),
        moves_um=moves,
        band_um=settle_band,
        noise_rms=noise_rms,
        seed=seed,
        criteria=criteria,
    )
    return Validation(doc, html=html)


def pipeline(
    dataset_dir: str | Path,
    out_dir: str | Path,
    *,
    stage: str | None = None,
    overwrite: bool = False,
    jobs: int = 1,
) -> Any:
    """Fit, design and validate a whole dataset directory (``piezoid pipeline``).

    ``jobs`` worker processes handle the actuators of a multi-actuator dataset.

    Returns
    -------
    piezoid.pipeline.PipelineResult
        Written files by role, per-stage wall times [s], warnings and the report summary.
    """
    from piezoid.pipeline import pipeline_outputs, read_dataset, run_pipeline

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"{out} exists and is not a directory")
    dataset = read_dataset(dataset_dir)
    if not overwrite:
        taken = [p for p in pipeline_outputs(out, dataset.channels).values() if p.exists()]
        if taken:
            raise ParameterError(f"{taken[0]} exists; pass overwrite=True to replace it")
    out.mkdir(parents=True, exist_ok=True)
    return run_pipeline(dataset_dir, out, stage=stage, jobs=jobs, dataset=dataset)
