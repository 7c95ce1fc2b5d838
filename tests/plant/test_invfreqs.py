"""invfreqs-style fits: reference optima, the seed 002 plant, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shared_path

from piezoid.errors import ParameterError
from piezoid.plant.frfio import read_frf
from piezoid.plant.invfreqs import fit_tf, freqresp
from piezoid.signals import grid_li2019

# frf-cases/README.md: V at the optimum for each case and weighting
REFERENCE_V = {
    ("case1", "ones"): 0.011992737,
    ("case1", "inv-mag2"): 0.018760885,
    ("case2", "ones"): 514.11043,
    ("case2", "inv-mag2"): 0.019987505,
}
ORDERS = {"case1": (2, 3), "case2": (1, 6)}
TRUE = {
    "case1": ([682.2, 2.43e5, 1.785e9], [1, 1371, 1.722e6, 2.225e9]),
    "case2": ([1.144e17, 1.559e21], [1, 4460, 5.279e7, 1.431e11, 5.181e14, 8.615e17, 0]),
}


@pytest.mark.parametrize(("case", "weighting"), sorted(REFERENCE_V))
def test_reaches_reference_optimum(case, weighting):
    frf = read_frf(shared_path("data", "frf-cases", f"{case}_noisy1pct.csv"))
    w = np.ones(frf.h.size) if weighting == "ones" else 1 / np.abs(frf.h) ** 2
    fit = fit_tf(frf.omega, frf.h, *ORDERS[case], weights=w)
    # the README's acceptance: V <= V_ref (1 + 1e-6)
    assert fit.cost <= REFERENCE_V[(case, weighting)] * (1 + 1e-6)
    assert fit.stable


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_clean_cases_recover_coefficients(case):
    frf = read_frf(shared_path("data", "frf-cases", f"{case}_clean.csv"))
    fit = fit_tf(frf.omega, frf.h, *ORDERS[case], weights=1 / np.abs(frf.h) ** 2)
    num, den = TRUE[case]
    np.testing.assert_allclose(fit.num, num, rtol=1e-9, atol=0)
    np.testing.assert_allclose(fit.den[:-1], den[:-1], rtol=1e-9, atol=0)
    # case 2's constant term is 0: judge it against the s term at the lowest frequency
    assert abs(fit.den[-1] - den[-1]) <= 1e-9 * max(abs(den[-1]), abs(den[-2]) * frf.omega.min())


def test_seed002_eq11_on_paper_grid():
    num, den = TRUE["case2"]
    w = 2 * np.pi * grid_li2019()
    rng = np.random.default_rng(2019)
    h = freqresp(num, den, w) * (
        1 + 0.01 * (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)) / np.sqrt(2)
    )
    # Relative weights 1/|h|². With the paper's unit weights the optimum on this grid is
    # not the plant: |h| spans six decades, the 0.5-2 Hz points dominate, and a spurious
    # pole pair near 0.025 Hz fits their noise (cost 14.1 against 21.2 at the truth, for
    # this seed). MATLAB's invfreqs stops in the local minimum near its start; piezoid
    # keeps the lower cost, so unit weights are the wrong choice for this plant.
    fit = fit_tf(w, h, 1, 6, weights=1 / np.abs(h) ** 2, max_iter=50, tol=1e-8)
    true_poles = np.sort_complex(np.roots(den))
    got = np.sort_complex(np.roots(fit.den))
    # all poles within 1 % (the integrator: within 1 % of the smallest nonzero pole)
    scale = np.maximum(np.abs(true_poles), np.abs(true_poles[true_poles != 0]).min())
    assert np.all(np.abs(got - true_poles) <= 0.01 * scale)


def test_integrator_and_relative_degree_one():
    num, den = [5.0, 100.0], [1.0, 30.0, 0.0]  # a pole at s = 0, nb = na - 1
    w = np.geomspace(0.1, 100, 60)
    fit = fit_tf(w, freqresp(num, den, w), 1, 2, weights=1 / np.abs(freqresp(num, den, w)) ** 2)
    np.testing.assert_allclose(fit.num, num, rtol=1e-9, atol=1e-9)
    assert abs(fit.den[-1]) < 1e-8


def test_sixth_order_over_three_decades():
    poles = [-3, -40 + 300j, -40 - 300j, -200, -90 + 2500j, -90 - 2500j]
    den = np.real(np.poly(poles))
    num = [den[-1] * 2.0]
    w = np.geomspace(1, 5000, 150)
    h = freqresp(num, den, w)
    fit = fit_tf(w, h, 0, 6, weights=1 / np.abs(h) ** 2)
    np.testing.assert_allclose(
        np.sort_complex(np.roots(fit.den)), np.sort_complex(poles), rtol=1e-7
    )


def test_bad_input():
    w = np.array([1.0, 2.0])
    h = np.array([1.0 + 0j, 0.5])
    with pytest.raises(ParameterError, match="fewer than the 7 parameters"):
        fit_tf(w, h, 2, 4)
    with pytest.raises(ParameterError, match="NaN or inf"):
        fit_tf(np.array([1.0, 2.0, 3.0]), np.array([1, np.nan, 1]), 0, 1)
    with pytest.raises(ParameterError, match="0 <= nb <= na"):
        fit_tf(np.array([1.0, 2.0, 3.0]), np.ones(3), 2, 1)
