"""Fitting hysteresis models to logs, evaluating them, and their artifact form.

This is the layer the ``fit-hysteresis``, ``predict`` and ``compensate`` commands call:
it turns a :class:`~piezoid.data.Log` into model input and target for a direction,
runs the fit, and converts between model objects and the ``params`` of a
``hysteresis-model`` artifact. No I/O here.

Directions: ``forward`` maps voltage to displacement, ``inverse`` maps displacement to
voltage. PI and modified PI inverses are analytic (the forward fit, inverted); the
rate-dependent PI inverse is identified on swapped data (Zhu et al. 2024).

Creep (``creep="auto"`` or a count): a bank of first-order lags of the model input is
identified jointly with the operator weights (:mod:`piezoid.hysteresis.creep`); the
PI and modified PI inverses then include it exactly.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from piezoid.data import Log
from piezoid.errors import FitError, ParameterError
from piezoid.metrics import fit_metrics
from piezoid.registry import HYSTERESIS_MODELS, hysteresis_spec

__all__ = [
    "DEFAULT_OPERATORS",
    "MODELS",
    "HysteresisFit",
    "Predictor",
    "displacement_range",
    "evaluate",
    "fit_log",
    "model_from_artifact",
]

#: Model names, from the registry (:data:`piezoid.registry.HYSTERESIS_MODELS`).
MODELS = tuple(HYSTERESIS_MODELS)
DIRECTIONS = ("forward", "inverse")
#: Default operator counts: the PI + ISMC paper (PI, 10), Zareinejad et al. 2009 (MPI,
#: 25 play + 15 dead zones), Zhu et al. 2024 (RDPI, 10).
DEFAULT_OPERATORS = {name: spec.default_operators for name, spec in HYSTERESIS_MODELS.items()}
DEFAULT_DEADZONES = 15
#: A validation log whose input rates exceed the identification's by this factor gets a warning.
RATE_WARNING_FACTOR = 3.0
#: Models whose output depends on the input rate (the only ones that get rate warnings).
RATE_MODELS = ("rdpi", "tdnn")


class Predictor(Protocol):
    """Anything with ``predict(x, dt) -> y``."""

    def predict(self, x: np.ndarray, dt: float) -> np.ndarray: ...


@dataclass(frozen=True)
class _Inverted:
    """The inverse direction of a PI or MPI model (analytic)."""

    model: Any

    def predict(self, x: np.ndarray, dt: float | None = None) -> np.ndarray:
        if hasattr(self.model, "inverse_predict"):
            return self.model.inverse_predict(x, dt)
        return self.model.inverse().predict(x)


@dataclass(frozen=True)
class HysteresisFit:
    """A fitted hysteresis model in one direction.

    Attributes
    ----------
    model_name : {"pi", "mpi", "rdpi"}
    direction : {"forward", "inverse"}
    predictor : Predictor
        Maps the direction's input to its output.
    params : dict
        The artifact's ``params``.
    train : dict
        Fit metrics on the training data (:func:`piezoid.metrics.fit_metrics`).
    info : dict
        Model-specific notes (input range, identified rate, refinement, smoothing).
    """

    model_name: str
    direction: str
    predictor: Predictor
    params: dict[str, Any]
    train: dict[str, float]
    info: dict[str, Any] = field(default_factory=dict)


def _smooth(y: np.ndarray, sigma: float) -> np.ndarray:
    if sigma <= 0:
        return y
    from scipy.ndimage import gaussian_filter1d

    return gaussian_filter1d(y, sigma, mode="nearest")


def _single(log: Log) -> Log:
    if log.n_channels != 1 or log.u.ndim != 1:
        raise ParameterError(
            f"{log.source}: has channels {', '.join(log.channels)}; pick one with --channel"
        )
    return log


def io_for(log: Log, direction: str, smooth_sigma: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Model input and target of a log for a direction (displacement Gaussian-smoothed)."""
    log = _single(log)
    y = _smooth(log.y, smooth_sigma)
    if direction == "forward":
        return log.u, y
    if direction == "inverse":
        return y, log.u
    raise ParameterError(f"direction must be forward or inverse, got {direction!r}")


