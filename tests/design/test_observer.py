"""The disturbance observer of SMC and backstepping, and the second-order sliding law."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.design.discrete_plant import DiscretePlant
from piezoid.design.laws import DisturbanceObserver, controller_law, observer_matrices

TS = 2e-4
#: a stage of its own numbers: real pole at 300 Hz, resonance 480 Hz with damping 0.02
_WM, _XI, _P = 2 * np.pi * 480, 0.02, 2 * np.pi * 300
DEN = np.polymul([1.0, _P], [1.0, 2 * _XI * _WM, _WM**2]).tolist()
DC = 0.55  # µm/V
NUM = [DC * DEN[-1]]
SECOND = {"delta": DC * _WM**2, "two_xi_omega": 2 * _XI * _WM, "omega_m2": _WM**2, "omega_m": _WM}
FULL = {"num": NUM, "den": DEN}


def test_observer_poles_are_placed_where_asked():
    m = observer_matrices((NUM, DEN), TS, 900.0)
    err = np.linalg.eigvals(m["A"] - np.outer(m["L"], m["C"] @ m["A"]))
    poles = np.roots(DEN)
    want = []
    for p in poles:
        if abs(p.imag) > 0:  # the resonance's pair: damping raised to 0.7, same |p|
            w = abs(p)
            p = complex(-0.7 * w, np.sign(p.imag) * w * np.sqrt(1 - 0.49))
        want.append(p)
    want = np.exp(np.array([*want, -900.0]) * TS)
    # exact up to rounding; the plant's states still span decades after balancing, so the
    # eigenvalues of the (non-normal) error matrix carry ~1e-8 of it
    np.testing.assert_allclose(np.sort_complex(err), np.sort_complex(want), rtol=0, atol=1e-7)


def test_observer_estimates_a_constant_input_disturbance():
    plant = DiscretePlant.from_tf(NUM, DEN, TS)
    ob = DisturbanceObserver((NUM, DEN), TS, 900.0)
    d0 = -2.5  # V, e.g. creep the feedforward does not know
    x = plant.steady_state(40.0)
    est = []
    for k in range(4000):
        p = 40.0 + 10.0 * np.sin(2 * np.pi * 5 * k * TS)
        y = float(plant.c @ x)
        est.append(ob.correct(y))
        ob.predict(p)
        x = plant.a @ x + plant.b * (p + d0)
    # exact model, no noise: the estimate converges to the disturbance (observer pole
    # 900 rad/s: after 0.8 s only rounding is left)
    assert est[-1] == pytest.approx(d0, rel=1e-6)
    # and without a disturbance it stays at zero on any input
    ob = DisturbanceObserver((NUM, DEN), TS, 900.0)
    x = plant.steady_state(40.0)
    worst = 0.0
    for k in range(2000):
        p = 40.0 + 30.0 * np.sign(np.sin(2 * np.pi * 7 * k * TS))
        worst = max(worst, abs(ob.correct(float(plant.c @ x))))
        ob.predict(p)
        x = plant.a @ x + plant.b * p
    assert worst < 1e-9


def _docs():
    smc2 = {
        "method": "smc",
        "gains": {"lam": 1200.0, "eta": 2e6, "tau": 4e-4, "phi": 2000.0, "omega_o": 900.0},
        "extra": {"second_order": SECOND, "full_plant": FULL, "sliding_surface": "second_order"},
    }
    bs = {
        "method": "backstepping",
        "gains": {"k1": 1000.0, "k2": 2500.0, "ki": 3e5, "beta": 0.0, "omega_o": 900.0},
        "extra": {"second_order": SECOND, "full_plant": FULL},
    }
    return smc2, bs


@pytest.mark.parametrize("which", [0, 1])
def test_feedforward_replaces_the_static_model_inverse_with_the_observer(which):
    doc = _docs()[which]
    rng = np.random.default_rng(3)
    r = 20 + 5 * np.sin(np.arange(400) * 0.05)
    y = r + 0.3 * rng.standard_normal(r.size)
    rdot = np.gradient(r, TS)
    rddot = np.gradient(rdot, TS)
    own = controller_law(doc, TS, (-1e9, 1e9))
    ff = controller_law(doc, TS, (-1e9, 1e9), with_feedforward=True)
    shifted = controller_law(doc, TS, (-1e9, 1e9), with_feedforward=True)
    for i in range(r.size):
        a = own(r[i], rdot[i], rddot[i], y[i], 0.0)
        # u_ff = r / K is the law's own static inverse, so the observer sees the same input
        b = ff(r[i], rdot[i], rddot[i], y[i], r[i] / DC)
        assert b == pytest.approx(a, rel=1e-9, abs=1e-9)
        # another feedforward moves the drive by its difference, sample after sample: the
        # observer is told the feedforward's part, so it does not fight it
        c = shifted(r[i], rdot[i], rddot[i], y[i], r[i] / DC + 3.0)
        assert c - b == pytest.approx(3.0, abs=1e-7)


@pytest.mark.parametrize("which", [0, 1])
def test_observer_removes_an_input_offset_the_law_alone_keeps_for_longer(which):
    """On the full plant with a 5 V input offset the law with its observer settles fast."""
    doc = _docs()[which]
    plain = {**doc, "gains": {**doc["gains"], "omega_o": 0.0}}
    plant = DiscretePlant.from_tf(NUM, DEN, TS)
    n = 1000
    r = np.full(n, 30.0)

    def run(d):
        law = controller_law(d, TS, (0.0, 150.0), with_feedforward=True)
        x = plant.steady_state(30.0 / DC)
        ys = np.empty(n)
        for k in range(n):
            ys[k] = plant.c @ x
            u = law(r[k], 0.0, 0.0, ys[k], 30.0 / DC)
            x = plant.a @ x + plant.b * (u + 5.0)
        return ys

    e_obs = np.abs(run(doc) - r)
    e_plain = np.abs(run(plain) - r)
    # both remove it in the end (integral action); the observer does so markedly
    # faster (IAE measured 0.54 x with backstepping, below 0.5 x with sliding mode)
    assert e_obs[-50:].max() < 1e-3
    assert e_obs.sum() < 0.75 * e_plain.sum()


def test_observer_needs_the_full_plant():
    from piezoid.errors import ParameterError

    doc = _docs()[1]
    del doc["extra"]["full_plant"]
    with pytest.raises(ParameterError, match=r"omega_o but no extra\.full_plant"):
        controller_law(doc, TS, (0.0, 150.0))
