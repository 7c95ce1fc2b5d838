"""The RDPI fit's outer search and its Gram-matrix evaluations (issue 12, item 5)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO

from piezoid.hysteresis import rdpi
from piezoid.hysteresis._lsq import bounded_lstsq
from piezoid.hysteresis.operators import rate_play
from piezoid.hysteresis.pi import equal_thresholds
from piezoid.signals import bursts, time_vector

FS = 2000.0


def _log(c3: float, c4: float, noise: float = 0.0, seed: int = 0):
    t = time_vector(4.0, FS)
    x = bursts(t, [1.0, 4.0, 15.0, 40.0], 150.0)
    r = equal_thresholds(x, 6)
    d = np.array([0.15, 0.08, 0.05, 0.03, 0.02, 0.01])
    y = rdpi.RDPIModel(0.3, 2e-6, 0.12, d, c3, c4, r, np.zeros(6)).predict(x, 1 / FS)
    return x, y + noise * np.random.default_rng(seed).standard_normal(x.size)


def test_nelder_mead_takes_scipys_steps():
    from scipy.optimize import minimize

    calls: list[tuple[float, float]] = []

    def rosen(p):
        calls.append((float(p[0]), float(p[1])))
        return float(100 * (p[1] - p[0] ** 2) ** 2 + (1 - p[0]) ** 2)

    simplex = np.array([[-1.2, 1.0], [-0.7, 1.0], [-1.2, 1.5]])
    for iters in (5, 40, 400):
        calls.clear()
        ref = minimize(
            rosen,
            simplex[0],
            method="Nelder-Mead",
            options={"initial_simplex": simplex, "maxiter": iters, "xatol": 1e-3},
        )
        ref_calls = list(calls)
        calls.clear()
        ours = rdpi._nelder_mead(rosen, simplex, iters, xatol=1e-3)
        # the same points in the same order, so the same answer bit for bit
        assert calls == ref_calls
        assert np.array_equal(ours, ref.x)


def _values(rng_seed: int, size: int, centre: tuple[float, float]) -> np.ndarray:
    i, j = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    # one tilted valley (c3 and c4 trade against each other), minimum off the diagonal
    a, b = i - centre[0], j - centre[1]
    noise = 1e-3 * np.random.default_rng(rng_seed).random((size, size))
    return (a + 0.6 * b) ** 2 + 0.3 * (a - b) ** 2 + noise


@pytest.mark.parametrize("centre", [(0.0, 5.0), (4.3, 1.2), (5.0, 5.0), (2.0, 2.0), (0.0, 0.0)])
def test_grid_descent_finds_the_grid_minimum(centre):
    size = 6
    g = _values(1, size, centre)
    asked: list[tuple[int, int]] = []

    def value(i, j):
        asked.append((i, j))
        return float(g[i, j])

    best = rdpi._grid_descent(value, size)
    assert best == tuple(int(v) for v in np.unravel_index(np.argmin(g), g.shape))
    assert len(asked) == len(set(asked)) < size * size


def test_grid_descent_breaks_ties_like_a_full_scan():
    g = np.ones((4, 4))
    g[2, 2] = g[2, 0] = 0.0  # two equal minima in one row: row-major order picks (2, 0)
    assert rdpi._grid_descent(lambda i, j: float(g[i, j]), 4) == (2, 0)


def _reference_linear_fit(x, y, dt, r, c3, c4, sign):
    """The same bounded LS from the explicit design matrix and its ridge rows (QR)."""
    f, _ = rate_play(x, r, c3, c4, dt)
    a = np.column_stack([x**3, x, f, np.ones(x.size)])
    n, p = a.shape
    norms = np.sqrt(np.sum(a**2, axis=0) / n)
    ridge = np.zeros((p, p))
    ridge[: p - 1, : p - 1] = np.sqrt(rdpi.RIDGE * n) * np.eye(p - 1)
    lb = np.full(p, -np.inf)
    ub = np.full(p, np.inf)
    (lb if sign > 0 else ub)[2 : 2 + r.size] = 0.0
    z, _ = bounded_lstsq(
        np.vstack([a / norms, ridge]), np.concatenate([y, np.zeros(p)]), lb * norms, ub * norms
    )
    theta = z / norms
    return theta, float(np.sqrt(np.mean((a @ theta - y) ** 2)))


@pytest.mark.parametrize("sign", [1, -1])
@pytest.mark.parametrize(("c3", "c4"), [(1e-7, 1e-7), (4e-4, 7e-4), (2e-3, 1e-5)])
def test_gram_evaluation_equals_the_explicit_system(monkeypatch, sign, c3, c4):
    x, y = _log(4e-4, 7e-4, noise=0.3, seed=2)
    if sign < 0:
        x, y = y, x
    monkeypatch.setattr(rdpi, "LS_CHUNK", 1000)  # several chunks, a short last one
    r = equal_thresholds(x, 6)
    theta, rms = rdpi._linear_fit(x, y, 1 / FS, r, c3, c4, sign)
    ref, ref_rms = _reference_linear_fit(x, y, 1 / FS, r, c3, c4, sign)
    # normal equations square the (ridge-bounded, about 1e4) condition number of the
    # scaled system: agreement to about 1e-7 relative in the weights, and the residual,
    # which is flat in the weights at the optimum, to far better
    np.testing.assert_allclose(theta, ref, rtol=2e-6, atol=1e-9 * np.max(np.abs(ref)))
    assert rms == pytest.approx(ref_rms, rel=1e-9)


def _full_grid_search(x, y, dt, n_op):
    """What fit_rdpi did before the coordinate descent: every grid point, then scipy's NM."""
    from scipy.optimize import minimize

    r = equal_thresholds(x, n_op)
    fx = rdpi._fixed(x, y, dt)
    max_rate = float(np.quantile(fx.rate, 0.999))
    c_hi = 0.5 * 0.5 * float(np.ptp(x)) / max_rate
    lo, hi = np.log(1e-6 * c_hi), np.log(c_hi)
    cache = {}

    def evaluate(p):
        q = np.clip(p, lo, hi)
        key = (float(q[0]), float(q[1]))
        if key not in cache:
            cache[key] = rdpi._linear_fit(
                x, y, dt, r, float(np.exp(q[0])), float(np.exp(q[1])), 1, fx
            )[1]
        return cache[key]

    axis = np.linspace(lo, hi, 6)
    best = min(((a, b) for a in axis for b in axis), key=lambda p: evaluate(np.array(p)))
    step = (hi - lo) / 5
    simplex = np.array([best, (best[0] + step, best[1]), (best[0], best[1] + step)])
    res = minimize(
        evaluate,
        np.array(best),
        method="Nelder-Mead",
        options={"initial_simplex": np.clip(simplex, lo, hi), "maxiter": 40, "xatol": 1e-3},
    )
    evaluate(res.x)
    key = min(cache, key=cache.get)
    return np.exp(key[0]), np.exp(key[1]), len(cache)


