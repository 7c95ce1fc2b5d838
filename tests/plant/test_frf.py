"""Frequency-response estimators and the FRF CSV format."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import cont2discrete, lfilter

from piezoid.data import Log
from piezoid.errors import DataError
from piezoid.plant.frf import frf_correlation, frf_h1, frf_lockin
from piezoid.plant.frfio import read_frf, write_frf
from piezoid.signals import bandlimited_noise, stepped_sine

FS = 5000.0
NUM, DEN = [2.0e6], [1.0, 400.0, 1.0e6]  # a resonance at 159 Hz


def _discrete():
    b, a, _ = cont2discrete((NUM, DEN), 1 / FS, method="zoh")
    return np.squeeze(b), a


def _truth(freq_hz):
    b, a = _discrete()
    z = np.exp(2j * np.pi * freq_hz / FS)
    return np.polyval(b, z) / np.polyval(a, z)  # the sampled system's own response


def _log(t, u, y, freq=None):
    return Log(t, u, y, 1 / FS, {}, {}, ("",), "synthetic.csv", "", freq)


def _stepped(freqs):
    ss = stepped_sine(freqs, FS, 1.0, 0.0, cycles=20, settle_cycles=20, min_segment_s=0.2)
    b, a = _discrete()
    return _log(ss.t, ss.u, lfilter(b, a, ss.u), ss.frequency_hz)


def test_lockin_matches_the_sampled_system():
    freqs = [10.0, 50.0, 150.0, 160.0, 400.0]
    frf = frf_lockin(_stepped(freqs), settle_cycles=20)
    # the sine fit is exact for a steady sine; what is left is the previous segment's
    # transient after 20 settling periods: e^(-200/s * 20/f), 2e-6 relative at 400 Hz
    np.testing.assert_allclose(frf.h, _truth(np.array(freqs)), rtol=1e-5, atol=0)
    assert frf.phase_deg[-1] < -90  # unwrapped: the phase goes beyond -90 above resonance


def test_correlation_magnitude_and_note():
    freqs = [10.0, 160.0, 400.0]
    log = _stepped(freqs)
    corr, lock = frf_correlation(log, settle_cycles=20), frf_lockin(log, settle_cycles=20)
    np.testing.assert_allclose(np.abs(corr.h), np.abs(lock.h), rtol=1e-3, atol=0)
    np.testing.assert_allclose(np.angle(corr.h), np.angle(lock.h), rtol=0, atol=1e-2)
    assert any("|phase| <= 180" in n for n in corr.notes)


def test_h1_on_noise():
    n = 60000
    u = bandlimited_noise(n, FS, (0, 1000), 1.0, 0.0, seed=5)
    b, a = _discrete()
    y = lfilter(b, a, u)
    frf = frf_h1(_log(np.arange(n) / FS, u, y))
    sel = (frf.freq_hz > 20) & (frf.freq_hz < 800)
    # Welch with a Hann window: leakage bias of a few percent at most away from the peak
    np.testing.assert_allclose(np.abs(frf.h[sel]), np.abs(_truth(frf.freq_hz[sel])), rtol=0.05)
    assert frf.coherence[sel].min() > 0.95
    assert frf.freq_hz.max() <= 1001  # the unexcited band is dropped


def test_errors():
    t = np.arange(1000) / FS
    u = np.sin(2 * np.pi * 10 * t)
    with pytest.raises(DataError, match="needs a frequency_hz column"):
        frf_lockin(_log(t, u, u))
    with pytest.raises(DataError, match=r"segment at 10 Hz .* holds 2 periods"):
        frf_lockin(_log(t, u, u, np.full(1000, 10.0)))


def test_csv_round_trip(tmp_path):
    frf = frf_lockin(_stepped([10.0, 50.0, 160.0]), settle_cycles=20)
    p = tmp_path / "frf.csv"
    write_frf(p, frf)
    back = read_frf(p)
    np.testing.assert_allclose(back.h, frf.h, rtol=1e-11, atol=0)
    header = next(ln for ln in p.read_text().splitlines() if not ln.startswith("#"))
    assert header == "freq_hz,re,im,mag_db,phase_deg"


def test_band_and_full_range_from_one_stepped_sine_estimate():
    from piezoid.plant.identify import frf_and_full_range

    log = _stepped([10.0, 50.0, 150.0, 400.0])
    frf, full = frf_and_full_range(log, "stepped-sine", settle_cycles=20, band_hz=(40.0, 200.0))
    # the band is a selection of the full-range estimate: the same numbers, exactly
    np.testing.assert_array_equal(frf.freq_hz, [50.0, 150.0])
    keep = (full.freq_hz >= 40.0) & (full.freq_hz <= 200.0)
    np.testing.assert_array_equal(frf.h, full.h[keep])
    only, none = frf_and_full_range(log, "stepped-sine", settle_cycles=20)
    assert none is None and only.freq_hz.size == 4
