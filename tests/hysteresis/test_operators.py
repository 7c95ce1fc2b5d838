"""Operator kernels are exact against the plain per-sample loop."""

from __future__ import annotations

import itertools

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


@pytest.mark.parametrize("noise", [0.0, 0.05, 3.0])
@pytest.mark.parametrize("chunk", [None, 257])
def test_rate_play_segments_and_chunks_equal_loop(monkeypatch, noise, chunk):
    from piezoid.hysteresis import operators

    if chunk is not None:  # force the chunked path on a short log
        monkeypatch.setattr(operators, "CHUNK", chunk)
    n, dt = 3000, 2e-4
    t = np.arange(n) * dt
    x = 75 + 60 * np.sin(2 * np.pi * 7 * t) * np.exp(-t)
    x = x + noise * np.random.default_rng(5).standard_normal(n)
    r = np.linspace(0, 50, 7)
    c3, c4 = 2e-4, 5e-4
    rate = np.abs(np.diff(x, prepend=x[0])) / dt
    lo = (x - c3 * rate)[:, None] - r
    hi = (x + c4 * rate)[:, None] + r
    y0 = np.linspace(-5, 5, r.size)
    ref = loop_clamp(lo, hi, y0)
    out, last = rate_play(x, r, c3, c4, dt, y0)
    # both kernels take maxima and minima of the same numbers: equal bit for bit
    assert np.array_equal(out, ref)
    assert np.array_equal(last, ref[-1])


def test_rate_kernel_uses_segments_on_smooth_input():
    from piezoid.hysteresis.operators import _monotone_segments

    n, dt = 20000, 2e-4
    x = 75 + 60 * np.sin(2 * np.pi * 5 * np.arange(n) * dt)
    rate = np.abs(np.diff(x, prepend=x[0])) / dt
    segs = _monotone_segments(x - 1e-4 * rate, x + 1e-4 * rate, n // 16)
    # a 5 Hz sine over 4 s has 40 reversals: a few runs per half period, far below n/16
    assert segs is not None and len(segs) < 200
    assert segs[0][0] == 0 and segs[-1][1] == n
    assert all(a[1] == b[0] for a, b in itertools.pairwise(segs))


def test_play_scan_in_chunks_equals_loop(monkeypatch):
    from piezoid.hysteresis import operators

    monkeypatch.setattr(operators, "CHUNK", 100)
    x = 50 + 40 * np.random.default_rng(2).standard_normal(1234)
    r = np.array([0.0, 3.0, 20.0])
    ref = loop_clamp(x[:, None] - r, x[:, None] + r, np.ones(3))
    assert np.array_equal(play(x, r, np.ones(3), method="scan")[0], ref)


@pytest.mark.parametrize("block", [1, 7, 32])
@pytest.mark.parametrize("chunk", [1000, 1 << 14])
def test_blocked_scan_equals_loop_on_noisy_input(monkeypatch, block, chunk):
    # many blocks (the log-depth chaining of block compositions), a padded last block and
    # chunk ends inside blocks: all of them must still give the loop's numbers exactly
    from piezoid.hysteresis import operators

    monkeypatch.setattr(operators, "SCAN_BLOCK", block)
    monkeypatch.setattr(operators, "CHUNK", chunk)
    rng = np.random.default_rng(11)
    n = 4321
    x = 75 + 70 * np.sin(np.linspace(0, 30, n)) + 0.5 * rng.standard_normal(n)
    r = np.array([0.0, 0.2, 5.0, 33.0, 69.0])
    y0 = np.array([3.0, -1.0, 80.0, 0.0, 10.0])
    ref = loop_clamp(x[:, None] - r, x[:, None] + r, y0)
    for method in ("scan", "auto"):
        out, last = play(x, r, y0, method=method)
        assert np.array_equal(out, ref), method
        assert np.array_equal(last, ref[-1])
    lo = x[:, None] - r - rng.uniform(0, 2, (n, r.size))
    hi = x[:, None] + r + rng.uniform(0, 2, (n, r.size))
    assert np.array_equal(clamp_scan(lo, hi, y0), loop_clamp(lo, hi, y0))
    rate = np.abs(np.diff(x, prepend=x[0])) / 2e-4
    rlo = (x - 1e-4 * rate)[:, None] - r
    rhi = (x + 3e-4 * rate)[:, None] + r
    assert np.array_equal(rate_play(x, r, 1e-4, 3e-4, 2e-4, y0)[0], loop_clamp(rlo, rhi, y0))
