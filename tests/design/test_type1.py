"""Type-1 (walking-stage) designs on Li et al. 2019's Eq. 11, fitted from its noisy FRF."""

from __future__ import annotations

import numpy as np
import pytest
from walking_cases import EQ11, SENSOR_HZ, TS, V_RANGE, eq11_fitted_doc

from piezoid.design.api import controller_body, design_method
from piezoid.design.fhan import td_profile
from piezoid.design.pid import TYPE1_MIN_GAIN_MARGIN_DB, TYPE1_MIN_PHASE_MARGIN_DEG
from piezoid.design.type1 import (
    check_type1,
    feedforward_residual,
    integrator_count,
    velocity_constant,
    velocity_lag,
    with_exact_integrator,
)
from piezoid.errors import FitError, ParameterError
from piezoid.plant.reduce import gain_limit


@pytest.fixture(scope="module")
def plant():
    return eq11_fitted_doc()


@pytest.fixture(scope="module")
def pid(plant):
    return design_method(plant, "pid", TS, v_range=V_RANGE, sensor_hz=SENSOR_HZ)


def test_eq11_velocity_constant_and_lag():
    # exact identities of the coefficients: Kv = b0 / a1, tau_v = a2/a1 - b1/b0
    assert integrator_count(EQ11[1]) == 1
    np.testing.assert_allclose(velocity_constant(*EQ11), 1.559e21 / 8.615e17, rtol=1e-12, atol=0)
    np.testing.assert_allclose(
        velocity_lag(*EQ11), 5.181e14 / 8.615e17 - 1.144e17 / 1.559e21, rtol=1e-12, atol=0
    )


def test_feedforward_residual_of_two_lags():
    # G = Kv / (s (1 + T1 s)(1 + T2 s)): tau_v = T1 + T2 and the residual c2 = T1 T2 exactly
    t1, t2, kv = 2e-3, 5e-4, 1500.0
    den = np.polymul(np.polymul([t1, 1.0], [t2, 1.0]), [1.0, 0.0])
    np.testing.assert_allclose(velocity_lag([kv], den), t1 + t2, rtol=1e-12, atol=0)
    np.testing.assert_allclose(feedforward_residual([kv], den), t1 * t2, rtol=1e-12, atol=0)


def test_fitted_integrator_is_recognised(plant):
    den = plant["tf"]["den"]
    # the fit puts the integrator near, not at, s = 0; it still counts as one
    assert den[-1] != 0 and integrator_count(den) == 1
    # so the DC-gain reductions are not computed from the tiny pole's huge "DC gain"
    for name in ("third_order", "second_order", "first_order"):
        assert "integrator" in plant["reduced"][name]["error"]
    exact = with_exact_integrator(den)
    assert exact[-1] == 0.0 and exact[:-1] == list(den[:-1])


def test_pid_stable_on_full_plant_with_sensor_filter(plant, pid):
    body = controller_body(pid, plant, TS, "tustin")
    assert body["stable_on_full_plant"] is True
    assert body["loop"] == "filtered" and "H" in body["continuous"]
    f = pid.extra["sampled_loop"]
    assert f["stable"]
    # the design targets, met on the sampled loop that includes the 100 Hz filter
    assert f["gain_margin_db"] >= TYPE1_MIN_GAIN_MARGIN_DB
    assert f["phase_margin_deg"] >= TYPE1_MIN_PHASE_MARGIN_DEG - 1e-6
    # well inside the root-locus gain limit of the fitted plant (about 0.69 for Eq. 11)
    assert pid.gains["kp"] < 0.5 * gain_limit(
        np.array(plant["tf"]["num"]), np.array(plant["tf"]["den"])
    )
    # the feedforward gains come from the plant's velocity constant and lag (1 % fit noise)
    np.testing.assert_allclose(pid.gains["kf"], 1 / velocity_constant(*EQ11), rtol=0.02, atol=0)


