"""PAVPF and PVPF against seed 000 Tables 3 and 5; the Butterworth patterns."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.design.butterworth import pattern_dampings, pattern_poles, pattern_polynomial
from piezoid.design.common import closed_loop
from piezoid.design.pavpf import design_pavpf, pavpf_gains
from piezoid.design.pvpf import design_pvpf, pvpf_gains
from piezoid.errors import FitError
from piezoid.plant.reduce import second_order, third_order

G = {
    "PEA1": ([682.2, 2.43e5, 1.785e9], [1, 1371, 1.722e6, 2.225e9]),
    "PEA2": ([789.3, 3.599e5, 1.495e9], [1, 1398, 1.581e6, 1.953e9]),
    "PEA3": ([827.4, 2.15e5, 1.622e9], [1, 1364, 1.537e6, 1.988e9]),
}
OMEGA_B = {"PEA1": 1120.0, "PEA2": 1080.0, "PEA3": 1090.0}
# seed 000 Table 3: lambda2, lambda1, lambda0, 2 xi_d w_d, w_d^2, kt
TABLE3 = {
    "PEA1": (-0.3407, 874.5, 1.569e6, 2956, 3.587e6, 308),
    "PEA2": (-0.4274, 590.8, 1.35e6, 2775, 3.246e6, 327),
    "PEA3": (-0.4758, 560.8, 1.414e6, 2847, 3.447e6, 300),
}
# seed 000 Table 5 (from Table 4 with omega_b = omega_m): gamma1, w_v^2, kv
TABLE5 = {
    "PEA1": (3.48e6, 6.915e6, 389),
    "PEA2": (3.036e6, 5.97e6, 393),
    "PEA3": (3.077e6, 6.199e6, 361),
}
OMEGA_M = {"PEA1": 1292.3, "PEA2": 1215.8, "PEA3": 1222.0}
#: Table 3 prints 3-4 digits: 0.5 % covers the rounding (the issue's tolerance).
TABLE3_RTOL = 5e-3
#: Table 5: w_v^2 and kv reproduce to 0.5 %, gamma1 to 1 %. The printed 2 xi_v w_v (4104,
#: 3780, 3889) and gamma2 (-2528, -2169, -2381) are not consistent with the other entries:
#: 2 xi_v w_v = B4 - 2 xi_m w_m follows from Table 4 and the pattern alone and comes out
#: 1-2 % higher, and gamma2 then differs by 5-14 %. They are left out on purpose.
TABLE5_RTOL = {"gamma1": 1e-2, "omega_v2": 5e-3, "kv": 5e-3}
#: Closed-loop poles are the pattern's up to root-finding of a 6th-order polynomial.
POLES_RTOL = 1e-6


@pytest.mark.parametrize("pea", sorted(G))
def test_table3(pea):
    r = third_order(*G[pea])
    g = pavpf_gains(r["gamma"], r["b2"], r["b1"], r["b0"], OMEGA_B[pea])
    got = [g[k] for k in ("lambda2", "lambda1", "lambda0", "two_xi_omega_d", "omega_d2", "kt")]
    np.testing.assert_allclose(got, TABLE3[pea], rtol=TABLE3_RTOL, atol=0)


@pytest.mark.parametrize("pea", sorted(G))
def test_table5_consistent_entries(pea):
    r = second_order(*G[pea])
    g = pvpf_gains(r["delta"], r["two_xi_omega"], r["omega_m2"], OMEGA_M[pea])
    for key, value in zip(("gamma1", "omega_v2", "kv"), TABLE5[pea], strict=True):
        assert g[key] == pytest.approx(value, rel=TABLE5_RTOL[key]), key


@pytest.mark.parametrize("pea", sorted(G))
def test_closed_loop_poles_on_pattern(pea):
    num, den = G[pea]
    d6 = design_pavpf(third_order(num, den), (num, den), omega_b=OMEGA_B[pea])
    got = np.sort_complex(np.asarray(closed_loop(d6, d6.model).poles()))
    want = np.sort_complex(pattern_poles(6, OMEGA_B[pea]))
    np.testing.assert_allclose(got, want, rtol=POLES_RTOL, atol=0)
    d5 = design_pvpf(second_order(num, den), omega_b=OMEGA_M[pea])
    got5 = np.sort_complex(np.asarray(closed_loop(d5, d5.model).poles()))
    np.testing.assert_allclose(
        got5, np.sort_complex(pattern_poles(5, OMEGA_M[pea])), rtol=POLES_RTOL
    )


def test_patterns():
    np.testing.assert_allclose(pattern_dampings(6), np.cos(np.radians([15, 45, 75])), rtol=1e-12)
    np.testing.assert_allclose(pattern_dampings(5), np.cos(np.radians([36, 72])), rtol=1e-12)
    np.testing.assert_allclose(
        np.sort_complex(np.roots(pattern_polynomial(6, 2.0))),
        np.sort_complex(pattern_poles(6, 2.0)),
        rtol=1e-10,
    )


def test_infeasible_pattern_names_largest_feasible():
    r = third_order(*G["PEA1"])
    with pytest.raises(
        FitError, match=r"infeasible at omega_b = 100 .* feasible for omega_b from about"
    ):
        # at small omega_b, K5 < b2 gives a negative 2 xi_d w_d
        design_pavpf(r, G["PEA1"], omega_b=100.0)


def test_default_omega_b_is_as_close_to_resonance_as_allowed():
    num, den = G["PEA1"]
    d = design_pavpf(third_order(num, den), (num, den), omega_m=OMEGA_M["PEA1"])
    # the full plant here is the third-order model with zeros: the resonance itself works
    assert d.gains["omega_b"] == pytest.approx(OMEGA_M["PEA1"], rel=1e-9)
    assert "largest value up to the resonance" in d.notes[0]
