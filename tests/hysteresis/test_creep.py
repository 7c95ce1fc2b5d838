"""Creep lags in the PI, modified PI and RDPI models: identification, inverse, stepper."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from piezoid.data import Log
from piezoid.hysteresis.creep import (
    CreepBank,
    auto_time_constants,
    choose_creep,
    creep_lags,
    slow_content,
)
from piezoid.hysteresis.fitting import fit_log
from piezoid.hysteresis.mpi import fit_mpi
from piezoid.hysteresis.pi import PIModel, equal_thresholds, fit_pi
from piezoid.hysteresis.stepper import stepper
from piezoid.metrics import fit_metrics
from piezoid.signals import bursts, decaying_triangle, time_vector, two_tone

DT = 1e-3
#: An exact identity evaluated in floating point over thousands of samples.
INVERSE_ATOL = 1e-9
#: Issue 14: the dominant creep time constant within 30 %.
TAU_RTOL = 0.3
TRUE_TAUS = np.array([0.03, 0.5])
TRUE_CREEP = np.array([0.01, 0.05])  # µm/V: 0.5 s carries most of the drift


def _truth(u: np.ndarray) -> PIModel:
    r = equal_thresholds(u, 10)
    w = np.array([0.6, 0.12, 0.09, 0.07, 0.05, 0.04, 0.03, 0.02, 0.015, 0.01])
    return PIModel(r, w, np.zeros(10), 0.0, 2.0, CreepBank(TRUE_TAUS, TRUE_CREEP))


def _ident() -> tuple[np.ndarray, np.ndarray, PIModel]:
    """8 s of the slow two-tone drive (0.5 and 1.5 Hz) on a PI + creep stage, 10 nm noise."""
    u = two_tone(time_vector(8.0, 1 / DT), 60.0, 25.0)
    truth = _truth(u)
    y = truth.predict(u, DT) + 0.01 * np.random.default_rng(1).standard_normal(u.size)
    return u, y, truth


def _log(u: np.ndarray, y: np.ndarray) -> Log:
    return Log.from_arrays(u, y, DT, source="creep.csv")


def _minor_loops() -> np.ndarray:
    return decaying_triangle(time_vector(6.0, 1 / DT), 1.0, 50.0, 60.0, 0.75)


def test_lags_match_the_first_order_recursion() -> None:
    x = np.random.default_rng(0).uniform(0, 100, 500)
    taus = np.array([0.005, 0.05])
    z = creep_lags(x, taus, DT)
    a = np.exp(-DT / taus)
    ref = np.empty_like(z)
    ref[0] = x[0]
    for k in range(1, x.size):
        ref[k] = a * ref[k - 1] + (1 - a) * x[k - 1]
    # same recursion, different summation order
    assert_allclose(z, ref, rtol=1e-12, atol=1e-10)


def test_auto_range_follows_length_and_sample_period() -> None:
    taus = auto_time_constants(6.0, 1e-3)
    assert taus[0] == pytest.approx(0.01) and taus[-1] == pytest.approx(2.0)
    assert auto_time_constants(6.0, 1e-2)[0] == pytest.approx(0.05)  # 5 samples
    assert auto_time_constants(0.02, 1e-3).size == 0  # too short for any creep
    short = np.sin(np.linspace(0, 6, 20))
    assert choose_creep("auto", short, 1e-3).time_constants.size == 0
    with pytest.raises(ValueError, match="too short"):
        choose_creep(3, short, 1e-3)


def test_creep_auto_halves_minor_loop_error_and_finds_the_time_constant() -> None:
    u, y, truth = _ident()
    um = _minor_loops()
    ym = truth.predict(um, DT)
    plain = fit_pi(u, y, n_operators=10)
    choice = choose_creep("auto", u, DT)
    assert choice.warning is None
    crept = fit_pi(u, y, n_operators=10, creep_time_constants=choice.time_constants, dt=DT)
    e_plain = fit_metrics(ym, plain.model.predict(um, DT))["max_error_pct"]
    e_creep = fit_metrics(ym, crept.model.predict(um, DT))["max_error_pct"]
    assert e_creep <= 0.5 * e_plain, (e_plain, e_creep)
    tau = crept.model.creep.dominant_time_constant()
    assert tau == pytest.approx(TRUE_TAUS[1], rel=TAU_RTOL)


def test_pi_inverse_with_creep_cancels_the_forward_model() -> None:
    u, _, truth = _ident()
    y = truth.predict(u, DT)
    assert_allclose(truth.inverse_predict(y, DT), u, rtol=0, atol=INVERSE_ATOL)
    # and the fitted model (noise-free data) against itself, from a nonzero initial state
    choice = choose_creep("auto", u, DT)
    fitted = fit_pi(u, y, creep_time_constants=choice.time_constants, dt=DT, initial="periodic")
    um = _minor_loops()
    assert_allclose(
        fitted.model.inverse_predict(fitted.model.predict(um, DT), DT), um, atol=INVERSE_ATOL
    )


def test_mpi_inverse_with_creep_cancels_and_creep_helps() -> None:
    u, y, truth = _ident()
    taus = choose_creep("auto", u, DT).time_constants
    plain = fit_mpi(u, y, n_operators=10, n_deadzones=5, max_iter=5)
    fit = fit_mpi(u, y, n_operators=10, n_deadzones=5, creep_time_constants=taus, dt=DT, max_iter=5)
    m = fit.model
    assert m.hysteresis.creep is not None
    um = _minor_loops()
    z = m.predict(um, DT)
    assert_allclose(m.inverse_predict(z, DT), um, rtol=0, atol=INVERSE_ATOL)
    ym = truth.predict(um, DT)
    e_plain = fit_metrics(ym, plain.model.predict(um, DT))["max_error_pct"]
    e_creep = fit_metrics(ym, m.predict(um, DT))["max_error_pct"]
    assert e_creep <= 0.5 * e_plain, (e_plain, e_creep)


def test_rdpi_forward_with_creep_fits_better() -> None:
    u, y, truth = _ident()
    log = _log(u, y)
    um = _minor_loops()
    ym = truth.predict(um, DT)
    errs = {}
    for spec in ("none", "auto"):
        fit = fit_log(log, "rdpi", "forward", creep=spec)
        errs[spec] = fit_metrics(ym, fit.predictor.predict(um, DT))["max_error_pct"]
    assert errs["auto"] <= 0.5 * errs["none"], errs
    assert fit.predictor.creep is not None and (fit.predictor.creep.weights >= 0).all()


@pytest.mark.parametrize("which", ["pi", "mpi", "rdpi"])
def test_stepper_matches_predict_with_creep(which: str) -> None:
    u, y, _ = _ident()
    log = _log(u[:2000], y[:2000])
    fit = fit_log(log, which, "forward", creep=3, n_operators=6, n_deadzones=4)
    model = fit.predictor
    step = stepper(model, DT)
    got = np.array([step(float(v)) for v in log.u])
    # the same arithmetic in another order
    assert_allclose(got, model.predict(log.u, DT), rtol=1e-12, atol=1e-9)


def test_fast_bursts_warn_and_auto_fits_no_creep() -> None:
    t = time_vector(4.0, 1 / DT)
    u = bursts(t, [30.0, 80.0], 100.0, 0.0)
    assert slow_content(u, np.array([0.1]), DT)[0] < 0.2
    choice = choose_creep("auto", u, DT)
    assert choice.time_constants.size == 0
    assert "not identifiable" in choice.warning and "two-tone" in choice.warning
    forced = choose_creep(4, u, DT)
    assert forced.time_constants.size == 4 and forced.warning is not None
    u2, _, _ = _ident()
    assert choose_creep("auto", u2, DT).warning is None


def test_creep_round_trips_through_params() -> None:
    u, y, _ = _ident()
    log = _log(u, y)
    fit = fit_log(log, "pi", "inverse", creep="auto")
    assert "inverse" not in fit.params  # with creep the inverse is not a PI operator
    back = PIModel.from_params(fit.params)
    assert_allclose(back.predict(u, DT), fit.predictor.model.predict(u, DT), rtol=0, atol=1e-12)
    bad = dict(fit.params, creep=dict(fit.params["creep"], weights=[-1.0] * 7))
    with pytest.raises(ValueError, match="creep weights"):
        PIModel.from_params(bad)
    with pytest.raises(ValueError, match="tdnn"):
        fit_log(log, "tdnn", creep="auto")


def test_rdpi_creep_columns_in_chunks_equal_one_shot(monkeypatch) -> None:
    """The creep lags (fixed per fit) go through the blocked factorisation like the rest."""
    from piezoid.hysteresis import rdpi

    u, y, _ = _ident()
    u, y = u[:3000], y[:3000]
    r = equal_thresholds(u, 6)
    fixed = rdpi._fixed(u, y, DT, TRUE_TAUS)
    one, rms1 = rdpi._linear_fit(u, y, DT, r, 1e-4, 3e-4, 1, fixed)
    monkeypatch.setattr(rdpi, "LS_CHUNK", 257)
    many, rms2 = rdpi._linear_fit(u, y, DT, r, 1e-4, 3e-4, 1, fixed)
    # backward-stable triangular updates: equal to rounding
    assert_allclose(many, one, rtol=1e-8, atol=1e-12)
    assert rms2 == pytest.approx(rms1, rel=1e-10)
    # the creep weights sit after d and before c0, and the RMS read off the factor is the
    # RMS of the model (with its creep bank) on the data
    m = rdpi.RDPIModel(
        one[-1], one[0], one[1], one[2:8], 1e-4, 3e-4, r, np.zeros(6), "forward",
        CreepBank(TRUE_TAUS, one[8:10]),
    )  # fmt: skip
    assert (one[8:10] >= 0).all()
    assert rms1 == pytest.approx(np.sqrt(np.mean((m.predict(u, DT) - y) ** 2)), rel=1e-9)


def test_mpi_creep_in_chunks_equals_one_shot(monkeypatch) -> None:
    from piezoid.hysteresis import mpi

    u, y, _ = _ident()
    u, y = u[:3000], y[:3000]
    kw = {"n_operators": 8, "n_deadzones": 4, "creep_time_constants": TRUE_TAUS, "dt": DT}
    one = fit_mpi(u, y, refine=False, **kw)
    monkeypatch.setattr(mpi, "LS_CHUNK", 333)
    many = fit_mpi(u, y, refine=False, **kw)
    p1, p2 = one.model.to_params(), many.model.to_params()
    # same equation-error solution to rounding, creep weights included
    assert_allclose(p2["play"]["creep"]["weights"], p1["play"]["creep"]["weights"], atol=1e-10)
    assert_allclose(p2["play"]["weights"], p1["play"]["weights"], rtol=1e-8, atol=1e-12)
    assert many.equation_error_rms == pytest.approx(one.equation_error_rms, rel=1e-9)
