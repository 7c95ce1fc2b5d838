"""Operator kernels are exact against the plain per-sample loop."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from piezoid.hysteresis.operators import (
    clamp_scan,
    count_runs,
    dead_zone,
    loop_clamp,
    play,
    rate_play,
)

signal = arrays(np.float64, st.integers(1, 300), elements=st.floats(-200, 200, width=64))
thresholds = arrays(np.float64, st.integers(1, 6), elements=st.floats(0, 80))


@settings(max_examples=150, deadline=None)
@given(x=signal, r=thresholds, data=st.data())
def test_play_kernels_equal_loop(x, r, data):
    y0 = data.draw(arrays(np.float64, r.size, elements=st.floats(-100, 100)))
    ref = loop_clamp(x[:, None] - r, x[:, None] + r, y0)
    for method in ("segments", "scan", "auto"):
        out, final = play(x, r, y0, method=method)
        assert np.array_equal(out, ref), method  # only max/min of the same numbers: bit-exact
        assert np.array_equal(final, ref[-1])


@settings(max_examples=60, deadline=None)
@given(x=signal, r=thresholds, cut=st.floats(0, 1))
def test_chunks_continue_from_final_state(x, r, cut):
    k = int(cut * x.size)
    whole, _ = play(x, r)
    first, state = play(x[:k], r)
    second, _ = play(x[k:], r, state)
    assert np.array_equal(np.vstack([first, second]), whole)


@settings(max_examples=80, deadline=None)
@given(x=signal, r=thresholds, c3=st.floats(0, 1e-2), c4=st.floats(0, 1e-2))
def test_rate_play_equals_loop(x, r, c3, c4):
    dt = 2e-4
    rate = np.abs(np.diff(x, prepend=x[0])) / dt
    lo = (x - c3 * rate)[:, None] - r
    hi = (x + c4 * rate)[:, None] + r
    out, _ = rate_play(x, r, c3, c4, dt)
    assert np.array_equal(out, loop_clamp(lo, hi, np.zeros(r.size)))


def test_rate_play_without_rate_terms_is_play():
    x = 75 + 70 * np.sin(np.linspace(0, 20, 3000))
    r = np.linspace(0, 60, 7)
    assert np.array_equal(rate_play(x, r, 0.0, 0.0, 1e-3)[0], play(x, r)[0])


@settings(max_examples=60, deadline=None)
@given(x=signal, r=thresholds)
def test_play_stays_within_threshold_of_input(x, r):
    out, _ = play(x, r)
    # after the first sample every play output lies in [x - r, x + r]
    assert np.all(np.abs(out - x[:, None]) <= r + 1e-9 * (1 + np.abs(x[:, None])))


def test_dead_zone():
    z = np.array([-1.0, 0.0, 0.5, 2.0])
    out = dead_zone(z, np.array([0.0, 1.0]))
    assert out[:, 0].tolist() == z.tolist()  # S_0 is the identity
    assert out[:, 1].tolist() == [0.0, 0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match=">= 0"):
        dead_zone(z, np.array([-1.0]))


def test_count_runs_and_scan_edge_cases():
    assert count_runs(np.array([0.0, 1, 2, 2, 1, 0, 3])) == 3
    assert count_runs(np.array([1.0, 1.0])) == 1
    assert clamp_scan(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(2)).shape == (0, 2)
