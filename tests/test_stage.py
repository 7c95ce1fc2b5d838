"""The virtual stage."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from piezoid import signals as sg
from piezoid.errors import ParameterError
from piezoid.stage import builtin_stage, load_stage, simulate, stage_from_dict

FS = 5000.0


def _loop_width(u, y, level):
    """Vertical loop width [µm] at a voltage level over one steady period."""
    near = np.abs(u - level) < 1.0
    up = near & (np.gradient(u) > 0)
    down = near & (np.gradient(u) < 0)
    return y[down].mean() - y[up].mean()


def _sine_run(stage, f, *, seed=0):
    t = sg.time_vector(3.0 / f + 0.5, FS)
    u = sg.sine(t, f, 70.0, 75.0, -np.pi / 2)
    r = simulate(stage, u, FS, seed=seed)
    last = t >= t[-1] - 1.0 / f
    return r.u[last, 0], r.y_true[last, 0]


def test_hysteresis_loop_widens_with_rate():
    st = builtin_stage("stack-a")
    w1 = _loop_width(*_sine_run(st, 1.0), 75.0)
    w20 = _loop_width(*_sine_run(st, 20.0), 75.0)
    assert w1 > 3.0  # a clear quasi-static loop
    assert w20 > 1.2 * w1  # seed 000 Fig. 3a: the loop widens as the frequency rises


def test_loop_is_asymmetric():
    u, y = _sine_run(builtin_stage("stack-a"), 1.0)
    assert _loop_width(u, y, 30.0) != pytest.approx(_loop_width(u, y, 120.0), rel=0.05)


def test_step_rings_at_g11_resonance_and_creeps():
    st = builtin_stage("stack-a")
    t = sg.time_vector(3.0, FS)
    u = sg.steps(t, [0.0, 60.0], 0.1)
    r = simulate(st, u, FS)
    y = r.y_true[:, 0]
    seg = y[(t > 0.1) & (t < 0.2)] - y[(t > 0.1) & (t < 0.2)].mean()
    spec = np.abs(np.fft.rfft(seg * np.hanning(seg.size), 8 * seg.size))
    f_ring = np.fft.rfftfreq(8 * seg.size, 1 / FS)[np.argmax(spec)]
    # G11's lightly damped pair: |p| = 1292 rad/s, damped frequency about 205 Hz
    poles = np.roots([1, 1371, 1.722e6, 2.225e9])
    f_d = np.abs(poles.imag).max() / (2 * np.pi)
    assert f_ring == pytest.approx(f_d, rel=0.05)  # resolution of a 0.1 s window
    # creep: still rising between 0.5 s and 3 s after the step
    assert y[t > 2.9].mean() - y[(t > 0.5) & (t < 0.6)].mean() > 0.2


def test_amplifier_clipping_and_quantisation():
    st = builtin_stage("stack-a")
    t = sg.time_vector(0.2, FS)
    r = simulate(st, sg.sine(t, 10, 100, 75), FS)
    assert r.u.max() == 150 and r.u.min() == 0
    assert r.n_clipped[0] == int(np.count_nonzero(np.abs(sg.sine(t, 10, 100, 75) - 75) > 75))
    q = r.y[:, 0] / 0.007
    assert_allclose(q, np.round(q), rtol=0, atol=1e-6)  # multiples of 7 nm


def test_deterministic_and_seeded():
    st = builtin_stage("ttp")
    u = sg.two_tone(sg.time_vector(0.5, FS), 75, 37.5)
    a, b = simulate(st, u, FS, seed=4), simulate(st, u, FS, seed=4)
    assert np.array_equal(a.y, b.y)
    c = simulate(st, u, FS, seed=5)
    assert not np.array_equal(a.y, c.y)
    assert np.array_equal(a.y_true, c.y_true)
    assert a.y.shape == (u.size, 3) and a.channels == ("PEA1", "PEA2", "PEA3")


def test_stage_files(tmp_path):
    d = builtin_stage("ttp").to_dict()
    p = tmp_path / "s.json"
    p.write_text(json.dumps(d))
    assert load_stage(p) == builtin_stage("ttp")
    with pytest.raises(ParameterError, match="unknown key 'alpa'"):
        stage_from_dict({"actuators": [{"hysteresis": {"alpa": 1}}]})
    with pytest.raises(ParameterError, match="poles with Re >= 0"):
        stage_from_dict({"actuators": [{"num": [1.0], "den": [1.0, -1.0]}]})
    with pytest.raises(ParameterError, match=r"unknown built-in stage|no such stage file"):
        load_stage("stack-z")


@pytest.mark.parametrize("u0", [0.0, 40.0, 120.0])
def test_a_constant_drive_leaves_the_stage_at_rest(u0):
    """The creep lags start at rest under the first voltage: no drift under a constant drive.

    (They used to start at exp(-dt/tau) times the rest value, a creep transient of up to
    2 % of the creep gain at t = 0 for a 10 ms lag.)
    """
    d = json.loads((Path(__file__).parent / "data" / "stage_r400.json").read_text())
    d["actuators"][0]["creep"] = {"gains": [0.03, 0.02], "taus_s": [0.01, 1.0]}
    st = stage_from_dict({**d, "noise_rms_um": 0.0})
    res = simulate(st, np.full(4000, u0), 5000.0)
    # noise-free and at rest: every sample equals the first to float rounding
    assert_allclose(res.y_true[:, 0], res.y_true[0, 0], rtol=1e-12, atol=1e-12)
