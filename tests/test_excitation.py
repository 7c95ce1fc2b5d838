"""Bench limits, ramps and plans of piezoid.excitation."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from piezoid.errors import ParameterError
from piezoid.excitation import (
    BenchLimits,
    SignalSpec,
    apply_limits,
    dense_grid,
    identification_plan,
    max_slew,
)
from piezoid.signals import EXCITATIONS

FS = 2000.0
# an amplifier that is not 0-150 V, so nothing depends on the sample stage's numbers
AMP = BenchLimits(v_min=-20.0, v_max=120.0)
SLEW_RTOL = 1e-9  # the limiter keeps a relative margin of 1e-9 below the limit
EXACT = {"rtol": 0, "atol": 1e-12}  # values copied or computed in closed form, in V


def _spec(name: str, **kw) -> SignalSpec:
    base = {
        "fs_hz": FS,
        "low": AMP.v_min,
        "high": AMP.v_max,
        "duration_s": 1.0,
        "freq_hz": 20.0,
        "freqs_hz": (
            (5.0, 40.0, 150.0, 400.0) if name == "stepped-sine" else (4.0, 12.0, 40.0, 100.0)
        ),
        "band_hz": (0.0, 300.0),
    }
    if name == "noise":  # keep the Gaussian tails inside the amplifier range
        base["low"], base["high"] = 20.0, 80.0
    base.update(kw)
    return SignalSpec(name, **base)


@pytest.mark.parametrize("name", EXCITATIONS)
def test_slew_limit_refused_or_met_for_every_signal(name):
    spec = _spec(name)
    natural = max_slew(spec.generate().u, FS)
    smax = 0.3 * natural
    lim = BenchLimits(AMP.v_min, AMP.v_max, max_slew_v_per_s=smax)
    rest = float(spec.generate().u[0])  # no jump from rest: the signal's own slew is tested
    with pytest.raises(ParameterError, match="exceeds --max-slew"):
        apply_limits(spec, lim, rest_v=rest)
    d = apply_limits(spec, lim, limit=True, rest_v=rest)
    assert max_slew(d.u, FS) <= smax * (1 + SLEW_RTOL)
    assert d.u.min() >= AMP.v_min and d.u.max() <= AMP.v_max
    msg = " ".join(d.adjustments)  # says by how much
    assert "%" in msg if name != "steps" else "the largest step takes" in msg
    n = spec.generate().u.size
    body = d.u[d.u.size - n :]  # a signal scaled about its centre gains a start ramp from rest
    if name not in ("steps", "bursts", "stepped-sine"):  # one scale factor for the whole signal
        ratio = np.ptp(body) / np.ptp(spec.generate().u)
        assert f"scaled to {100 * ratio:.3g} %" in msg
    if name in ("sine", "triangle", "sawtooth", "two-tone", "noise", "stepped-sine"):
        # scaled about the middle of the requested range, not about its low end
        mid = 0.5 * (spec.low + spec.high)
        # noise and stepped sines: their mean (noise is not symmetric in its extremes)
        centre = body.mean() if name in ("noise", "stepped-sine") else np.ptp(body) / 2 + body.min()
        assert abs(centre - mid) <= 0.02 * (spec.high - spec.low)
    else:
        assert body.min() == pytest.approx(spec.low, rel=0, abs=1e-9)  # bursts, loops: low end
    # limiting never changes the signal's length (only a ramp from rest is added)
    assert d.u.size == n or "start ramp lengthened" in msg


@pytest.mark.parametrize("name", EXCITATIONS)
def test_unlimited_drive_is_the_signal_itself(name):
    spec = _spec(name)
    d = apply_limits(spec, AMP)
    assert np.array_equal(d.u, spec.generate().u)
    assert d.adjustments == ()


@pytest.mark.parametrize("name", EXCITATIONS)
def test_ramps_start_and_end_at_rest_within_slew(name):
    rest, ramp = 5.0, 0.05
    spec = _spec(name)
    smax = 2.0 * max_slew(spec.generate().u, FS)  # above the signal's own slew
    lim = BenchLimits(AMP.v_min, AMP.v_max, max_slew_v_per_s=smax)
    d = apply_limits(spec, lim, limit=True, rest_v=rest, ramp_s=ramp)
    m = round(ramp * FS)
    n = spec.generate().u.size
    assert_allclose([d.u[0], d.u[-1]], [rest, rest], **EXACT)
    assert d.u.size >= n + 2 * m
    assert max_slew(d.u, FS) <= smax * (1 + SLEW_RTOL)
    if d.u.size == n + 2 * m:  # no ramp had to be lengthened: the signal sits in the middle
        assert np.array_equal(d.u[m : m + n], spec.generate().u)
    if d.frequency_hz is not None:
        assert (d.frequency_hz[:m] == 0).all() and (d.frequency_hz[-m:] == 0).all()


def test_raised_cosine_ramp_shape_and_lengthening():
    spec = _spec("sine", freq_hz=5.0, duration_s=0.4)  # starts at low = -20 V
    d = apply_limits(spec, AMP, rest_v=40.0, ramp_s=0.1)
    m = round(0.1 * FS)
    k = np.arange(m)
    assert_allclose(d.u[:m], 40.0 - 60.0 * 0.5 * (1 - np.cos(np.pi * k / m)), **EXACT)
    # a ramp too steep for the slew limit: refused, or lengthened with --limit
    lim = BenchLimits(AMP.v_min, AMP.v_max, max_slew_v_per_s=200.0)
    with pytest.raises(ParameterError, match="ramp over 60 V exceeds --max-slew"):
        apply_limits(replace_freq(spec, 0.1), lim, rest_v=40.0, ramp_s=0.1)
    d2 = apply_limits(replace_freq(spec, 0.1), lim, limit=True, rest_v=40.0, ramp_s=0.1)
    assert max_slew(d2.u, FS) <= 200.0 * (1 + SLEW_RTOL)
    assert any("ramp lengthened" in a for a in d2.adjustments)


def replace_freq(spec: SignalSpec, f: float) -> SignalSpec:
    from dataclasses import replace

    return replace(spec, freq_hz=f, duration_s=10.0)


def test_jump_from_rest_counts_under_a_slew_limit():
    spec = _spec("stepped-sine", low=40.0, high=60.0)  # starts at 50 V, rest is -20 V
    lim = BenchLimits(AMP.v_min, AMP.v_max, max_slew_v_per_s=1e5)
    with pytest.raises(ParameterError, match="a jump of 70 V from the rest voltage"):
        apply_limits(spec, lim)
    d = apply_limits(spec, lim, limit=True)
    assert d.u[0] == AMP.v_min and max_slew(d.u, FS) <= 1e5 * (1 + SLEW_RTOL)


def test_stepped_sine_keeps_low_frequencies_at_full_amplitude():
    spec = _spec("stepped-sine", low=40.0, high=60.0)
    smax = 2 * np.pi * 40.0 * 10.0  # exactly what a 10 V sine at 40 Hz needs
    lim = BenchLimits(AMP.v_min, AMP.v_max, max_slew_v_per_s=smax)
    d = apply_limits(spec, lim, limit=True, rest_v=50.0)
    f = d.frequency_hz
    raw = spec.generate().u
    for fr in (5.0, 40.0):  # below the limit: untouched, full amplitude
        assert np.array_equal(d.u[f == fr], raw[f == fr])
    for fr in (150.0, 400.0):  # above it: scaled down until the segment's slew is the limit
        seg = d.u[f == fr]
        assert np.ptp(seg) < np.ptp(raw[f == fr])
        assert np.abs(np.diff(seg)).max() * FS == pytest.approx(smax, rel=1e-6)


@pytest.mark.parametrize("name", [n for n in EXCITATIONS if n != "steps"])
def test_max_freq_refused_or_limited(name):
    spec = _spec(name)
    fmax = 0.5 * max(spec.frequencies()) if spec.frequencies() else None
    lim = BenchLimits(AMP.v_min, AMP.v_max, max_freq_hz=fmax)
    with pytest.raises(ParameterError, match="--max-freq"):
        apply_limits(spec, lim)
    if name == "two-tone":  # fixed frequencies: cannot be limited
        with pytest.raises(ParameterError, match="fixed"):
            apply_limits(spec, lim, limit=True)
        return
    d = apply_limits(spec, lim, limit=True)
    assert d.adjustments
    if name == "noise":
        spec_u = np.abs(np.fft.rfft(d.u - d.u.mean()))
        fr = np.fft.rfftfreq(d.u.size, 1 / FS)
        assert spec_u[fr > fmax * 1.001].max() < 1e-9 * spec_u.max()
    if name == "stepped-sine":
        assert set(np.unique(d.frequency_hz)) <= {5.0, 40.0, 150.0}


def test_range_refused_narrowed_or_clipped():
    with pytest.raises(ParameterError, match="outside the amplifier range -20 to 120 V"):
        apply_limits(_spec("sine", low=-50.0), AMP)
    d = apply_limits(_spec("sine", low=-50.0), AMP, limit=True)
    assert_allclose([d.u.min(), d.u.max()], [-20.0, 120.0], rtol=0, atol=1e-9)
    assert "narrowed" in d.adjustments[0]
    # full-range noise has Gaussian tails beyond the range: refused, or clipped
    noise = _spec("noise", low=-20.0, high=120.0, duration_s=4.0)
    with pytest.raises(ParameterError, match="samples leave the amplifier range"):
        apply_limits(noise, AMP)
    d = apply_limits(noise, AMP, limit=True)
    assert d.u.min() >= -20.0 and d.u.max() <= 120.0 and "clipped" in d.adjustments[0]
    with pytest.raises(ParameterError, match="level 130 V is outside"):
        apply_limits(_spec("steps", levels=(0.0, 130.0)), AMP)


def test_bad_limits_and_rest():
    with pytest.raises(ParameterError, match="--vmax must exceed --vmin"):
        BenchLimits(10.0, 5.0)
    with pytest.raises(ParameterError, match="--max-slew must be positive"):
        BenchLimits(max_slew_v_per_s=0.0)
    with pytest.raises(ParameterError, match="--rest 200 V is outside"):
        apply_limits(_spec("sine"), AMP, rest_v=200.0)


def test_dense_grid_around_resonance():
    f0, f1, step = dense_grid(207.4, 5000.0)
    assert (f0, f1, step) == (164.0, 250.0, 2.0)  # about ±20 %, a step of about 1 %
    f0, f1, step = dense_grid(1830.0, 5000.0)
    assert step == 20.0 and f1 == 2000.0  # capped at 0.4 fs


def test_plan_matches_the_sample_dataset_signals():
    """At 0-150 V and 5 kHz the plan's signals are those of datasets/stack-a."""
    items = {it.stem: it for it in identification_plan(5000.0, BenchLimits())}
    assert {"ident_two_tone", "ident_multirate", "stepped_sine", "noise", "steps"} <= set(items)
    ss = items["stepped_sine"].spec
    assert (ss.low, ss.high, len(ss.freqs_hz)) == (60.0, 90.0, 40)
    nz = items["noise"].spec
    assert (nz.low, nz.high, nz.seed, nz.duration_s) == (45.0, 105.0, 1, 4.0)
    assert {it.role for it in items.values()} == {
        "identification",
        "identification-quasi-static",
        "plant",
        "plant-broadband",
        "validation",
    }
