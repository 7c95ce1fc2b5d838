"""PID, SMC, backstepping, RC, fhan and multirate on the stack-a plant."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DATASETS

from piezoid.artifacts import make_artifact
from piezoid.data import read_log
from piezoid.design.api import controller_body, design_method
from piezoid.design.common import discretise
from piezoid.design.fhan import td_profile
from piezoid.design.repetitive import rc_bound
from piezoid.errors import FitError
from piezoid.plant.identify import fit_plant, frf_from_log, plant_body

TS = 2e-4


@pytest.fixture(scope="module")
def plant():
    log = read_log(DATASETS / "stack-a" / "stepped_sine.csv")
    body = plant_body(fit_plant(frf_from_log(log, "stepped-sine"), 2, 3))
    return make_artifact("plant-model", body, provenance=log.provenance())


@pytest.mark.parametrize("method", ["pid", "smc", "backstepping", "pavpf", "pvpf", "multirate"])
def test_closed_loop_bounded_on_full_plant(plant, method):
    d = design_method(plant, method, TS)
    body = controller_body(d, plant, TS, "tustin")
    sim = body["simulation"]
    assert sim["bounded"] and body["stable_on_full_plant"]
    # a 20 %-stroke step (about 11 um here) is held to well below a micrometre...
    assert sim["step_final_error_um"] < 1.0
    # ...and a full-range 5 Hz sine is followed to within a few micrometres
    assert sim["sine_rmse_um"] < 3.0


def test_rc_bound_is_evaluated_and_reported(plant):
    d = design_method(plant, "rc", TS, period_s=0.2)
    assert d.gains["N"] == 1000  # N = T_d / T_s
    assert d.extra["bound_max"] < 1 and d.extra["rc_stable"]
    pid = d.blocks["C"]
    full = (plant["tf"]["num"], plant["tf"]["den"])
    # a learning gain near 2 breaks the bound where T is close to 1
    bad, _ = rc_bound(full, pid, TS, alpha=0.995, k_r=1.99, lead=0)
    good, _ = rc_bound(full, pid, TS, alpha=0.995, k_r=0.8, lead=0)
    assert bad > good


def test_fhan_respects_its_acceleration_limit(plant):
    d = design_method(plant, "fhan", TS)
    a = d.gains["a"]
    xs, vs = td_profile(np.full(2000, 50.0), a, TS)
    acc = np.diff(vs) / TS
    assert np.max(np.abs(acc)) <= a * (1 + 1e-9)
    assert abs(xs[-1] - 50.0) < 1e-3


def test_discretised_blocks_match_below_a_tenth_of_fs(plant):
    import control

    d = design_method(plant, "pavpf", TS)
    disc = discretise(d.blocks, TS, "tustin")
    f = np.geomspace(1, 0.1 / TS, 50)
    for name, (num, den) in d.blocks.items():
        hc = np.polyval(num, 2j * np.pi * f) / np.polyval(den, 2j * np.pi * f)
        z = np.exp(2j * np.pi * f * TS)
        b, a = disc[name]["b"], disc[name]["a"]
        hd = np.polyval(b, z) / np.polyval(a, z)
        # Tustin warps frequency by tan(wT/2)/(wT/2): 3.3 % at fs/10, more near Cd's poles
        np.testing.assert_allclose(hd, hc, rtol=0.08, err_msg=name)
        # python-control's Tustin map is the same bilinear map: same response to rounding
        ref = control.sample_system(control.tf(num, den), TS, method="tustin")
        np.testing.assert_allclose(np.asarray(ref(z)).ravel(), hd, rtol=1e-7, err_msg=name)


def test_wrong_reduction_is_named(plant):
    broken = {
        **plant,
        "reduced": {**plant["reduced"], "third_order": {"error": "no stable real pole"}},
    }
    with pytest.raises(
        FitError, match="pavpf is designed on the third-order reduction, which is unavailable"
    ):
        design_method(broken, "pavpf", TS)