@pytest.mark.parametrize(("c3", "c4"), [(4e-4, 7e-4), (1e-6, 1e-3), (3e-4, 3e-5)])
def test_search_lands_where_the_full_grid_did(c3, c4):
    x, y = _log(c3, c4, noise=0.2, seed=3)
    fit = rdpi.fit_rdpi(x, y, 1 / FS, n_operators=6)
    ref_c3, ref_c4, ref_evals = _full_grid_search(x, y, 1 / FS, 6)
    assert (fit.model.c3, fit.model.c4) == pytest.approx((ref_c3, ref_c4), rel=1e-12)
    assert fit.evaluations < ref_evals


def test_rdpi_fit_needs_no_scipy_optimize():
    # scipy.optimize costs about half a second of start-up: the RDPI fit does without it
    code = (
        "import sys; from piezoid.hysteresis.fitting import fit_log; "
        "from piezoid.data import read_log; "
        "fit_log(read_log('datasets/stack-a/ident_multirate.csv'), 'rdpi'); "
        "print('scipy.optimize' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "False"


def test_box_widens_when_the_optimum_is_on_its_edge():
    """stack-a's burst log has its forward optimum just beyond the default box's edge."""
    from pathlib import Path

    from piezoid.data import read_log
    from piezoid.hysteresis.rdpi import fit_rdpi

    log = read_log(Path(__file__).resolve().parents[2] / "datasets/stack-a/ident_multirate.csv")
    fit = fit_rdpi(log.u, log.y, log.dt)
    rate = float(np.quantile(np.abs(np.gradient(log.u, log.dt)), 0.999))
    edge = 0.25 * float(np.ptp(log.u)) / rate  # the default box's upper edge [s]
    assert fit.c_bounds[1] > edge  # widened ...
    assert max(fit.model.c3, fit.model.c4) > edge  # ... because the optimum lies beyond it
    assert not fit.on_bound
    narrow = fit_rdpi(log.u, log.y, log.dt, c_bounds=(1e-6 * edge, edge))
    # a box the caller gives is kept, and an optimum on its edge is flagged
    assert narrow.c_bounds[1] == pytest.approx(edge, rel=1e-12) and narrow.on_bound
    assert narrow.residual_rms >= fit.residual_rms