def fit_log(
    log: Log,
    model: str,
    direction: str = "forward",
    *,
    n_operators: int | None = None,
    n_deadzones: int = DEFAULT_DEADZONES,
    smooth_sigma: float | None = None,
    initial: str = "zero",
    refine: bool = True,
    tdnn: dict[str, Any] | None = None,
    progress: Any = None,
    creep: str | int = "none",
) -> HysteresisFit:
    """Fit one hysteresis model to a (single-channel) log in one direction.

    Parameters
    ----------
    log : Log
        Identification data (voltage u [V], displacement y [µm]).
    model : str
        A name of :data:`piezoid.registry.HYSTERESIS_MODELS`; its entry's ``fitter`` does
        the fit.
    direction : {"forward", "inverse"}
    n_operators : int, optional
        Operator count (default :data:`DEFAULT_OPERATORS`).
    n_deadzones : int
        Dead zones of the modified PI model.
    smooth_sigma : float, optional
        Gaussian smoothing of the measured displacement [samples]; default 2 for the
        inverse RDPI (its input is differentiated), 0 otherwise.
    initial : {"zero", "periodic"}
        Initial operator states of PI and modified PI.
    refine : bool
        Output-error refinement of the modified PI model.
    tdnn : dict, optional
        TDNN options: ``delays``, ``hidden``, ``epochs``, ``seed``, ``division``,
        ``memory_operators`` (for ``tdnn``, ``n_operators`` is the number of memory play
        operators appended to the delay line; default 0).
    progress : callable, optional
        TDNN progress callback ``(epoch, mse, mu)``.
    creep : "none", "auto" or int
        Creep lags identified with the PI, MPI and RDPI weights
        (:func:`piezoid.hysteresis.creep.choose_creep`); ``info["creep"]`` records the
        time constants and, when the log cannot identify creep, a warning.

    Returns
    -------
    HysteresisFit
    """
    if model not in HYSTERESIS_MODELS:
        names = ", ".join(HYSTERESIS_MODELS)
        raise ParameterError(f"model must be one of {names}, got {model!r}")
    if direction not in DIRECTIONS:
        raise ParameterError(f"direction must be forward or inverse, got {direction!r}")
    spec = hysteresis_spec(model)
    n_op = spec.default_operators if n_operators is None else n_operators
    if n_op < spec.min_operators:
        raise ParameterError(f"--operators must be >= 1, got {n_op}")
    if smooth_sigma is not None:
        sigma = smooth_sigma
    else:
        sigma = spec.inverse_smoothing if direction == "inverse" else 0.0
    if sigma < 0:
        raise ParameterError(f"--smooth must be >= 0 samples, got {sigma}")
    info: dict[str, Any] = {"smooth_sigma_samples": sigma, "initial_state": initial}
    taus = _creep_time_constants(log, model, direction, sigma, creep, info)
    # the registry entry's fitter: (log, direction, options) -> a _LogFit
    done: _LogFit = spec.get("fitter")(
        log,
        direction,
        _FitOptions(
            n_operators=n_op,
            sigma=sigma,
            creep_time_constants=taus,
            n_deadzones=n_deadzones,
            initial=initial,
            refine=refine,
            tdnn=tdnn,
            progress=progress,
        ),
        info,
    )
    x, target, predictor = done.x, done.target, done.predictor
    if "max_input_rate" not in info:  # rate-dependent fitters record the rate they identified
        from piezoid.hysteresis.rdpi import input_rate

        info["max_input_rate"] = float(np.quantile(input_rate(x, log.dt), 0.999))
    info["input_range"] = [float(np.min(x)), float(np.max(x))]
    info["output_range"] = [float(np.min(target)), float(np.max(target))]
    with np.errstate(all="raise"):
        try:
            out = done.fitted if done.fitted is not None else predictor.predict(x, log.dt)
        except FloatingPointError as exc:
            raise FitError(f"the fitted {model} model overflows on its own data: {exc}") from None
    train = fit_metrics(target, out)
    return HysteresisFit(model, direction, predictor, done.params, train, info)


@dataclass(frozen=True)
class _FitOptions:
    """What :func:`fit_log` hands every model's fitter (each reads the fields it uses)."""

    n_operators: int
    sigma: float
    creep_time_constants: np.ndarray
    n_deadzones: int = DEFAULT_DEADZONES
    initial: str = "zero"
    refine: bool = True
    tdnn: dict[str, Any] | None = None
    progress: Any = None


@dataclass(frozen=True)
class _LogFit:
    """A fitter's result: predictor and params, with the direction's input and target.

    ``fitted`` is the training output when the fit already computed it (else None).
    """

    predictor: Predictor
    params: dict[str, Any]
    x: np.ndarray
    target: np.ndarray
    fitted: np.ndarray | None = None


