"""The model-based laws take the feedforward; the RC sweep discretises once."""

from __future__ import annotations

import control
import numpy as np
import pytest

from piezoid.design.laws import controller_law
from piezoid.design.pid import pid_block
from piezoid.design.repetitive import design_rc, rc_bound

TS = 2e-4
FIRST = {"K": 0.4, "T": 8e-4}
SECOND = {"delta": 6.7e5, "two_xi_omega": 41.6, "omega_m2": 1.7e6}
PLANT = ([682.2, 2.43e5, 1.785e9], [1.0, 1371.0, 1.722e6, 2.225e9])


def _docs():
    smc = {
        "method": "smc",
        "gains": {"lam": 300.0, "eta": 500.0, "tau": 2e-3, "phi": 0.3},
        "extra": {"first_order": FIRST},
    }
    bs = {
        "method": "backstepping",
        "gains": {"k1": 1000.0, "k2": 2500.0, "ki": 3e5, "beta": 1e5},
        "extra": {"second_order": SECOND},
    }
    return smc, bs


@pytest.mark.parametrize("which", [0, 1])
def test_feedforward_replaces_the_static_model_inverse(which):
    doc = _docs()[which]
    k = FIRST["K"] if which == 0 else SECOND["delta"] / SECOND["omega_m2"]
    rng = np.random.default_rng(1)
    r = 20 + 5 * np.sin(np.arange(400) * 0.05)
    y = r + 0.3 * rng.standard_normal(r.size)
    rdot = np.gradient(r, TS)
    rddot = np.gradient(rdot, TS)
    own = controller_law(doc, TS, (-1e9, 1e9))
    ff = controller_law(doc, TS, (-1e9, 1e9), with_feedforward=True)
    shifted = controller_law(doc, TS, (-1e9, 1e9), with_feedforward=True)
    for i in range(r.size):
        a = own(r[i], rdot[i], rddot[i], y[i], 0.0)
        # u_ff = r / K is exactly the law's own static inverse: same drive (float identity)
        b = ff(r[i], rdot[i], rddot[i], y[i], r[i] / k)
        assert b == pytest.approx(a, rel=1e-12, abs=1e-9)
        # and a different feedforward moves the drive by exactly its difference
        c = shifted(r[i], rdot[i], rddot[i], y[i], r[i] / k + 3.0)
        assert c - b == pytest.approx(3.0, abs=1e-9)


def test_rc_sweep_discretises_once_and_matches_lead_by_lead(monkeypatch):
    pid = pid_block(0.05, 300.0, 1e-5, 1e-4)
    calls = {"n": 0}
    orig = control.sample_system

    def counted(*a, **k):
        calls["n"] += 1
        return orig(*a, **k)

    monkeypatch.setattr(control, "sample_system", counted)
    from piezoid.design import repetitive

    repetitive._discrete_cached.cache_clear()  # count from a cold cache
    d = design_rc(PLANT, pid, TS, 0.2)
    assert calls["n"] == 2  # plant (ZOH) and controller (Tustin), once for all 201 leads
    for row in d.extra["sweep"][::40]:
        one, _ = rc_bound(PLANT, pid, TS, alpha=0.995, k_r=0.5, lead=row["m1"], q_order=4)
        assert row["bound_max"] == pytest.approx(one, rel=1e-12)  # same arithmetic


def test_rc_period_follows_the_reference():
    doc = {
        "method": "rc",
        "gains": {"N": 1000, "m1": 5, "m2": 0, "alpha": 0.9, "kR": 0.8},
        "extra": {"pid_gains": {"kp": 1.0, "ki": 0.0, "kd": 0.0, "kb": 0.0, "tau_f": 1e-4}},
    }
    law = controller_law(doc, TS, (-1e9, 1e9), period_samples=50)
    # a unit error at k = 0 comes back N - m1 = 45 samples later (through Gf), not 995
    out = [law(1.0 if k == 0 else 0.0, 0.0, 0.0, 0.0, 0.0) for k in range(60)]
    assert out[0] == 1.0  # the proportional path alone at k = 0
    first = next(k for k, v in enumerate(out) if k > 0 and v != 0.0)
    assert first == 45


def test_smc_integral_term_adds_exactly_ki_times_the_error_integral():
    smc, _ = _docs()
    with_ki = {**smc, "gains": {**smc["gains"], "ki": 250.0}}
    rng = np.random.default_rng(2)
    r = 20 + 5 * np.sin(np.arange(300) * 0.05)
    y = r + 0.3 * rng.standard_normal(r.size)
    rdot = np.gradient(r, TS)
    plain = controller_law(smc, TS, (-1e9, 1e9), with_feedforward=True)
    integ = controller_law(with_ki, TS, (-1e9, 1e9), with_feedforward=True)
    ie = 0.0
    for i in range(r.size):
        ie += TS * (r[i] - y[i])
        a = plain(r[i], rdot[i], 0.0, y[i], 10.0)
        b = integ(r[i], rdot[i], 0.0, y[i], 10.0)
        # unsaturated: the sliding-mode part is untouched, the integral term is ki int(e)
        assert b - a == pytest.approx(250.0 * ie, rel=1e-9, abs=1e-9)


def test_smc_design_keeps_pid_margins_with_its_integral_term():
    from piezoid.design.smc import _linear_stable, design_smc

    first = {**FIRST, "num": [FIRST["K"]], "den": [FIRST["T"], 1.0]}
    d = design_smc(first, PLANT, TS)
    assert d.gains["ki"] > 0  # the integral term of its own is in use
    assert _linear_stable(d.gains, first, PLANT)
    # the bisection stops at the margins: 10 % more integral gain would break them
    # (a candidate is at most the largest ki that keeps them)
    assert not _linear_stable({**d.gains, "ki": d.gains["ki"] * 1.1 / 0.7}, first, PLANT)
