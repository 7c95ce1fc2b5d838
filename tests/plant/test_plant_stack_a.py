"""The virtual stage's resonance from its stepped-sine and noise logs."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DATASETS

from piezoid.data import read_log
from piezoid.plant.identify import fit_plant, frf_from_log
from piezoid.plant.reduce import second_order
from piezoid.stage import builtin_stage

ACT = builtin_stage("stack-a").actuators[0]
TRUTH = second_order(np.array(ACT.num), np.array(ACT.den))


@pytest.mark.parametrize(
    ("name", "method"), [("stepped_sine", "stepped-sine"), ("noise", "broadband")]
)
def test_resonance_and_damping(name, method):
    log = read_log(DATASETS / "stack-a" / f"{name}.csv")
    pf = fit_plant(frf_from_log(log, method), 2, 3)
    got = pf.reduced["second_order"]
    # the acceptance: resonance within 1 %, damping within 10 % of the truth
    assert got["freq_hz"] == pytest.approx(TRUTH["freq_hz"], rel=0.01)
    assert got["xi_m"] == pytest.approx(TRUTH["xi_m"], rel=0.10)
