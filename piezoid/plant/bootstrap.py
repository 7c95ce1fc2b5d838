"""Bootstrap intervals of a fitted plant: residual bootstrap on the FRF.

The fitted model's response ``ĥ(jω_k)`` is kept and the *relative* residuals
``ε_k = h_k / ĥ_k - 1`` are resampled: ``h*_k = ĥ_k (1 + ε*_k)``. Relative, because the
measurement error of an FRF scales with its magnitude (a 1 % gain error is 1 % near the
resonance and 1 % on the roll-off). Each replicate is refitted with the same orders,
weights and iteration limits.

Which points are exchangeable: the points of a stepped-sine FRF come from separate
segments of the log, so their errors are independent and single points are resampled.
Neighbouring bins of a broadband (Welch H1) estimate share the window's main lobe, so
there the residuals are resampled in blocks of neighbouring frequencies, as long as
their correlation (lag of the autocorrelation of ε first below 1/e, times 2).

Replicates whose refit is unstable (with stability required) or fails are left out and
counted. The replicate transfer functions are kept (``replicates``) so a controller can
be designed on each of them (``design-controller --bootstrap-plant``).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from piezoid import progress
from piezoid.errors import FitError, ParameterError
from piezoid.hysteresis.bootstrap import check_bootstrap, percentile_intervals
from piezoid.plant.identify import PlantFit, fit_plant, plant_body
from piezoid.plant.invfreqs import freqresp
from piezoid.plant.reduce import pole_table

__all__ = ["bootstrap_plant", "frf_block_length"]

#: Scalars of the reduced models given intervals (their dotted paths in the artifact).
REDUCED_KEYS = {
    "third_order": ("gamma", "b2", "b1", "b0"),
    "second_order": ("delta", "two_xi_omega", "omega_m2", "freq_hz", "xi_m"),
    "first_order": ("K", "T"),
}


def frf_block_length(eps: np.ndarray, method: str) -> int:
    """Block length [points] of the FRF residual bootstrap (see the module docstring)."""
    if method != "broadband":
        return 1
    e = np.asarray(eps, dtype=np.complex128)
    e = e - e.mean()
    var = float(np.vdot(e, e).real)
    n = e.size
    if n < 8 or var <= 0:
        return 1
    acf = np.array([np.vdot(e[: n - k], e[k:]).real for k in range(n // 4)]) / var
    below = np.flatnonzero(acf < np.exp(-1.0))
    tau = int(below[0]) if below.size else n // 4
    return int(max(1, min(2 * tau, n // 5)))


def _n_pairs(poles: np.ndarray) -> int:
    return int(np.sum(np.abs(poles.imag) > 1e-9 * np.abs(poles)))


def _matched(est: np.ndarray, rep: np.ndarray) -> np.ndarray:
    """``rep`` reordered to pair each estimated pole with its nearest replicate pole."""
    from scipy.optimize import linear_sum_assignment

    scale = np.maximum(np.abs(est), 1e-300)[:, None]
    cost = np.abs(est[:, None] - rep[None, :]) / scale
    _, cols = linear_sum_assignment(cost)
    return rep[cols]


def bootstrap_plant(
    pf: PlantFit,
    n_boot: int,
    *,
    nb: int,
    na: int,
    weights: str = "ones",
    max_iter: int = 50,
    tol: float = 1e-8,
    allow_unstable: bool = False,
    delay: float | str | None = None,
    allow_fast_poles: bool = False,
    level: float = 0.9,
    seed: int = 0,
) -> dict[str, Any]:
    """The ``uncertainty`` of a plant fit.

    Parameters
    ----------
    pf : PlantFit
        The fit (its FRF and transfer function).
    n_boot : int
        Replicates.
    nb, na, weights, max_iter, tol, allow_unstable, delay, allow_fast_poles
        The fit's own options, repeated for the refits (a fitted delay, ``"auto"``, is
        refitted per replicate and gets an interval, ``tf.delay_s``).
    level : float
        Interval coverage.
    seed : int
        Resampling seed.

    Returns
    -------
    dict
        ``{method, n, level, seed, block_length_points, n_failed, params: {NAME: {low,
        high}}, replicates: [{num, den, delay_s}, ...]}``; NAME is a dotted path into the
        plant-model artifact (``poles.re``, ``resonances.freq_hz``, ``dc_gain``,
        ``reduced.second_order.freq_hz`` ...).
    """
    check_bootstrap(n_boot, level)
    if n_boot == 0:
        raise ParameterError("--bootstrap needs at least 1 replicate")
    tau = float(pf.fit.delay_s)
    h_hat = freqresp(pf.fit.num, pf.fit.den, pf.frf.omega) * np.exp(-1j * pf.frf.omega * tau)
    eps = pf.frf.h / h_hat - 1.0
    block = frf_block_length(eps, pf.frf.method)
    m = eps.size
    rng = np.random.default_rng(seed)
    est = plant_body(pf)
    est_poles = np.array([complex(p["re"], p["im"]) for p in est["poles"]])
    n_res = len(est["resonances"])
    samples: dict[str, list[Any]] = {}
    replicates: list[dict[str, list[float]]] = []
    failed = 0

    def add(name: str, value: Any) -> None:
        samples.setdefault(name, []).append(value)

    n_blocks = -(-m // block)
    for i in range(n_boot):
        progress.advance("plant bootstrap refits", i, n_boot)
        starts = rng.integers(0, m - block + 1, size=n_blocks)
        idx = (starts[:, None] + np.arange(block)).ravel()[:m]
        frf_star = replace(pf.frf, h=h_hat * (1.0 + eps[idx]), notes=())
        try:
            rep = fit_plant(
                frf_star,
                nb,
                na,
                weights=weights,
                max_iter=max_iter,
                tol=tol,
                allow_unstable=allow_unstable,
                delay=delay,
                allow_fast_poles=allow_fast_poles,
            )
        except (FitError, ParameterError, np.linalg.LinAlgError):
            failed += 1
            continue
        num, den = np.asarray(rep.fit.num, float), np.asarray(rep.fit.den, float)
        # the artifact's pole list: one entry per real pole and per complex pair
        poles = np.array([q.value for q in pole_table(np.roots(den))])
        if poles.size != est_poles.size or _n_pairs(poles) != _n_pairs(est_poles):
            failed += 1
            continue
        rep_tau = float(rep.fit.delay_s)
        replicates.append({"num": num.tolist(), "den": den.tolist(), "delay_s": rep_tau})
        if delay == "auto":
            add("tf.delay_s", rep_tau)
        p = _matched(est_poles, poles)
        add("tf.num", num.tolist())
        add("tf.den", den.tolist())
        add("poles.re", p.real.tolist())
        add("poles.im", p.imag.tolist())
        wn = np.abs(p)
        add("poles.omega_n", wn.tolist())
        add("poles.zeta", (-p.real / np.maximum(wn, 1e-300)).tolist())
        if n_res:
            # resonances in the estimate's order: the matched complex poles with im > 0
            res = [q for q, e in zip(p, est_poles, strict=True) if e.imag != 0]
            add("resonances.freq_hz", [abs(q) / (2 * np.pi) for q in res])
            add("resonances.zeta", [-q.real / abs(q) for q in res])
        dc = float(np.real(num[-1] / den[-1])) if den[-1] != 0 else np.nan
        if np.isfinite(dc):
            add("dc_gain", dc)
        for order, keys in REDUCED_KEYS.items():
            red = rep.reduced.get(order, {})
            if "error" in red or "error" in est["reduced"].get(order, {"error": ""}):
                continue
            for k in keys:
                add(f"reduced.{order}.{k}", float(red[k]))
    progress.advance("plant bootstrap refits", n_boot, n_boot)
    if not replicates:
        raise FitError(f"every one of the {n_boot} bootstrap refits of the plant failed")
    arrays = {}
    for k, v in samples.items():
        arrays[k] = np.asarray(v, dtype=np.float64)
    return {
        "method": "frf-residual-bootstrap",
        "n": n_boot,
        "level": level,
        "seed": seed,
        "block_length_points": block,
        "n_failed": failed,
        "params": percentile_intervals(arrays, level),
        "replicates": replicates,
    }
