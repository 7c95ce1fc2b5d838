"""The sampled dead time (whole samples + exact fractional part) in loops and design checks."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from conftest import DATASETS

from piezoid.artifacts import make_artifact
from piezoid.data import read_log
from piezoid.design.api import controller_body, design_method
from piezoid.design.discrete_plant import DiscretePlant
from piezoid.errors import ParameterError
from piezoid.plant.delay import DelayedPlant, sampled_delayed_tf, split_delay
from piezoid.plant.identify import fit_plant, frf_from_log, plant_body
from piezoid.validate.loop import simulate_loop

NUM = [682.2, 2.43e5, 1.785e9]
DEN = [1, 1371, 1.722e6, 2.225e9]
TS = 1e-4


def _fine_reference(u: np.ndarray, tau: float, fine: int = 100) -> np.ndarray:
    """The same plant sampled 100 times faster, the delay a whole number of fine samples."""
    fp = DiscretePlant.from_tf(NUM, DEN, TS / fine)
    uf = np.repeat(u, fine)
    k = round(tau / (TS / fine))
    uf = np.concatenate([np.zeros(k), uf])[: uf.size]
    x = np.zeros(fp.a.shape[0])
    out = []
    for j in range(uf.size):
        if j % fine == 0:
            out.append(fp.c @ x)
        x = fp.a @ x + fp.b * uf[j]
    return np.array(out)


def test_split_delay():
    assert split_delay(2.5e-4, 1e-4) == (2, pytest.approx(0.5, abs=1e-9))
    assert split_delay(3e-4, 1e-4) == (3, 0.0)
    with pytest.raises(ParameterError):
        split_delay(-1e-6, 1e-4)
    with pytest.raises(ParameterError):
        split_delay(float("nan"), 1e-4)


@pytest.mark.parametrize("tau", [0.37e-4, 2e-4, 2.5e-4, 7.83e-4])
def test_exact_sampling_against_fine_simulation(tau):
    n = 300
    k = np.arange(n)
    u = np.sin(2 * np.pi * 300 * k * TS) + (k > 40)
    dp = DelayedPlant(NUM, DEN, TS, tau)
    x = np.zeros(3)
    y = np.empty(n)
    for j in range(n):
        y[j] = dp.c @ x
        x = dp.step(x, u[j])
    ref = _fine_reference(u, tau)
    # the same held input, delayed exactly: agreement to rounding (outputs are ~1)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-9)
    import warnings

    import control
    from scipy.signal import BadCoefficients

    with warnings.catch_warnings():  # the delay's exact leading zeros, as in the module
        warnings.simplefilter("ignore", BadCoefficients)
        _, yt = control.forced_response(sampled_delayed_tf(NUM, DEN, TS, tau), U=u)
    np.testing.assert_allclose(yt, ref, rtol=0, atol=1e-9)


def test_loop_includes_delay():
    r = np.concatenate([np.zeros(20), np.ones(200)])
    plain = simulate_loop(r, TS, (NUM, DEN), v_range=(-10, 10), feedforward=_Gain(1.0))
    late = simulate_loop(r, TS, (NUM, DEN), v_range=(-10, 10), feedforward=_Gain(1.0), delay_s=3e-4)
    # open loop: the delayed response is the plain one three samples later
    np.testing.assert_allclose(late.y[3:], plain.y[:-3], rtol=0, atol=1e-12)


class _Gain:
    def __init__(self, k: float) -> None:
        self.k = k

    def predict(self, x, dt=None):
        return self.k * np.asarray(x)


@pytest.fixture(scope="module")
def plant():
    log = read_log(DATASETS / "stack-a" / "stepped_sine.csv")
    body = plant_body(fit_plant(frf_from_log(log, "stepped-sine"), 2, 3))
    return make_artifact("plant-model", body, provenance=log.provenance())


def test_design_full_plant_checks_include_delay(plant):
    ts = 2e-4
    d = design_method(plant, "pid", ts)
    plain = controller_body(d, plant, ts, "tustin")
    assert plain["stable_on_full_plant"]
    slow = copy.deepcopy(plant)
    # a dead time of many samples destroys the phase margin of the same PID
    slow["tf"]["delay_s"] = 40 * ts + 0.3 * ts
    late = controller_body(d, slow, ts, "tustin")
    pm0 = plain["predicted"]["full"]["phase_margin_deg"]
    pm1 = late["predicted"]["full"]["phase_margin_deg"]
    assert late["predicted"]["full"]["delay_s"] == slow["tf"]["delay_s"]
    assert pm1 is None or pm1 < pm0
    assert any("dead time" in n for n in late["notes"])
    small = copy.deepcopy(plant)
    small["tf"]["delay_s"] = 0.5 * ts
    assert controller_body(d, small, ts, "tustin")["predicted"]["full"]["stable_sampled"]
