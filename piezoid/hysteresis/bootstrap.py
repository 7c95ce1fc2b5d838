"""Bootstrap intervals on hysteresis-model parameters.

Scheme: a *residual moving-block bootstrap*. The fitted model's output ŷ is kept, the
training residuals ``e = y - ŷ`` (centred) are resampled in blocks of consecutive
samples, and the model is refitted to ``y* = ŷ + e*`` with the same input.

Why residuals and not blocks of the log: a play operator's (and a creep lag's) output at
sample k depends on the whole input history, so a block of (u, y) pairs cut out of its
context starts from the wrong operator states; keeping the input sequence keeps every
operator state and every lag exactly as the data had them. Why blocks: the residuals
of a hysteresis fit are strongly correlated in time (model error repeats with the
excitation, sensor noise is filtered), and resampling single samples would treat n
correlated samples as n independent ones and give intervals far too narrow. The block
length is ``max(n^(1/3), 2 τ_c)`` samples with τ_c the lag at which the residual
autocorrelation first falls below 1/e, capped at n / 20.

The classical PI fit is linear in its coefficients with a fixed design, so a replicate
only changes the right-hand side: the factorisation is computed once
(:mod:`piezoid.hysteresis.reduced_lsq`) and each replicate is a p x p bounded solve.
The modified PI (whose dead-zone design depends on the output) and the RDPI (whose rate
coefficients are searched) are refitted per replicate, the RDPI search started from the
estimate.

Intervals are percentile intervals of the replicates at the given level (default 90 %),
per parameter and per element, keyed by the parameter's dotted path in ``params``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid import progress
from piezoid.errors import ParameterError

__all__ = [
    "DEFAULT_LEVEL",
    "Uncertainty",
    "block_length",
    "block_residuals",
    "bootstrap_pi",
    "bootstrap_refit",
    "percentile_intervals",
]

#: Default coverage of the intervals.
DEFAULT_LEVEL = 0.9
#: Replicates per batch of the PI bootstrap (bounds the n x B residual matrix in memory).
BATCH = 50


@dataclass(frozen=True)
class Uncertainty:
    """Bootstrap intervals of a fit, as stored in an artifact's ``uncertainty``.

    Attributes
    ----------
    method : str
        ``"residual-block-bootstrap"`` (or ``"frf-residual-bootstrap"`` for a plant).
    n : int
        Replicates.
    level : float
        Coverage of each interval (0.9: from the 5th to the 95th percentile).
    seed : int
        Seed of the resampling.
    params : dict
        ``{NAME: {"low": ..., "high": ...}}``, NAME a dotted path into ``params``, low
        and high with that parameter's shape.
    block_length : int
        Residual block length [samples] (0 when not applicable).
    n_failed : int
        Replicates whose refit failed and were left out.
    """

    method: str
    n: int
    level: float
    seed: int
    params: dict[str, dict[str, Any]]
    block_length: int = 0
    n_failed: int = 0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "method": self.method,
            "n": self.n,
            "level": self.level,
            "seed": self.seed,
            "block_length_samples": self.block_length,
            "n_failed": self.n_failed,
            "params": self.params,
        }


def check_bootstrap(n: int, level: float) -> None:
    """Refuse a replicate count below 0 or a level outside (0, 1)."""
    if n < 0:
        raise ParameterError(f"--bootstrap must be >= 0 replicates, got {n}")
    if not 0.0 < level < 1.0:
        raise ParameterError(f"--level must be between 0 and 1 (e.g. 0.9), got {level}")


def block_length(resid: np.ndarray) -> int:
    """Block length [samples] for residuals ``resid`` (see the module docstring)."""
    e = np.asarray(resid, dtype=np.float64).ravel()
    n = e.size
    base = int(np.ceil(n ** (1.0 / 3.0)))
    e = e - e.mean()
    var = float(e @ e)
    if n < 8 or var <= 0:
        return max(1, min(base, n))
    spec = np.abs(np.fft.rfft(e, 2 * n)) ** 2
    acf = np.fft.irfft(spec)[:n] / var
    below = np.flatnonzero(acf < np.exp(-1.0))
    tau_c = int(below[0]) if below.size else n
    return int(max(1, min(max(base, 2 * tau_c), max(n // 20, 1))))


def block_residuals(
    resid: np.ndarray, n_boot: int, block: int, rng: np.random.Generator
) -> np.ndarray:
    """``n_boot`` moving-block resamples of the centred residuals, shape (n_boot, n)."""
    return _block_rows(resid, n_boot, block, rng)[:, : np.size(resid)]


def _block_rows(resid: np.ndarray, n_boot: int, block: int, rng: np.random.Generator) -> np.ndarray:
    """Resamples of ``ceil(n / block)`` whole blocks each, shape (n_boot, blocks * block)."""
    e = np.asarray(resid, dtype=np.float64).ravel()
    e = e - e.mean()
    n = e.size
    n_blocks = -(-n // block)
    windows = np.lib.stride_tricks.sliding_window_view(e, block)
    starts = rng.integers(0, n - block + 1, size=(n_boot, n_blocks))
    return windows[starts].reshape(n_boot, n_blocks * block)


def percentile_intervals(samples: dict[str, np.ndarray], level: float) -> dict[str, dict[str, Any]]:
    """``{name: {low, high}}`` from replicate arrays of shape (B, ...) per name."""
    lo_q, hi_q = 0.5 * (1.0 - level), 0.5 * (1.0 + level)
    out: dict[str, dict[str, Any]] = {}
    for name, s in samples.items():
        arr = np.asarray(s, dtype=np.float64)
        lo = np.quantile(arr, lo_q, axis=0)
        hi = np.quantile(arr, hi_q, axis=0)
        out[name] = {"low": lo.tolist(), "high": hi.tolist()}
    return out


def bootstrap_pi(
    x: np.ndarray,
    y: np.ndarray,
    model: Any,
    dt: float | None,
    n_boot: int,
    *,
    level: float = DEFAULT_LEVEL,
    seed: int = 0,
) -> Uncertainty:
    """Residual block bootstrap of a classical PI fit, reusing one factorisation.

    Parameters
    ----------
    x, y : ndarray, shape (n,)
        The identification input and output the model was fitted to.
    model : PIModel
        The fit (its thresholds, initial states and creep time constants fix the design).
    dt : float or None
        Sample period [s] (needed with creep).
    n_boot : int
        Replicates.
    level : float
        Interval coverage.
    seed : int
        Resampling seed.
    """
    from piezoid.hysteresis.pi import pi_bounds, pi_design
    from piezoid.hysteresis.reduced_lsq import (
        reduce_lstsq,
        replicate_rhs,
        solve_reduced,
        solve_reduced_many,
    )

    check_bootstrap(n_boot, level)
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    taus = np.zeros(0) if model.creep is None else model.creep.time_constants
    a = pi_design(x, model.thresholds, model.initial_state, taus, dt)
    lb, ub = pi_bounds(x, y, a.shape[1])
    red = reduce_lstsq(a, y)
    theta = solve_reduced(red, lb, ub)
    fitted = a @ theta
    resid = y - fitted
    block = block_length(resid)
    rng = np.random.default_rng(seed)
    reps = np.empty((n_boot, theta.size))
    # A^T b* = A^T A x̂ + A^T e*; A padded with zero rows to whole blocks of e*
    at_fitted = a.T @ fitted
    n_pad = -(-y.size // block) * block
    a_pad = np.zeros((n_pad, a.shape[1]))
    a_pad[: y.size] = a
    for start in range(0, n_boot, BATCH):
        b = min(BATCH, n_boot - start)
        ate = _block_rows(resid, b, block, rng) @ a_pad
        rhs = replicate_rhs(red, at_fitted[:, None] + ate.T)
        reps[start : start + b] = solve_reduced_many(red, lb, ub, rhs)
    n_op, m = model.thresholds.size, taus.size
    samples = {"weights": reps[:, :n_op], "output_offset": reps[:, -1]}
    if m:
        from piezoid.hysteresis.creep import CreepBank

        samples["creep.weights"] = reps[:, n_op : n_op + m]
        samples["creep.dominant_time_constant_s"] = np.array(
            [CreepBank(taus, r[n_op : n_op + m]).dominant_time_constant() for r in reps]
        )
    return Uncertainty(
        "residual-block-bootstrap",
        n_boot,
        level,
        seed,
        percentile_intervals(samples, level),
        block,
    )


def _flatten(params: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in params.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, name + "."))
        elif isinstance(v, int | float | list) and not isinstance(v, bool):
            out[name] = v
    return out


def bootstrap_refit(
    y: np.ndarray,
    y_hat: np.ndarray,
    refit: Callable[[np.ndarray], dict[str, Any]],
    names: list[str],
    n_boot: int,
    *,
    level: float = DEFAULT_LEVEL,
    seed: int = 0,
) -> Uncertainty:
    """Residual block bootstrap by refitting: ``refit(y*) -> params`` per replicate.

    Parameters
    ----------
    y, y_hat : ndarray, shape (n,)
        Target and fitted output on the identification data.
    refit : callable
        Fits the model to a replicate target and returns its ``params``.
    names : list of str
        Dotted parameter paths to give intervals for (those present in the params).
    n_boot : int
        Replicates.
    level, seed
        Interval coverage and resampling seed.
    """
    from piezoid.errors import FitError

    check_bootstrap(n_boot, level)
    y = np.asarray(y, dtype=np.float64).ravel()
    resid = y - np.asarray(y_hat, dtype=np.float64).ravel()
    block = block_length(resid)
    rng = np.random.default_rng(seed)
    got: dict[str, list[Any]] = {k: [] for k in names}
    failed = 0
    for start in range(0, n_boot, BATCH):
        e = block_residuals(resid, min(BATCH, n_boot - start), block, rng)
        for k in range(e.shape[0]):
            progress.advance("bootstrap refits", start + k, n_boot)
            try:
                flat = _flatten(refit(y_hat + e[k]))
            except (FitError, ParameterError, FloatingPointError, np.linalg.LinAlgError):
                failed += 1
                continue
            for name in names:
                if name in flat:
                    got[name].append(flat[name])
    progress.advance("bootstrap refits", n_boot, n_boot)
    if failed == n_boot:
        raise FitError(f"every one of the {n_boot} bootstrap refits failed")
    samples = {k: np.asarray(v, dtype=np.float64) for k, v in got.items() if v}
    return Uncertainty(
        "residual-block-bootstrap",
        n_boot,
        level,
        seed,
        percentile_intervals(samples, level),
        block,
        failed,
    )


def bootstrap_hysteresis(
    fit: Any,
    log: Any,
    n_boot: int,
    *,
    level: float = DEFAULT_LEVEL,
    seed: int = 0,
    n_deadzones: int = 15,
    refine: bool = True,
    tdnn: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``uncertainty`` of a :class:`~piezoid.hysteresis.fitting.HysteresisFit`.

    PI, modified PI and RDPI: residual block bootstrap of the fitted parameters (PI and
    modified PI on their forward fit, whose parameters the artifact stores; RDPI in its
    own direction). TDNN: an ensemble of ``n_boot`` networks trained from seeds
    ``seed + 1 ... seed + n_boot`` on the same data, giving a prediction band on the
    training log (network weights have no meaning one by one, so no parameter intervals).

    Parameters
    ----------
    fit : HysteresisFit
    log : Log
        The identification log the fit was made on (after any training range).
    n_boot : int
        Replicates (ensemble members for TDNN).
    level, seed
        Interval coverage and resampling seed.
    n_deadzones, refine, tdnn
        The fit's own options, repeated for the refits.

    Returns
    -------
    dict
        ``{method, n, level, seed, params: {NAME: {low, high}}, ...}``.
    """
    from piezoid.hysteresis.fitting import io_for

    check_bootstrap(n_boot, level)
    sigma = float(fit.info.get("smooth_sigma_samples", 0.0))
    name = fit.model_name
    dt = log.dt
    if name == "tdnn":
        return _tdnn_ensemble(fit, log, n_boot, level, seed, sigma, tdnn or {})
    if name == "rdpi":
        from piezoid.hysteresis.rdpi import fit_rdpi

        m = fit.predictor
        x, target = io_for(log, fit.direction, sigma)
        taus = None if m.creep is None else m.creep.time_constants

        def refit_rdpi(ys: np.ndarray) -> dict[str, Any]:
            return fit_rdpi(
                x,
                ys,
                dt,
                n_operators=m.thresholds.size,
                direction=fit.direction,
                creep_time_constants=taus,
                start=(m.c3, m.c4),
            ).model.to_params()

        names = ["c0", "c1", "c2", "d", "c3", "c4", "creep.weights"]
        names.append("creep.dominant_time_constant_s")
        unc = bootstrap_refit(
            target, m.predict(x, dt), refit_rdpi, names, n_boot, level=level, seed=seed
        )
        return unc.to_dict()
    u, y = io_for(log, "forward", sigma)
    fwd = fit.predictor if fit.direction == "forward" else fit.predictor.model
    if name == "pi":
        return bootstrap_pi(u, y, fwd, dt, n_boot, level=level, seed=seed).to_dict()
    if name == "mpi":
        from piezoid.hysteresis.mpi import fit_mpi

        h = fwd.hysteresis
        taus = None if h.creep is None else h.creep.time_constants
        initial = h.initial_state

        def refit_mpi(ys: np.ndarray) -> dict[str, Any]:
            return fit_mpi(
                u,
                ys,
                n_operators=h.thresholds.size,
                n_deadzones=fwd.dz_thresholds.size,
                initial=initial,
                refine=refine,
                creep_time_constants=taus,
                dt=dt,
            ).model.to_params()

        names = [
            "play.weights",
            "play.output_offset",
            "deadzone_inverse.weights",
            "play.creep.weights",
            "play.creep.dominant_time_constant_s",
        ]
        unc = bootstrap_refit(
            y, fwd.predict(u, dt), refit_mpi, names, n_boot, level=level, seed=seed
        )
        return unc.to_dict()
    raise ParameterError(f"no bootstrap for hysteresis model {name!r}")


def _tdnn_ensemble(
    fit: Any, log: Any, n: int, level: float, seed: int, sigma: float, opts: dict[str, Any]
) -> dict[str, Any]:
    from piezoid.hysteresis.fitting import io_for
    from piezoid.hysteresis.tdnn import fit_tdnn

    x, target = io_for(log, fit.direction, sigma)
    opts = {k: v for k, v in opts.items() if k != "seed"}
    preds = np.empty((n, x.size))
    for k in range(n):
        progress.advance("TDNN ensemble", k, n)
        net, _ = fit_tdnn(x, target, seed=seed + 1 + k, **opts)
        preds[k] = net.predict(x)
    progress.advance("TDNN ensemble", n, n)
    lo_q, hi_q = 0.5 * (1.0 - level), 0.5 * (1.0 + level)
    lo, hi = np.quantile(preds, [lo_q, hi_q], axis=0)
    width = hi - lo
    inside = float(np.mean((target >= lo) & (target <= hi)))
    return {
        "method": "seed-ensemble",
        "n": n,
        "level": level,
        "seed": seed,
        "params": {},
        "prediction_band": {
            "file": log.source,
            "mean_width": float(width.mean()),
            "max_width": float(width.max()),
            "share_of_target_inside": inside,
        },
    }