def test_sensor_filter_limits_the_gain(plant, pid):
    # without the filter in the margin check the same rule allows a higher gain
    bare = design_method(plant, "pid", TS, v_range=V_RANGE)
    assert bare.loop == "unity"
    assert bare.gains["kp"] > 1.2 * pid.gains["kp"]


def test_rc_stable_on_full_plant_with_sensor_filter(plant):
    d = design_method(plant, "rc", TS, period_s=0.4, v_range=V_RANGE, sensor_hz=SENSOR_HZ)
    assert d.gains["N"] == 4000  # the paper's N for the 2.5 Hz sine
    assert d.extra["rc_stable"] and d.extra["bound_max"] < 1
    body = controller_body(d, plant, TS, "tustin")
    assert body["stable_on_full_plant"] is True
    assert body["simulation"]["bounded"]


def test_fhan_default_is_physical(plant):
    d = design_method(plant, "fhan", TS, v_range=V_RANGE)
    a, v_max = d.gains["a"], d.gains["v_max"]
    # a tenth of the stage's peak acceleration after a 10 V step: the paper's order (4e6),
    # not the 1e18 the second-order reduction of an integrating plant gives
    assert 1e6 < a < 2e7
    np.testing.assert_allclose(v_max, 0.5 * 10 * velocity_constant(*EQ11), rtol=0.02, atol=0)
    given = design_method(plant, "fhan", TS, v_range=V_RANGE, max_accel=4e6, max_velocity=5000)
    assert given.gains["a"] == 4e6 and given.gains["v_max"] == 5000


def test_td_profile_respects_both_limits():
    a, v_max = 4e6, 5000.0
    xs, vs = td_profile(np.full(3000, 300.0), a, TS, v_max=v_max)
    assert np.max(np.abs(vs)) <= v_max * (1 + 1e-12)
    assert np.max(np.abs(np.diff(vs))) / TS <= a * (1 + 1e-9)
    # a trapezoid: 300 um at 5 mm/s takes 60 ms plus the ramps
    arrive = np.flatnonzero(np.abs(xs - 300.0) > 1e-3)[-1] * TS
    assert 0.06 < arrive < 0.06 + 2 * v_max / a + 2e-3


@pytest.mark.parametrize("method", ["pavpf", "pvpf", "smc", "backstepping", "multirate"])
def test_dc_gain_methods_refused_with_reason(plant, method):
    with pytest.raises(FitError, match=r"needs a plant with a finite DC gain.*integrator"):
        design_method(plant, method, TS, v_range=V_RANGE)


def test_integrator_with_rhp_pole_refused():
    num = [1.0e4]
    den = list(np.real(np.poly([0.0, 50.0, -300.0])))  # s (s - 50)(s + 300)
    den[-1] = 0.0
    with pytest.raises(FitError, match="right-half-plane pole at 50"):
        check_type1(num, den)
    doc = {"tf": {"num": num, "den": den}, "reduced": {}}
    with pytest.raises(FitError, match="right-half-plane"):
        design_method(doc, "pid", TS, v_range=V_RANGE)


def test_unipolar_drive_refused(plant):
    with pytest.raises(ParameterError, match="around 0 V"):
        design_method(plant, "pid", TS, v_range=(0.0, 150.0))


def test_sensor_lowpass_on_type0_plant_is_refused():
    doc = {"tf": {"num": [1.0e6], "den": [1.0, 2e3, 1e6]}, "reduced": {}}
    with pytest.raises(ParameterError, match="type-1"):
        design_method(doc, "pid", TS, sensor_hz=100.0)


@pytest.mark.parametrize("method", ["pid", "fhan"])
def test_type1_designs_refuse_a_drive_range_that_does_not_straddle_zero(plant, method):
    # both type-1 designers share one check (a walking drive moves both ways)
    with pytest.raises(ParameterError, match=r"drive range around 0 V.*got 0\.\.150 V"):
        design_method(plant, method, TS, v_range=(0.0, 150.0), max_accel=1e5)