def fit_tdnn_log(log: Log, direction: str, o: _FitOptions, info: dict[str, Any]) -> _LogFit:
    """The registry's TDNN fitter (del Rio et al., Micromachines 2025): one direction."""
    from piezoid.hysteresis.tdnn import fit_tdnn

    x, target = io_for(log, direction, o.sigma)
    opts = dict(o.tdnn or {})
    opts.setdefault("memory_operators", o.n_operators)
    net, record = fit_tdnn(x, target, progress=o.progress, **opts)
    info["training"] = record.to_dict()
    info["tdnn_options"] = opts
    return _LogFit(net, net.to_params(), x, target)


def fit_rdpi_log(log: Log, direction: str, o: _FitOptions, info: dict[str, Any]) -> _LogFit:
    """The registry's rate-dependent PI fitter (Zhu et al., Actuators 2024): one direction."""
    from piezoid.hysteresis.rdpi import fit_rdpi

    x, target = io_for(log, direction, o.sigma)
    fit = fit_rdpi(
        x,
        target,
        log.dt,
        n_operators=o.n_operators,
        direction=direction,
        creep_time_constants=o.creep_time_constants,
    )
    info["max_input_rate"] = fit.max_rate
    info["search_evaluations"] = fit.evaluations
    if fit.unexcited:
        info["unexcited_thresholds"] = list(fit.unexcited)
        shown = ", ".join(f"{v:.4g}" for v in fit.unexcited)
        info.setdefault("warnings", []).append(
            f"{len(fit.unexcited)} of {fit.model.thresholds.size} operators never moved on "
            f"this log (thresholds {shown}, at c3 = {fit.model.c3:.3g} s, c4 = "
            f"{fit.model.c4:.3g} s): their weights are not identified and set to 0; the "
            "log does not reach those thresholds"
        )
    info["c_search_box_s"] = list(fit.c_bounds)
    if fit.on_bound:
        info.setdefault("notes", []).append(
            f"the rate search ended on its upper bound (c3 {fit.model.c3:.3g} s, c4 "
            f"{fit.model.c4:.3g} s, box up to {fit.c_bounds[1]:.3g} s): a larger rate "
            "constant might fit better; the data may hold too few rates to pin it"
        )
    return _LogFit(fit.model, fit.model.to_params(), x, target)


def _analytic(
    fwd: Any, params: dict[str, Any], log: Log, direction: str, sigma: float, fitted: Any
) -> _LogFit:
    """A forward fit served in either direction (the inverse analytic)."""
    x, target = io_for(log, direction, sigma)
    predictor = fwd if direction == "forward" else _Inverted(fwd)
    return _LogFit(predictor, params, x, target, fitted if direction == "forward" else None)


def fit_pi_log(log: Log, direction: str, o: _FitOptions, info: dict[str, Any]) -> _LogFit:
    """The registry's classical PI fitter: fitted forward, inverted analytically."""
    from piezoid.hysteresis.pi import fit_pi

    u, y = io_for(log, "forward", o.sigma)
    pfit = fit_pi(
        u,
        y,
        n_operators=o.n_operators,
        initial=o.initial,
        creep_time_constants=o.creep_time_constants,
        dt=log.dt,
    )
    fwd = pfit.model
    params = fwd.to_params()
    if fwd.creep is None:
        # with creep the inverse is no PI operator (it is solved per sample)
        params["inverse"] = fwd.inverse().to_params()
    # the forward training output was already computed by the fit
    return _analytic(fwd, params, log, direction, o.sigma, pfit.fitted)


def fit_mpi_log(log: Log, direction: str, o: _FitOptions, info: dict[str, Any]) -> _LogFit:
    """The registry's modified PI fitter (Zareinejad et al. 2009): forward, inverse analytic."""
    from piezoid.hysteresis.mpi import fit_mpi

    u, y = io_for(log, "forward", o.sigma)
    mfit = fit_mpi(
        u,
        y,
        n_operators=o.n_operators,
        n_deadzones=o.n_deadzones,
        initial=o.initial,
        refine=o.refine,
        creep_time_constants=o.creep_time_constants,
        dt=log.dt,
    )
    info["refined"] = mfit.refined
    info["equation_error_rms"] = mfit.equation_error_rms
    # the forward training output was already computed by the fit
    return _analytic(mfit.model, mfit.model.to_params(), log, direction, o.sigma, mfit.fitted)


