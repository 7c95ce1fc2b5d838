"""Reduced models against the papers' tables (seeds 000, 001, 002)."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.plant.reduce import (
    dc_gain,
    first_order,
    gain_limit,
    pole_table,
    second_order,
    third_order,
)

# seed 000 Eq. 14
G = {
    "G11": ([682.2, 2.43e5, 1.785e9], [1, 1371, 1.722e6, 2.225e9]),
    "G22": ([789.3, 3.599e5, 1.495e9], [1, 1398, 1.581e6, 1.953e9]),
    "G33": ([827.4, 2.15e5, 1.622e9], [1, 1364, 1.537e6, 1.988e9]),
}
# seed 000 Table 2 (Gamma, b2, b1, b0) and Table 4 (delta, 2 xi_m w_m, w_m^2)
TABLE2 = {
    "G11": (1.785e9, 1371, 1.722e6, 2.225e9),
    "G22": (1.495e9, 1398, 1.581e6, 1.953e9),
    "G33": (1.622e9, 1364, 1.537e6, 1.988e9),
}
TABLE4 = {
    "G11": (1.34e6, 39.01, 1.67e6),
    "G22": (1.13e6, 77.35, 1.478e6),
    "G33": (1.219e6, 32.73, 1.493e6),
}
#: Table 2 repeats Eq. 14's coefficients: exact.
EXACT = 1e-12
#: Table 4 prints 3-4 significant digits: half a unit in the last printed digit.
PRINTED = 5e-3
#: 2 xi_m w_m of G11 is printed as 39.01; the pole pair of Eq. 14 gives 38.86 (0.39 % off,
#: beyond the printed rounding). G22 and G33 agree to 0.15 %: the paper's G11 entry seems to
#: come from slightly different coefficients. Tested at 0.5 %.
TWO_XI_OMEGA = 5e-3


@pytest.mark.parametrize("name", sorted(G))
def test_table2_third_order(name):
    r = third_order(*G[name])
    got = (r["gamma"], r["b2"], r["b1"], r["b0"])
    np.testing.assert_allclose(got, TABLE2[name], rtol=EXACT, atol=0)


@pytest.mark.parametrize("name", sorted(G))
def test_table4_second_order(name):
    r = second_order(*G[name])
    delta, two_xw, wm2 = TABLE4[name]
    assert r["delta"] == pytest.approx(delta, rel=PRINTED)
    assert r["omega_m2"] == pytest.approx(wm2, rel=PRINTED)
    assert r["two_xi_omega"] == pytest.approx(two_xw, rel=TWO_XI_OMEGA)


def test_seed001_first_order():
    den = np.real(np.poly([-438, -5913 + 31415j, -5913 - 31415j]))
    r = first_order([den[-1]], den)
    assert r["T"] == pytest.approx(1 / 438, rel=1e-9)
    assert r["K"] == pytest.approx(1.0, rel=1e-12)


def test_seed002_gain_limit():
    num = [1.144e17, 1.559e21]
    den = [1, 4460, 5.279e7, 1.431e11, 5.181e14, 8.615e17, 0]
    k = gain_limit(num, den)
    # the root locus of Eq. 11 alone crosses at about 0.69 (the paper quotes 0.625)
    assert k == pytest.approx(0.688, abs=0.005)
    for kk, stable in ((0.99 * k, True), (1.01 * k, False)):
        assert bool(np.all(np.roots(np.polyadd(den, kk * np.array(num))).real < 0)) is stable
    assert dc_gain(num, den) == float("inf")


def test_pole_table_pairs():
    table = pole_table(np.roots(G["G11"][1]))
    assert len(table) == 2  # one real pole, one pair
    pair = next(p for p in table if p.value.imag)
    assert pair.freq_hz == pytest.approx(205.69, rel=1e-4)
    assert pair.zeta == pytest.approx(0.01503, rel=1e-3)
