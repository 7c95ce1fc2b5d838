"""Rate-dependent PI (seed 000)."""

from __future__ import annotations

import json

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


def test_linear_fit_in_chunks_equals_one_shot(monkeypatch):
    from piezoid.hysteresis import rdpi
    from piezoid.hysteresis.pi import equal_thresholds

    n, dt = 5000, 2e-4
    t = np.arange(n) * dt
    x = 75 + 70 * np.sin(2 * np.pi * 3 * t) * np.cos(2 * np.pi * 0.4 * t)
    x = x + 0.05 * np.random.default_rng(0).standard_normal(n)
    y = 0.1 * x + 2e-6 * x**3 + 0.3 * np.sin(2 * np.pi * 3 * t + 0.2)
    r = equal_thresholds(x, 8)
    one, rms1 = rdpi._linear_fit(x, y, dt, r, 1e-4, 3e-4, 1)
    monkeypatch.setattr(rdpi, "LS_CHUNK", 333)
    many, rms2 = rdpi._linear_fit(x, y, dt, r, 1e-4, 3e-4, 1)
    # chunked triangular updates are backward stable: the same solution to rounding
    np.testing.assert_allclose(many, one, rtol=1e-8, atol=1e-12)
    assert rms2 == pytest.approx(rms1, rel=1e-10)
    direct = rdpi.RDPIModel(one[-1], one[0], one[1], one[2:-1], 1e-4, 3e-4, r, np.zeros(8))
    # the RMS read off the factor is the RMS of the model's own residual
    assert rms1 == pytest.approx(np.sqrt(np.mean((direct.predict(x, dt) - y) ** 2)), rel=1e-9)


def _never_reached_log(tmp_path):
    """A 0-150 V triangle log (1 Hz, |u'| = 300 V/s) and its displacement, from a file."""
    from piezoid.data import read_log
    from piezoid.signals import triangle

    fs = 1000.0
    t = time_vector(3.0, fs)
    u = triangle(t, 1.0, 150.0)
    y = 0.5 * u + 3.0 * np.sin(2 * np.pi * t)
    path = tmp_path / "never_reached.csv"
    np.savetxt(path, np.c_[t, u, y], delimiter=",", header="t_s,u_V,y_um", comments="")
    return read_log(path)


def test_an_operator_the_log_never_moves_is_a_zero_column_not_a_crash(tmp_path):
    # at c3 >= 0.275 s the rate-shifted input u - c3 |u'| never reaches the largest
    # threshold (67.5 V): its operator column is all zero. The column norms were floored at
    # finfo.tiny, whose square underflows to 0 in np.outer: 0/0, then "SVD did not converge"
    from piezoid.hysteresis.operators import rate_play
    from piezoid.hysteresis.rdpi import unexcited_operators

    log = _never_reached_log(tmp_path)
    fit = fit_rdpi(log.u, log.y, log.dt, c_bounds=(0.3, 0.6), grid=3, polish_iter=5)
    m = fit.model
    assert np.all(np.isfinite(m.d)) and np.isfinite(fit.residual_rms)
    assert fit.unexcited == (67.5,)
    assert m.d[-1] == 0.0  # not identified: held at 0
    # the mask is the operators whose output stays exactly at its zero start
    f, _ = rate_play(log.u, m.thresholds, m.c3, m.c4, log.dt, np.zeros(m.thresholds.size))
    still = np.all(f == 0.0, axis=0)
    assert np.array_equal(still, unexcited_operators(log.u, log.dt, m.thresholds, m.c3, m.c4))


def test_fit_hysteresis_names_the_unexcited_thresholds(tmp_path, monkeypatch):
    from click.testing import CliRunner

    from piezoid.cli.main import cli
    from piezoid.hysteresis import rdpi

    log = _never_reached_log(tmp_path)
    real = rdpi.fit_rdpi
    # the rate search of the benchmark log that failed ends where this one's does
    monkeypatch.setattr(
        rdpi, "fit_rdpi", lambda *a, **k: real(*a, **{**k, "c_bounds": (0.3, 0.6), "grid": 3})
    )
    out = tmp_path / "m.json"
    args = ["fit-hysteresis", str(tmp_path / log.source), "--model", "rdpi", "-o", str(out)]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    assert "1 of 10 operators never moved on this log (thresholds 67.5" in r.stderr
    doc = json.loads(out.read_text())
    assert any("never moved" in w for w in doc["warnings"])
