"""TDNN and its Levenberg-Marquardt trainer (seed 004)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from piezoid.errors import ParameterError
from piezoid.hysteresis.tdnn import (
    TDNNModel,
    delay_matrix,
    fit_tdnn,
    network_jacobian,
    network_output,
    train_lm,
)
from piezoid.signals import bursts, time_vector


def _data(n=1500):
    t = time_vector(n / 1000, 1000)
    x = bursts(t, [2.0, 7.0], 150.0)
    y = 0.4 * x + 5 * np.sin(x / 25) + 0.002 * np.cumsum(np.diff(x, prepend=x[0]) ** 2)
    return x, y


def test_delay_matrix():
    z = delay_matrix(np.array([1.0, 2.0, 3.0]), 2)
    assert z.tolist() == [[1, 1, 1], [2, 1, 1], [3, 2, 1]]


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    z = rng.uniform(-1, 1, size=(40, 6))
    hidden = 4
    theta = rng.normal(size=hidden * 6 + 2 * hidden + 1)
    jac = network_jacobian(theta, z, hidden)
    fd = np.empty_like(jac)
    h = 1e-6
    for i in range(theta.size):
        tp, tm = theta.copy(), theta.copy()
        tp[i] += h
        tm[i] -= h
        fd[:, i] = (network_output(tp, z, hidden) - network_output(tm, z, hidden)) / (2 * h)
    # central differences: error O(h²) ~ 1e-12 plus rounding ~1e-10
    assert_allclose(jac, fd, rtol=0, atol=1e-8)


def test_accepted_steps_never_increase_the_cost():
    x, y = _data()
    _, rec = fit_tdnn(x, y, delays=5, hidden=6, epochs=40, division="random")
    mse = np.array(rec.train_mse)
    assert np.all(np.diff(mse) <= 0)  # rejected epochs keep the cost, accepted ones lower it
    assert mse[-1] < 0.05 * mse[0]


def test_early_stopping_on_a_crafted_validation_block():
    x, y = _data(1200)
    z = delay_matrix((x - 75) / 75, 3)
    t = (y - y.mean()) / np.ptp(y)
    hidden = 5
    theta0 = np.random.default_rng(0).normal(scale=0.3, size=hidden * 4 + 2 * hidden + 1)
    idx = np.arange(x.size)
    t_bad = t.copy()
    t_bad[1000:] = -t[1000:]  # the validation block contradicts the training data
    _, rec = train_lm(
        theta0, z, t_bad, hidden, train=idx[:1000], val=idx[1000:], test=idx[:0], epochs=500
    )
    assert rec.stop_reason == "validation error rose 6 times in a row"
    assert len(rec.train_mse) - 1 == rec.best_epoch + 6


def test_same_seed_same_weights_and_round_trip():
    x, y = _data()
    a, _ = fit_tdnn(x, y, delays=4, hidden=3, epochs=15, seed=7)
    b, _ = fit_tdnn(x, y, delays=4, hidden=3, epochs=15, seed=7)
    c, _ = fit_tdnn(x, y, delays=4, hidden=3, epochs=15, seed=8)
    assert np.array_equal(a.w1, b.w1) and np.array_equal(a.w2, b.w2)
    assert not np.array_equal(a.w1, c.w1)
    m = TDNNModel.from_params(a.to_params())
    assert_allclose(m.predict(x), a.predict(x), rtol=0, atol=1e-12)


def test_bad_parameters():
    x, y = _data(1200)
    with pytest.raises(ParameterError, match="ratios"):
        fit_tdnn(x, y, ratios=(0.5, 0.5, 0.5))
    bad = {**fit_tdnn(x, y, delays=2, hidden=2, epochs=1)[0].to_params(), "delays": 9}
    with pytest.raises(ParameterError, match="shapes do not match"):
        TDNNModel.from_params(bad)
