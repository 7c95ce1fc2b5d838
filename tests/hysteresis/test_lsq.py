"""Bounded least squares from the triangular factor of ``[A | b]``."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.hysteresis._lsq import (
    LSAccumulator,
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
