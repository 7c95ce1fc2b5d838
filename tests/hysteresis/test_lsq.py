"""Bounded least squares from the triangular factor of ``[A | b]``, and the bounded LM."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.hysteresis._lsq import (
    LSAccumulator,
    bounded_lm,
    bounded_lstsq,
    bounded_lstsq_r,
    triangular_factor,
)


def _problem(n: int = 3000, p: int = 8, seed: int = 3):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, p)) @ np.diag(np.logspace(0, 3, p))
    x_true = np.concatenate([[-0.5, 0.2, 1.0], rng.uniform(-1, 1, p - 3)])
    b = a @ x_true + 0.1 * rng.standard_normal(n)
    lb = np.full(p, -np.inf)
    ub = np.full(p, np.inf)
    lb[:2] = 0.0  # x0 wants -0.5: the bound is active
    ub[2] = 0.5  # x2 wants 1.0: active
    return a, b, lb, ub


def test_unconstrained_matches_lstsq_and_residual_from_factor():
    a, b, _, _ = _problem()
    p = a.shape[1]
    x, rms = bounded_lstsq(a, b, np.full(p, -np.inf), np.full(p, np.inf))
    ref = np.linalg.lstsq(a, b, rcond=None)[0]
    # same problem, two backward-stable solvers: agreement to rounding of cond ~1e3
    np.testing.assert_allclose(x, ref, rtol=1e-10, atol=1e-12)
    direct = float(np.sqrt(np.mean((a @ x - b) ** 2)))
    assert rms == pytest.approx(direct, rel=1e-10)  # ||Rx-Qtb||² + ρ² is the residual identity


def test_bounds_active_and_kkt():
    a, b, lb, ub = _problem()
    x, rms = bounded_lstsq(a, b, lb, ub)
    assert x[0] == 0.0 and x[2] == 0.5  # held on their bounds
    g = a.T @ (a @ x - b)  # gradient of ½||ax-b||²
    scale = np.linalg.norm(a, axis=0) * np.linalg.norm(b)
    free = np.ones(x.size, bool)
    free[[0, 2]] = False
    free &= ~((x == 0) & (np.arange(x.size) < 2))
    # KKT: zero gradient on free variables (to rounding), outward-pointing on held ones
    np.testing.assert_allclose(g[free] / scale[free], 0.0, atol=1e-10)
    assert g[0] >= 0 and g[2] <= 0
    assert rms == pytest.approx(float(np.sqrt(np.mean((a @ x - b) ** 2))), rel=1e-10)


def test_chunked_accumulation_equals_one_shot():
    a, b, lb, ub = _problem(n=5001)
    x1, rms1 = bounded_lstsq(a, b, lb, ub)
    acc = LSAccumulator(a.shape[1])
    for s in range(0, a.shape[0], 777):
        acc.add(a[s : s + 777], b[s : s + 777])
    assert acc.n == a.shape[0]
    x2, rms2 = acc.solve(lb, ub)
    # re-factorising stacked factors is backward stable: same solution to rounding
    np.testing.assert_allclose(x2, x1, rtol=1e-9, atol=1e-12)
    assert rms2 == pytest.approx(rms1, rel=1e-10)


def test_short_system_is_padded():
    a = np.array([[1.0, 2.0, 0.0]])
    r = triangular_factor(a, np.array([3.0]))
    assert r.shape == (4, 4)
    x, rms = bounded_lstsq_r(r, 1, np.full(3, -np.inf), np.full(3, np.inf))
    assert float((a @ x)[0]) == pytest.approx(3.0, abs=1e-12)
    assert rms == pytest.approx(0.0, abs=1e-12)


def test_accumulator_rejects_wrong_width():
    with pytest.raises(ValueError, match="3 columns"):
        LSAccumulator(3).add(np.zeros((4, 2)), np.zeros(4))


def _lag_problem():
    """A linear problem with nearly collinear columns (log-spaced lags of a random walk,
    as the creep bank is) whose optimum has bounds active on both sides."""
    from piezoid.hysteresis.creep import creep_lags

    rng = np.random.default_rng(3)
    n = 3000
    u = np.cumsum(rng.standard_normal(n))
    u -= u.mean()
    a = np.column_stack([u, creep_lags(u, np.geomspace(0.01, 1.0, 7), 1e-3), np.ones(n)])
    w = np.array([1.0, 0.3, -0.2, 0.25, 0.0, -0.1, 0.2, 0.05, 2.0])
    b = a @ w + 0.01 * rng.standard_normal(n)
    lb = np.concatenate([np.zeros(8), [-np.inf]])
    ub = np.full(9, np.inf)
    lb[1], ub[1] = -np.inf, 0.15  # the first lag wants about 0.19: held by its upper bound
    return a, b, lb, ub


def test_bounded_lm_reaches_the_bounded_optimum_in_few_iterations():
    a, b, lb, ub = _lag_problem()
    exact, _ = bounded_lstsq(a, b, lb, ub)
    assert exact[5] == 0.0 and exact[1] == 0.15  # a lower and an upper bound active
    calls = []

    def jac(x):
        calls.append(1)
        return a

    x0 = np.concatenate([np.full(8, 0.1), [0.0]])
    x, cost = bounded_lm(lambda x: a @ x - b, jac, x0, lb, ub, max_iter=10, rtol=1e-12)
    # a linear problem: Gauss-Newton with the right active set lands on the optimum in 8
    # iterations; steps clipped onto the bounds (the earlier LM) were still 0.03 away
    # after 20 and needed 27. Tolerance: what is left of the damping (measured 1e-9)
    np.testing.assert_allclose(x, exact, rtol=0, atol=1e-8)
    assert cost == pytest.approx(float(np.sum((a @ exact - b) ** 2)), rel=1e-10)
    assert len(calls) <= 9
    assert np.all(x >= lb) and np.all(x <= ub)
