"""Classical PI: fitting, analytic inverse, refusal of bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numpy.testing import assert_allclose

from piezoid.errors import FitError, ParameterError
from piezoid.hysteresis.pi import PIModel, equal_thresholds, fit_pi, pi_inverse_params
from piezoid.signals import decaying_triangle, time_vector, two_tone

# PI(inverse(PI(x))) reproduces x up to rounding in sums of ~10 terms of size ~150
INVERSE = {"rtol": 0, "atol": 1e-9}


def _input():
    t = time_vector(4.0, 2000)
    return two_tone(t, 75.0, 37.5) + decaying_triangle(t, 2.0, 20.0, 0.0, 0.7)


def test_weights_recovered_from_noise_free_output():
    x = _input()
    r = equal_thresholds(x, 10)
    w = np.array([0.3, 0.05, 0.0, 0.08, 0.02, 0.04, 0.0, 0.01, 0.03, 0.02])
    truth = PIModel(r, w, np.zeros(10), output_offset=-1.5)
    fit = fit_pi(x, truth.predict(x), n_operators=10)
    # noise-free data of the model's own class: exact up to the solver's precision
    assert_allclose(fit.model.weights, w, rtol=0, atol=1e-6)
    assert_allclose(fit.model.output_offset, -1.5, rtol=0, atol=1e-6)
    assert fit.residual_rms < 1e-8


@settings(max_examples=80, deadline=None)
@given(
    w=arrays(np.float64, 8, elements=st.floats(0, 1)),
    w0=st.floats(0.05, 2),
    history=arrays(np.float64, st.integers(1, 20), elements=st.floats(-150, 150)),
    x=arrays(np.float64, st.integers(2, 200), elements=st.floats(-150, 150)),
    b=st.floats(-10, 10),
)
def test_inverse_is_exact(w, w0, history, x, b):
    w = w.copy()
    w[0] = w0
    r = np.arange(8) * 9.0
    # initial states reachable by some input history (the inverse formulas assume that;
    # the r = 0 state is the last input of the history)
    from piezoid.hysteresis.operators import play

    y0 = play(history, r)[1]
    m = PIModel(r, w, y0, output_offset=b)
    inv = m.inverse()
    assert_allclose(inv.predict(m.predict(x)), x, **INVERSE)
    y = m.predict(x)
    assert_allclose(m.predict(inv.predict(y)), y, **INVERSE)
    assert_allclose(inv.inverse().weights, w, rtol=1e-12, atol=1e-12)


def test_refuses_non_invertible():
    r = np.arange(4) * 10.0
    with pytest.raises(ParameterError, match="w0 = 0 must be > 0"):
        pi_inverse_params(np.array([0.0, 0.1, 0.1, 0.1]), r, np.zeros(4))
    with pytest.raises(ParameterError, match=r"weight w2 = -0\.5 makes the loading curve"):
        pi_inverse_params(np.array([0.3, 0.1, -0.5, 0.1]), r, np.zeros(4))


def test_bad_training_data():
    x = np.linspace(0, 100, 500)
    with pytest.raises(FitError, match="never reverses"):
        fit_pi(x, x)
    steps = np.tile([0.0, 50.0, 100.0, 50.0], 50)
    with pytest.raises(FitError, match="only 3 distinct levels"):
        fit_pi(steps, steps, n_operators=10)
    with pytest.raises(FitError, match="empty training range"):
        fit_pi(np.array([]), np.array([]))


def test_periodic_initial_state_starts_on_the_loop():
    t = time_vector(2.0, 1000)
    x = 75 + 70 * np.sin(2 * np.pi * t)
    m = PIModel(equal_thresholds(x, 6), np.full(6, 0.1), np.zeros(6))
    from piezoid.hysteresis.pi import initial_state

    y0 = initial_state(x[:1000], m.thresholds, "periodic")
    m2 = PIModel(m.thresholds, m.weights, y0)
    first = m2.predict(x[:1000])
    second = m2.predict(x)[1000:]
    assert_allclose(first, second, rtol=0, atol=1e-12)
