"""Validation references start once the stage has settled at their first value."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import piezoid as pz
from piezoid.stage import builtin_stage
from piezoid.validate.approach import after_approach, with_approach
from piezoid.validate.loop import simulate_loop
from piezoid.validate.report import references, step_metrics, step_shaping_accel

DATA = Path(__file__).resolve().parents[2] / "datasets" / "stack-a"
TS = 2e-4


def test_approach_is_smooth_and_keeps_the_reference():
    r = np.linspace(10.0, 20.0, 500)
    run, n = with_approach(r, TS)
    np.testing.assert_array_equal(run[n:], r)  # the reference itself, untouched
    assert run[0] == 0.0 and run[n - 1] == r[0]
    # the raised cosine moves at most pi/2 x its mean speed per sample: no jump
    mean_step = r[0] / round(0.1 / TS)
    assert np.max(np.abs(np.diff(run[: n + 1]))) <= np.pi / 2 * mean_step * (1 + 1e-9)


@pytest.fixture(scope="module")
def setup():
    ident = pz.read_log(DATA / "ident_two_tone.csv")
    inverse = pz.fit_hysteresis(ident, model="pi").inverse()
    plant = pz.fit_plant(pz.read_log(DATA / "stepped_sine.csv"), nb=2, na=3)
    pid = pz.design_controller(plant, method="pid")
    tf = (plant.num, plant.den)
    dc = plant.num[-1] / plant.den[-1]
    low, high = 0.10 * dc * 150.0, 0.45 * dc * 150.0
    r = references(TS, low, high, step_accel=step_shaping_accel(tf, 0.4 * (high - low)))["step"]
    return tf, inverse._predictor(), pid.doc, r


def _step(tf, r, ff, ctl, approach):
    stage = builtin_stage("stack-a")
    if approach:
        run, n = with_approach(r, TS)
        res = after_approach(
            simulate_loop(run, TS, tf, feedforward=ff, controller=ctl, stage=stage), n
        )
    else:
        res = simulate_loop(r, TS, tf, feedforward=ff, controller=ctl, stage=stage)
    m = step_metrics(res.t, r, res.y, 0.05)
    return m["overshoot_pct"], float(np.sqrt(np.mean((res.y - r) ** 2)))


def test_feedforward_does_not_ring_on_a_shaped_step(setup):
    tf, ff, pid, r = setup
    # from rest, the jump to the step's start rings through the shaped move (~16-25 %)
    from_rest = _step(tf, r, ff, None, approach=False)[0]
    assert from_rest > 10
    ff_os, _ = _step(tf, r, ff, None, approach=True)
    both_os, both_rmse = _step(tf, r, ff, pid, approach=True)
    _, pid_rmse = _step(tf, r, None, pid, approach=True)
    # open loop, what is left is the inverse's static error at the new level (~0.6 um),
    # not ringing
    assert ff_os < 0.5 * from_rest
    # the criterion: feedback + feedforward overshoots a shaped step <= 5 % ...
    assert both_os <= 5
    # ... and the feedforward helps the feedback: <= 1.02 x pid's RMSE + the 15 nm noise
    assert both_rmse <= 1.02 * pid_rmse + 0.015
