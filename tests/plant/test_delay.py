"""Dead time in the plant fit, and band fits started from the full-range fit."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shared_path

from piezoid.errors import ParameterError
from piezoid.plant.frf import FRF
from piezoid.plant.frfio import read_frf
from piezoid.plant.identify import fit_plant, plant_body, to_control
from piezoid.plant.invfreqs import fit_tf, freqresp, phase_slope_delay

# Zhu et al., Actuators 2024, Eq. 14: a third-order piezo plant, resonance near 206 Hz
NUM = [682.2, 2.43e5, 1.785e9]
DEN = [1, 1371, 1.722e6, 2.225e9]


def _delayed(tau: float, seed: int, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    w = 2 * np.pi * np.geomspace(1.0, 2000.0, n)
    rng = np.random.default_rng(seed)
    noise = (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / np.sqrt(2)
    return w, freqresp(NUM, DEN, w) * np.exp(-1j * w * tau) * (1 + 0.01 * noise)


@pytest.mark.parametrize(("tau", "seed"), [(150e-6, 1), (214e-6, 2), (400e-6, 3)])
def test_auto_delay_recovers_tau_and_poles(tau, seed):
    w, h = _delayed(tau, seed)
    fit = fit_tf(w, h, 2, 3, delay="auto")
    # the issue's acceptance: τ within 2 %, every pole within 1 % of its magnitude
    assert fit.delay_s == pytest.approx(tau, rel=0.02)
    true = np.roots(DEN)
    got = np.roots(fit.den)
    for p in true:
        assert np.min(np.abs(got - p)) <= 0.01 * abs(p)
    # 1 % noise: the relative error at the optimum is about the noise level
    assert fit.rel_error < 0.0105
    no_delay = fit_tf(w, h, 2, 3)
    assert no_delay.rel_error > 3 * fit.rel_error  # the delay is what the rational fit misses


def test_fixed_delay_is_removed_exactly():
    w = 2 * np.pi * np.geomspace(1.0, 2000.0, 200)
    h = freqresp(NUM, DEN, w) * np.exp(-1j * w * 1e-4)
    fit = fit_tf(w, h, 2, 3, delay=1e-4, weights=1 / np.abs(h) ** 2)
    # noise-free data with the true delay given: the coefficients come back to ~1e-9
    np.testing.assert_allclose(fit.num, NUM, rtol=1e-8, atol=0)
    np.testing.assert_allclose(fit.den, DEN, rtol=1e-8, atol=0)
    assert fit.delay_s == 1e-4 and fit.rel_error < 1e-9


@pytest.mark.parametrize(("case", "orders"), [("case1", (2, 3)), ("case2", (1, 6))])
def test_auto_delay_on_undelayed_cases_is_tiny_and_not_worse(case, orders):
    frf = read_frf(shared_path("data", "frf-cases", f"{case}_noisy1pct.csv"))
    plain = fit_tf(frf.omega, frf.h, *orders)
    auto = fit_tf(frf.omega, frf.h, *orders, delay="auto")
    # τ = 0 is one of the starts, so the delayed fit can only lower the cost
    assert auto.cost <= plain.cost * (1 + 1e-12)
    # no delay in these data: under a degree of phase at the top frequency
    assert auto.delay_s * frf.omega.max() < np.radians(1.0)


def test_phase_slope_start():
    w = 2 * np.pi * np.geomspace(1.0, 2000.0, 200)
    h = freqresp([1.0], [1.0, 10.0], w) * np.exp(-1j * w * 3e-4)
    # a first-order lag's phase has settled at -90° over the top third: the slope is τ
    assert phase_slope_delay(w, h) == pytest.approx(3e-4, rel=0.01)


def test_plant_artifact_and_to_control_carry_delay():
    w, h = _delayed(214e-6, 4)
    frf = FRF(w / (2 * np.pi), h, None, "file")
    pf = fit_plant(frf, 2, 3, delay="auto")
    body = plant_body(pf)
    assert body["tf"]["delay_s"] == pytest.approx(214e-6, rel=0.02)
    # per-point errors include the delay: 1 % noise gives about 1 % per point
    assert np.sqrt(np.mean(body["diagnostics"]["rel_error_per_point"] ** 2)) < 0.015
    doc = {"tf": {k: (list(v) if k in ("num", "den") else v) for k, v in body["tf"].items()}}
    g, tau = to_control(doc)
    assert tau == body["tf"]["delay_s"]
    assert g.dcgain() == pytest.approx(NUM[-1] / DEN[-1], rel=0.02)
    gp, rest = to_control(doc, pade_order=6)
    assert rest == 0.0
    # a 6th-order Padé of 214 µs matches e^(-jωτ) to ~1e-6 at 500 Hz (ωτ = 0.67 rad)
    wk = 2 * np.pi * 500
    exact = complex(g(1j * wk)) * np.exp(-1j * wk * tau)
    assert abs(complex(gp(1j * wk)) - exact) <= 1e-5 * abs(exact)


@pytest.mark.parametrize(
    ("case", "tau", "orders", "delay", "frac"),
    [
        ("case1", 200e-6, (2, 4), "auto", 0.5),  # band fit alone: 0.0106 against 0.0089
        ("case2", 0.0, (4, 5), None, 0.7),  # band fit alone: 0.0105 against 0.0101
    ],
)
def test_band_fit_never_worse_than_full_fit_on_band(case, tau, orders, delay, frac):
    full = read_frf(shared_path("data", "frf-cases", f"{case}_noisy1pct.csv"))
    full = FRF(full.freq_hz, full.h * np.exp(-1j * full.omega * tau), None, "file")
    band = full.band(None, frac * full.freq_hz.max())
    whole = fit_tf(full.omega, full.h, *orders, delay=delay)
    model = freqresp(whole.num, whole.den, band.omega) * np.exp(-1j * band.omega * whole.delay_s)
    on_band = np.sqrt(np.sum(np.abs(band.h - model) ** 2) / np.sum(np.abs(band.h) ** 2))
    alone = fit_tf(band.omega, band.h, *orders, delay=delay)
    assert alone.rel_error > on_band  # the case where a band-only fit stops too early
    # (2, 4) with a delay puts a pole near 70 kHz, far above the band: kept on purpose here
    pf = fit_plant(band, *orders, delay=delay, full=full, allow_fast_poles=True)
    assert pf.fit.rel_error <= on_band * (1 + 1e-12)


@pytest.mark.parametrize("bad", [-1e-4, float("nan"), float("inf"), 2.0, "soon"])
def test_bad_delay(bad):
    w, h = _delayed(0.0, 5)
    frf = FRF(w / (2 * np.pi), h, None, "file")  # lowest frequency 1 Hz: period 1 s
    with pytest.raises(ParameterError, match="delay"):
        fit_plant(frf, 2, 3, delay=bad)
