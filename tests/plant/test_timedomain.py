"""Step time constants and the logarithmic decrement."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DATASETS

from piezoid.data import read_log
from piezoid.plant.timedomain import log_decrement, step_responses


def test_log_decrement_recovers_damping():
    dt = 1e-4
    t = np.arange(4000) * dt
    xi, fn = 0.02, 200.0
    wd = 2 * np.pi * fn * np.sqrt(1 - xi**2)
    x = np.exp(-xi * 2 * np.pi * fn * t) * np.cos(wd * t)
    r = log_decrement(x, dt)
    # peaks are sampled on a 0.1 ms grid: the period to within a sample over ~40 peaks
    assert r["xi"] == pytest.approx(xi, rel=0.02)
    assert r["natural_freq_hz"] == pytest.approx(fn, rel=0.005)


def test_first_order_step_time_constant():
    dt = 1e-4
    t = np.arange(3000) * dt
    u = np.where(t >= 0.05, 10.0, 0.0)
    tau = 3e-3
    y = np.where(t >= 0.05, 10.0 * (1 - np.exp(-(t - 0.05 + dt) / tau)), 0.0)
    (s,) = step_responses(t, u, y)
    assert s.time_constant == pytest.approx(tau, abs=dt)  # one-sample resolution
    assert s.overshoot_pct == pytest.approx(0.0, abs=1e-6)


def test_steps_dataset_per_working_point():
    log = read_log(DATASETS / "stack-a" / "steps.csv")
    steps = step_responses(log.t, log.u, log.y)
    assert len(steps) == 4  # 0 -> 75 -> 37.5 -> 112.5 -> 0 V
    for s in steps:
        # the lightly damped stage rises within a few ms and overshoots
        assert 0 < s.time_constant < 5e-3 and s.overshoot_pct > 10