def _creep_time_constants(
    log: Log, model: str, direction: str, sigma: float, creep: str | int, info: dict[str, Any]
) -> np.ndarray:
    """Creep time constants for ``fit_log`` (empty for none), noted in ``info["creep"]``."""
    from piezoid.hysteresis.creep import choose_creep

    if creep in ("none", 0):
        return np.zeros(0)
    spec = hysteresis_spec(model)
    if not spec.creep:
        names = [n for n, s in HYSTERESIS_MODELS.items() if s.creep]
        raise ParameterError(
            f"--creep applies to {', '.join(names[:-1])} and {names[-1]}, not {model}"
        )
    # an analytic-inverse model identifies the forward model; the others their direction
    x, _ = io_for(log, "forward" if spec.analytic_inverse else direction, sigma)
    choice = choose_creep(creep, x, log.dt)
    info["creep"] = {
        "spec": str(creep),
        "time_constants_s": choice.time_constants.tolist(),
        "slow_content": choice.slow_content,
    }
    if choice.warning:
        info["creep"]["warning"] = choice.warning
    return choice.time_constants


def evaluate(fit: HysteresisFit, log: Log, *, score_all: bool = False) -> dict[str, Any]:
    """Metrics of a fitted model on another log, with a warning when they mislead.

    ``warning`` says when the model explains too little of the log (R² below
    :data:`piezoid.checks.MIN_HYSTERESIS_R2`) or extrapolates in rate.
    The log's initial state is unknown: scoring starts where the wiping-out property
    makes the prediction independent of it (:mod:`piezoid.hysteresis.scoring`), stored
    as ``scored_from_s``; ``score_all`` scores every sample.
    """
    from piezoid.hysteresis.scoring import score_start

    x, target = io_for(log, fit.direction, float(fit.info.get("smooth_sigma_samples", 0.0)))
    params = {**fit.params, **fit.info.get("tdnn_options", {})}
    k0, notes = score_start(fit.model_name, fit.direction, x, params, score_all=score_all)
    entry: dict[str, Any] = {
        "file": log.source,
        "sha256": log.sha256,
        "metrics": fit_metrics(target[k0:], fit.predictor.predict(x, log.dt)[k0:]),
        "scored_from_s": float(log.t[k0]),
        "scoring_notes": notes,
    }
    from piezoid.checks import hysteresis_fit_problems
    from piezoid.hysteresis.rdpi import input_rate

    # a model that explains nothing of the held-out log is said so, not only tabled
    warnings = hysteresis_fit_problems(entry["metrics"], data="held-out")
    rate = float(np.quantile(input_rate(x, log.dt), 0.999))
    entry["max_input_rate"] = rate
    ident = float(fit.info.get("max_input_rate", 0.0))
    # PI and MPI are rate-independent: only RDPI and TDNN can extrapolate in rate
    if fit.model_name in RATE_MODELS and ident > 0 and rate > RATE_WARNING_FACTOR * ident:
        warnings.append(
            f"input rates up to {rate:.4g}/s, {rate / ident:.1f}x the identification log's "
            f"{ident:.4g}/s: the model extrapolates in rate"
        )
    if warnings:
        entry["warning"] = "; ".join(warnings)
    return entry


def model_from_artifact(doc: dict[str, Any], direction: str | None = None) -> Predictor:
    """A predictor from a loaded ``hysteresis-model`` artifact.

    Parameters
    ----------
    doc : dict
        The artifact (from :func:`piezoid.artifacts.load_artifact`).
    direction : {"forward", "inverse"}, optional
        The direction wanted; default the artifact's. PI and modified PI artifacts
        can serve both directions (the inverse is analytic); an RDPI artifact only the
        one it was identified for.

    Raises
    ------
    ParameterError
        When the model is unknown, its parameters malformed, or the direction unavailable.
    """
    name = doc.get("model")
    stored = doc.get("direction")
    want = stored if direction is None else direction
    if stored not in DIRECTIONS or want not in DIRECTIONS:
        raise ParameterError(f"direction must be forward or inverse, got {stored!r}")
    spec = hysteresis_spec(name)
    loader = spec.get("loader")
    p = doc["params"]
    if spec.analytic_inverse:
        fwd = loader.from_params(p)
        # refuse a non-invertible model up front
        getattr(fwd, "hysteresis", fwd).inverse()
        return fwd if want == "forward" else _Inverted(fwd)
    if want != stored:
        raise ParameterError(
            f"this {name} model is the {stored} model; the {want} {name} model must be "
            f"identified on its own (fit-hysteresis --model {name} --direction {want})"
        )
    if "direction" in inspect.signature(loader.from_params).parameters:
        return loader.from_params(p, direction=stored)
    return loader.from_params(p)


def displacement_range(doc: dict[str, Any]) -> tuple[float, float] | None:
    """The displacement range a hysteresis-model artifact was identified on [µm], if recorded."""
    fit = doc.get("fit", {})
    key = "input_range" if doc.get("direction") == "inverse" else "output_range"
    rng = fit.get(key)
    if isinstance(rng, list) and len(rng) == 2:
        return float(rng[0]), float(rng[1])
    return None
