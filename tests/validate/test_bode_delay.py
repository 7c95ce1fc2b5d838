"""The Bode plot draws a fitted dead time with the model (fit-plant --plot, reports, API)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np

import piezoid as pz
from piezoid.plant.frf import FRF
from piezoid.plant.invfreqs import freqresp
from piezoid.validate.plots import plot_bode

# a 420 Hz mode, damping 0.03, DC gain 0.1 um/V, behind a 150 us dead time
WN, ZETA, TAU = 2 * np.pi * 420.0, 0.03, 150e-6
NUM, DEN = [0.1 * WN**2], [1.0, 2 * ZETA * WN, WN**2]


def _frf(tau):
    f = np.geomspace(5.0, 1500.0, 120)
    h = freqresp(NUM, DEN, 2 * np.pi * f) * np.exp(-2j * np.pi * f * tau)
    return FRF(f, h, None, "file")


def _model_phase(fig):
    line = fig.axes[1].lines[1]
    return np.asarray(line.get_xdata()), np.asarray(line.get_ydata())


def test_model_phase_includes_the_dead_time():
    frf = _frf(TAU)
    f0, p0 = _model_phase(plot_bode(frf, NUM, DEN))
    f1, p1 = _model_phase(plot_bode(frf, NUM, DEN, delay_s=TAU))
    np.testing.assert_array_equal(f0, f1)
    # the delay turns the phase by exactly -360 f tau degrees (float rounding only)
    np.testing.assert_allclose(p1 - p0, -360.0 * f1 * TAU, rtol=0, atol=1e-9)


def test_plant_fit_plot_uses_its_fitted_delay(tmp_path):
    frf = _frf(TAU)
    p = tmp_path / "frf.csv"
    lines = ["freq_hz,re,im"] + [
        f"{float(f)!r},{float(h.real)!r},{float(h.imag)!r}"
        for f, h in zip(frf.freq_hz, frf.h, strict=True)
    ]
    p.write_text("\n".join(lines) + "\n")
    fit = pz.fit_plant(str(p), nb=0, na=2, delay="auto")
    # noise-free data: the dead time is found to well within 1 % (measured ~1e-6 relative)
    np.testing.assert_allclose(fit.delay_s, TAU, rtol=1e-2)
    f, ph = _model_phase(fit.plot())
    # the drawn model follows the measured phase at the top of the band, where the delay
    # alone turns it by 81 deg; without the delay term the gap would be that large
    np.testing.assert_allclose(
        np.interp(1400.0, f, ph), np.interp(1400.0, frf.freq_hz, frf.phase_deg), atol=2.0
    )
