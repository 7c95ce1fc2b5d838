"""Rate-dependent PI (seed 000)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from piezoid.errors import ParameterError
from piezoid.hysteresis.pi import equal_thresholds
from piezoid.hysteresis.rdpi import RDPIModel, fit_rdpi
from piezoid.signals import bursts, time_vector, two_tone

FS = 2000.0


def _truth(x):
    r = equal_thresholds(x, 6)
    d = np.array([0.15, 0.08, 0.05, 0.03, 0.02, 0.01])
    return RDPIModel(0.3, 2e-6, 0.12, d, 4e-4, 7e-4, r, np.zeros(6))


def test_recovers_rate_coefficients_from_multirate_data():
    t = time_vector(4.0, FS)
    x = bursts(t, [1.0, 4.0, 15.0, 40.0], 150.0)
    truth = _truth(x)
    y = truth.predict(x, 1 / FS)
    fit = fit_rdpi(x, y, 1 / FS, n_operators=6)
    # the model's own class, noise-free: the search must find (c3, c4) and a tiny residual
    assert fit.residual_rms < 1e-3 * np.ptp(y)
    assert_allclose([fit.model.c3, fit.model.c4], [4e-4, 7e-4], rtol=0.1, atol=0)
    assert (fit.model.d >= 0).all()


def test_slow_data_gives_negligible_rate_terms():
    t = time_vector(4.0, FS)
    x = two_tone(t, 75.0, 37.5)
    y = _truth(x).predict(x, 1 / FS)
    fit = fit_rdpi(x, y, 1 / FS, n_operators=6)
    # |x'| <= 530 V/s here: c * |x'| must stay small against the 150 V span
    assert max(fit.model.c3, fit.model.c4) * fit.max_rate < 1.0


def test_inverse_sign_constraint():
    t = time_vector(2.0, FS)
    x = two_tone(t, 75.0, 37.5)
    y = _truth(x).predict(x, 1 / FS)
    inv = fit_rdpi(y, x, 1 / FS, n_operators=6, direction="inverse")
    assert (inv.model.d <= 0).all()
    with pytest.raises(ParameterError, match="direction must be"):
        fit_rdpi(x, y, 1 / FS, direction="sideways")


def test_params_round_trip_and_validation():
    t = time_vector(1.0, FS)
    x = two_tone(t, 75.0, 37.5)
    m = _truth(x)
    m2 = RDPIModel.from_params(m.to_params())
    assert_allclose(m2.predict(x, 1 / FS), m.predict(x, 1 / FS), rtol=0, atol=1e-12)
    bad = {**m.to_params(), "c3": -1.0}
    with pytest.raises(ParameterError, match="c3 and c4 must be >= 0"):
        RDPIModel.from_params(bad)
