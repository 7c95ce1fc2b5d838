"""Walking-stage validation: PTP settling, the 2.5 Hz sine with RC, the paper's gains."""

from __future__ import annotations

import numpy as np
import pytest
from walking_cases import EQ11, SENSOR_HZ, TS, V_RANGE, eq11_fitted_doc, light_controller

from piezoid.design.api import design_method
from piezoid.errors import FitError, ParameterError
from piezoid.stage import builtin_stage
from piezoid.validate.type1 import (
    PAPER_PTP_SETTLING_S,
    controller_from_gains,
    li2019_table,
    parse_gains,
    ptp_metrics,
    run_walking_validation,
)

BAND_UM = 0.025  # the paper's sensor resolution
NOISE_UM = 0.006  # sensor noise seen by the controller (the walking stage's)


def _ctl(plant, method):
    d = design_method(plant, method, TS, period_s=0.4, v_range=V_RANGE, sensor_hz=SENSOR_HZ)
    return light_controller(d, method)


@pytest.fixture(scope="module")
def designs():
    plant = eq11_fitted_doc()
    # the default a, capped for short moves (what validate uses without --max-accel)
    fhan = {**design_method(plant, "fhan", TS, v_range=V_RANGE).gains, "cap": True}
    return plant, _ctl(plant, "pid"), _ctl(plant, "rc"), fhan


def test_300um_ptp_on_true_eq11(designs):
    _, pid, _, fhan = designs
    # designed on the fit, run on the paper's own Eq. 11
    val = run_walking_validation(
        EQ11,
        TS,
        controllers=[pid],
        fhan=fhan,
        moves_um=(1.0, 300.0),
        band_um=BAND_UM,
        noise_rms=NOISE_UM,
        sine_hz=None,
    )
    # a 1 um move with the full default a would overshoot by about c2 a = 0.6 um; the
    # short-move cap keeps it within 1 % as well
    small = val.ptp["pid: feedback + velocity ff"][1.0]
    assert small["overshoot_pct"] <= 1.0 and small["settling_time_s"] <= 0.04
    m = val.ptp["pid: feedback + velocity ff"][300.0]
    assert m["bounded"]
    assert m["settling_time_s"] is not None and m["settling_time_s"] <= 0.15
    assert m["overshoot_pct"] <= 1.0
    assert m["steady_error_um"] < BAND_UM
    # feedback alone (no kf) is the slower configuration
    fb = val.ptp["pid: feedback"][300.0]
    assert fb["settling_time_s"] is None or fb["settling_time_s"] > m["settling_time_s"]


@pytest.mark.parametrize("on_stage", [False, True], ids=["model", "walking-stage"])
def test_sine_with_rc(designs, on_stage):
    plant, _, rc, fhan = designs
    stage = builtin_stage("walking") if on_stage else None
    val = run_walking_validation(
        (plant["tf"]["num"], plant["tf"]["den"]),
        TS,
        controllers=[rc],
        fhan=fhan,
        moves_um=() if on_stage else tuple(PAPER_PTP_SETTLING_S),
        noise_rms=NOISE_UM,
        stage=stage,
    )
    with_rc = val.sine["rc: feedback + velocity ff + RC"]
    ff = val.sine["rc: feedback + velocity ff"]
    # the paper's e_mr with RC on its bench is 1.99 % (last two periods here)
    assert with_rc["e_mr"] <= 1.99
    assert with_rc["rmse"] < ff["rmse"] and with_rc["e_ma"] < ff["e_ma"]
    if on_stage:
        # the stage's 3 % slower backward steps are a periodic disturbance RC learns
        assert with_rc["rmse"] < 0.8 * ff["rmse"]
        return
    # the comparison table of the report (item 5)
    sine, ptp = li2019_table(val)
    assert sine["headers"][1:] == [
        "e_ma [um]",
        "e_rms [um]",
        "e_MA [um]",
        "e_MSD [um]",
        "e_mr [%]",
    ]
    names = [r[0] for r in sine["rows"]]
    assert "rc: feedback + velocity ff + RC" in names and "rc: feedback" in names
    assert ptp["headers"] == ["configuration", "1 um", "10 um", "100 um", "300 um"]
    assert ptp["rows"][-1] == ["Li et al. 2019 (bench)", 0.04, 0.085, 0.1, 0.12]
    times = [
        val.ptp["rc: feedback + velocity ff"][m]["settling_time_s"] for m in PAPER_PTP_SETTLING_S
    ]
    assert all(t is not None and t <= 0.15 for t in times)
    # RC learns periodic references: a single move is not run with it
    assert "rc: feedback + velocity ff + RC" not in val.ptp


def test_paper_gains_are_simulated():
    g = parse_gains("kp=0.046,ki=0.005,kf=4.95e-5,a=4e6,sensor_hz=100")
    assert g == {"kp": 0.046, "ki": 0.005, "kf": 4.95e-5, "a": 4e6, "sensor_hz": 100.0}
    given = controller_from_gains(g, TS, V_RANGE)
    given["label"] = "given gains"
    val = run_walking_validation(
        EQ11,
        TS,
        controllers=[given],
        fhan={"a": g["a"]},
        moves_um=(1.0, 300.0),
        noise_rms=NOISE_UM,
        sine_hz=None,
    )
    one = val.ptp["given gains: feedback + velocity ff"][1.0]
    big = val.ptp["given gains: feedback + velocity ff"][300.0]
    assert one["bounded"] and big["bounded"]
    # the 1 um move settles into 25 nm within the paper's order of time (0.04 s there)
    assert one["settling_time_s"] is not None and one["settling_time_s"] < 0.1
    # the paper reports a 1.3 um overshoot for 300 um; the simulation stays below 3 um
    assert big["overshoot_um"] < 3.0
    # ki = 0.005 V/(um s) is read as a continuous integral gain: it unwinds slowly
    # (time constant kp/ki = 9 s), so the 300 um move does not settle into 25 nm in 0.4 s
    assert big["settling_time_s"] is None and big["steady_error_um"] < 1.0
    assert any("given gains" in row[0] for t in li2019_table(val) for row in t["rows"])


def test_ptp_metrics_exact():
    t = np.arange(10) * 0.01
    y = np.array([0, 5, 9, 10.5, 10.2, 9.99, 10.01, 10.0, 10.0, 10.0])
    m = ptp_metrics(t, 10.0, y, 0.05)
    assert m["settling_time_s"] == pytest.approx(0.05, abs=1e-12)
    assert m["overshoot_um"] == pytest.approx(0.5, abs=1e-12)
    assert m["overshoot_pct"] == pytest.approx(5.0, abs=1e-12)
    assert ptp_metrics(t, 10.0, y + 1, 0.05)["settling_time_s"] is None


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("ki=0.1", "at least kp"),
        ("kp=abc", "kp must be a number"),
        ("kq=1", "NAME=VALUE"),
        ("kp=-1", ">= 0"),
    ],
)
def test_bad_gains(text, match):
    with pytest.raises(ParameterError, match=match):
        parse_gains(text)


def test_type0_plant_refused():
    with pytest.raises(FitError, match="one pole at s = 0"):
        run_walking_validation(([1e6], [1.0, 2e3, 1e6]), TS, controllers=[], fhan={"a": 1e6})
