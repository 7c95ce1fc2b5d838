"""Modified PI: dead-zone inverse and the model's analytic inverse."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numpy.testing import assert_allclose

from piezoid.errors import ParameterError
from piezoid.hysteresis.mpi import MPIModel, dead_zone_inverse, fit_mpi
from piezoid.hysteresis.operators import dead_zone
from piezoid.hysteresis.pi import PIModel, equal_thresholds
from piezoid.signals import time_vector, two_tone

EXACT = {"rtol": 0, "atol": 1e-9}  # piecewise-linear maps composed: rounding only


@settings(max_examples=80, deadline=None)
@given(
    ws=arrays(np.float64, 5, elements=st.floats(0.05, 2)),
    z=arrays(np.float64, st.integers(1, 100), elements=st.floats(-20, 200)),
)
def test_dead_zone_inverse_exact(ws, z):
    d = np.arange(5) * 30.0
    wi, di = dead_zone_inverse(ws, d)
    forward = dead_zone(z, d) @ ws
    assert_allclose(dead_zone(forward, di) @ wi, z, **EXACT)


def test_dead_zone_inverse_refuses_negative_partial_sum():
    with pytest.raises(ParameterError, match=r"ws0 \+ ... \+ ws1"):
        dead_zone_inverse(np.array([1.0, -2.0]), np.array([0.0, 1.0]))


def _model():
    t = time_vector(2.0, 2000)
    x = two_tone(t, 75.0, 37.5)
    r = equal_thresholds(x, 6)
    h = PIModel(r, np.array([0.3, 0.1, 0.05, 0.05, 0.02, 0.01]), np.zeros(6), output_offset=0.5)
    return x, MPIModel(h, np.arange(4) * 15.0, np.array([1.0, 1.3, 0.8, 1.6]), -2.0)


def test_mpi_inverse_is_exact():
    x, m = _model()
    z = m.predict(x)
    assert_allclose(m.inverse_predict(z), x, **EXACT)


def test_params_round_trip():
    x, m = _model()
    m2 = MPIModel.from_params(m.to_params())
    assert_allclose(m2.predict(x), m.predict(x), rtol=0, atol=1e-12)


def test_fit_recovers_own_class_closely():
    x, m = _model()
    z = m.predict(x)
    fit = fit_mpi(x, z, n_operators=12, n_deadzones=8)
    span = np.ptp(z)
    # other threshold grids than the truth's (12 plays, 8 dead zones vs 6 and 4): close, not
    # exact; 0.5 % of the span is five times below what PI reaches on asymmetric loops
    assert fit.output_error_rms < 5e-3 * span


def _two_tone_log(which: str):
    """(u, y, dt) of a 4 s slow two-tone log: stack-a's sample file, or stage_r560 simulated."""
    from conftest import DATASETS, TEST_DATA

    from piezoid.data import read_log
    from piezoid.signals import excitation
    from piezoid.stage import load_stage, simulate

    if which == "stack-a":
        log = read_log(DATASETS / "stack-a" / "ident_two_tone.csv")
        return log.u, log.y, log.dt
    stage = load_stage(TEST_DATA / f"{which}.json")
    fs = 5000.0
    drive = excitation("two-tone", fs_hz=fs, low=stage.v_min, high=stage.v_max, duration_s=4.0)
    run = simulate(stage, drive.u, fs)
    return run.u[:, 0], run.y[:, 0], 1.0 / fs


@pytest.mark.parametrize("which", ["stack-a", "stage_r560"])
def test_refinement_with_creep_converges_within_its_cap(which, monkeypatch):
    # nearly collinear creep lags leaning on their zero bound made the old LM clip its
    # steps, reject them and crawl: 20 iterations (the cap) still gaining ~0.1 % each, and
    # 40 to converge. Now it converges in about 8, with creep and without.
    import piezoid.hysteresis.mpi as mpi_mod
    from piezoid.hysteresis.creep import choose_creep

    u, y, dt = _two_tone_log(which)
    taus = choose_creep("auto", u, dt).time_constants
    assert taus.size >= 3
    calls = []
    real = mpi_mod.bounded_lm

    def counted(fun, jac, x0, lb, ub, *, normal, **kw):
        def normal_counted(x, r):
            calls.append(1)
            return normal(x, r)

        return real(fun, jac, x0, lb, ub, normal=normal_counted, **kw)

    monkeypatch.setattr(mpi_mod, "bounded_lm", counted)
    fits = {}
    for cap in (20, 80):
        calls.clear()
        fits[cap] = fit_mpi(u, y, creep_time_constants=taus, dt=dt, max_iter=cap)
        assert fits[cap].refined
        assert len(calls) <= 12, (cap, len(calls))
    # the same optimum under either cap: the stopping rule (cost gain < 1e-6 relative)
    # leaves well under 1e-6 of the RMS; the old LM differed here by 2e-4 to 5e-3
    assert fits[20].output_error_rms == pytest.approx(fits[80].output_error_rms, rel=1e-7)
    np.testing.assert_allclose(
        fits[20].model.predict(u, dt), fits[80].model.predict(u, dt), rtol=0, atol=1e-9
    )


def test_fit_log_predicts_the_training_output_once(monkeypatch):
    """The fit's own forward pass serves the training metrics (it was computed twice)."""
    from piezoid.data import Log
    from piezoid.hysteresis.fitting import fit_log

    x, m = _model()
    z = m.predict(x)
    log = Log.from_arrays(x, z, dt=2e-4)
    calls = []
    real = MPIModel.__call__

    def counted(self, xx, dt=None):
        calls.append(xx.size)
        return real(self, xx, dt)

    monkeypatch.setattr(MPIModel, "__call__", counted)
    done = fit_log(log, "mpi", "forward", n_operators=8, n_deadzones=4)
    assert calls == [x.size]
    # the metrics are those of the fitted model on the training data (same bits)
    monkeypatch.setattr(MPIModel, "__call__", real)
    rmse = float(np.sqrt(np.mean((done.predictor.predict(x, 2e-4) - z) ** 2)))
    assert done.train["rmse"] == pytest.approx(rmse, rel=1e-12, abs=1e-15)
