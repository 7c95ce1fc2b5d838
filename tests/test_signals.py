"""Excitation signals."""

from __future__ import annotations

import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from piezoid import signals as sg
from piezoid.errors import ParameterError

FLOAT = {"rtol": 0, "atol": 1e-12}  # closed-form signals evaluated in float64


def test_two_tone_is_seed000_formula():
    t = sg.time_vector(4.0, 5000)
    u = sg.two_tone(t, 75.0, 37.5)
    assert_allclose(u, 75 - 37.5 * np.cos(3 * np.pi * t) - 37.5 * np.cos(np.pi * t), **FLOAT)
    assert_allclose([u.min(), u.max()], [0.0, 150.0], rtol=0, atol=1e-6)  # spans [a-2b, a+2b]


def test_excitation_spans_range_and_starts_low():
    for name in ("two-tone", "sine", "triangle", "sawtooth", "minor-loop", "bursts"):
        e = sg.excitation(name, fs_hz=5000, low=10, high=140, duration_s=4, freq_hz=2)
        assert_allclose(e.u[0], 10, rtol=0, atol=1e-9, err_msg=name)
        assert e.u.min() >= 10 - 1e-9 and e.u.max() <= 140 + 1e-9, name
        assert e.u.max() > 139, name


def test_li2019_grid():
    g = sg.grid_li2019()
    assert g.size == 76  # seed 002: "totally 76 frequencies"
    assert g[:4].tolist() == [0.5, 1, 2, 4]
    assert {54, 55, 56, 57, 60, 62, 100, 125, 500, 600, 1000} <= set(g.tolist())
    assert np.all(np.diff(g) > 0)


def test_stepped_sine_whole_periods():
    ss = sg.stepped_sine([10.0, 125.0], 5000, 1.0, 5.0, cycles=4, settle_cycles=2)
    for f in (10.0, 125.0):
        seg = ss.u[ss.frequency_hz == f]
        periods = seg.size * f / 5000
        assert periods == pytest.approx(round(periods), abs=1e-9)
        assert periods >= 6
    assert_allclose(ss.t, np.arange(ss.u.size) / 5000, **FLOAT)


def test_noise_band_and_rms():
    x = sg.bandlimited_noise(20000, 5000, (0, 500), 2.0, 10.0, seed=3)
    assert_allclose(np.sqrt(np.mean((x - 10) ** 2)), 2.0, rtol=1e-12, atol=0)
    spec = np.abs(np.fft.rfft(x - x.mean()))
    f = np.fft.rfftfreq(x.size, 1 / 5000)
    assert spec[f > 500].max() < 1e-9 * spec.max()
    assert np.array_equal(x, sg.bandlimited_noise(20000, 5000, (0, 500), 2.0, 10.0, seed=3))


def test_minor_loop_peaks_decay():
    t = sg.time_vector(4, 1000)
    u = sg.decaying_triangle(t, 1.0, 100.0, 0.0, 0.5)
    peaks = [u[(t >= k) & (t < k + 1)].max() for k in range(4)]
    assert_allclose(peaks, [100, 50, 25, 12.5], rtol=0, atol=1e-9)


def test_steps_and_errors():
    t = sg.time_vector(1.0, 100)
    u = sg.steps(t, [0, 5, 2], 0.25)
    assert u[0] == 0 and u[30] == 5 and u[60] == 2 and u[-1] == 2
    with pytest.raises(ParameterError, match="freq must be positive"):
        sg.sine(t, 0.0, 1.0)
    with pytest.raises(ParameterError, match="unknown signal"):
        sg.excitation("chirp", fs_hz=100, low=0, high=1)
    with pytest.raises(ParameterError, match="high > low"):
        sg.excitation("sine", fs_hz=100, low=1, high=1)


@pytest.mark.parametrize(
    ("name", "kw", "option"),
    [
        ("sine", {"freq_hz": 4999.0}, "--freq 4999"),
        ("sine", {"freq_hz": 1e9}, "--freq 1e+09"),
        ("triangle", {"freq_hz": 2500.0}, "--freq 2500"),  # exactly fs/2: refused too
        ("sawtooth", {"freq_hz": 3000.0}, "--freq 3000"),
        ("minor-loop", {"freq_hz": 2600.0}, "--freq 2600"),
        ("bursts", {"freqs_hz": (2.0, 2500.0)}, "--freqs 2500"),
        ("stepped-sine", {"freqs_hz": (10.0, 4000.0)}, "--freqs 4000"),
    ],
)
def test_frequencies_at_or_above_nyquist_are_refused(name, kw, option):
    # at 5 kHz a 4999 Hz sine is sample for sample a 1 Hz one: a file labelled 4999 Hz would lie
    from piezoid.errors import OptionError

    with pytest.raises(OptionError, match=re.escape(f"{name}: {option} Hz is at or above the Ny")):
        sg.excitation(name, fs_hz=5000.0, low=0.0, high=150.0, **kw)


def test_two_tone_needs_a_rate_above_its_fixed_tones():
    from piezoid.errors import OptionError

    with pytest.raises(OptionError, match=r"fixed tone 1\.5 Hz"):
        sg.excitation("two-tone", fs_hz=2.0, low=0.0, high=1.0, duration_s=4.0)
    # just below Nyquist is accepted
    assert sg.excitation("sine", fs_hz=5000.0, low=0.0, high=1.0, freq_hz=2499.0).u.size == 10000
