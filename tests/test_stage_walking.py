"""The walking (type-1) virtual stage: ramps under constant drive, stepper, stage files."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.errors import ParameterError
from piezoid.stage import StageStepper, builtin_stage, load_stage, simulate, stage_from_dict

FS = 10000.0
KV = 1.559e21 / 8.615e17  # Eq. 11's velocity constant [um/s per V]


def test_constant_drive_gives_the_velocity_constant():
    st = builtin_stage("walking")
    u = np.concatenate([np.full(2000, 2.0), np.full(2000, -2.0)])
    res = simulate(st, u, FS)
    y = res.y_true[:, 0]
    # once the transients are gone (slowest decay 363 1/s: 150 ms is 54 time constants)
    # the slope is Kv u exactly
    fwd = np.diff(y[1500:2000]) * FS
    back = np.diff(y[3500:4000]) * FS
    np.testing.assert_allclose(fwd, KV * 2.0, rtol=1e-6, atol=0)
    # backward steps are reverse_gain (0.97) times slower
    np.testing.assert_allclose(back, -KV * 2.0 * 0.97, rtol=1e-6, atol=0)
    assert y[0] == 0.0  # at rest at 0 um


def test_stepper_matches_simulate():
    st = builtin_stage("walking")
    rng = np.random.default_rng(3)
    u = np.clip(np.cumsum(rng.standard_normal(800)) * 0.1, -10, 10)
    ref = simulate(st, u, FS).y_true[:, 0]
    sp = StageStepper(st, FS, u0=5.0)  # u0 does not move a walking stage
    got = np.empty_like(ref)
    for k, uk in enumerate(u):
        got[k] = sp.output()
        sp.advance(float(uk))
    # same ZOH model, state space against transfer-function form: rounding only
    scale = np.max(np.abs(ref))
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * scale)


def test_round_trip_and_builtin():
    st = load_stage("walking")
    assert st.kind == "walking" and (st.v_min, st.v_max) == (-10.0, 10.0)
    d = st.to_dict()
    assert "hysteresis" not in d["actuators"][0]
    assert stage_from_dict(d) == st
    # a stack stage's file format is unchanged (no kind, no reverse_gain)
    sd = load_stage("stack-a").to_dict()
    assert "kind" not in sd and "reverse_gain" not in sd["actuators"][0]


def _walking(**act):
    base = {"name": "WPA", "num": [1e4], "den": [1.0, 300.0, 0.0]}
    return {"kind": "walking", "v_min": -5, "v_max": 5, "actuators": [{**base, **act}]}


@pytest.mark.parametrize(
    ("doc", "match"),
    [
        (_walking(hysteresis={}), "no hysteresis block"),
        (_walking(den=[1.0, 300.0, 1.0]), "needs a pole at s = 0"),
        (_walking(den=[1.0, 0.0, 0.0]), "one integrator, not more"),
        (_walking(den=[1.0, -300.0, 0.0]), "right-half-plane pole at 300"),
        ({**_walking(), "v_min": 0}, "moves both ways"),
        (_walking(reverse_gain=0), "reverse_gain must be positive"),
        ({"kind": "inchworm"}, "kind must be one of"),
        ({"actuators": [{"reverse_gain": 0.9}]}, "walking stages only"),
    ],
)
def test_bad_walking_stage_files(doc, match):
    with pytest.raises(ParameterError, match=match):
        stage_from_dict(doc, source="w.json")
