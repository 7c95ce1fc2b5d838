"""One PID tuning serves pid, multirate and rc; the tracking tuning discretises once."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.design import pid as pid_mod
from piezoid.design import tracking
from piezoid.design.discrete_plant import DiscretePlant

PLANT = ([682.2, 2.43e5, 1.785e9], [1.0, 1371.0, 1.722e6, 2.225e9])
TS = 2e-4


def test_one_pid_tuning_for_three_methods(monkeypatch):
    from piezoid.design.api import _multirate, _pid, _rc

    calls = []
    real = pid_mod._tune_pid
    monkeypatch.setattr(pid_mod, "_TUNED", {})
    monkeypatch.setattr(pid_mod, "_tune_pid", lambda *a: calls.append(a) or real(*a))
    doc = {"tf": {"num": PLANT[0], "den": PLANT[1]}, "reduced": {}}
    opts = {
        "v_range": (0.0, 150.0),
        "period_s": 0.2,
        "multirate_n": 10,
        "hysteresis": None,
        "check": None,  # no margin check: the continuous delay-free tuning
    }
    a = _pid(doc, TS, opts)
    a.gains["kp"] = -1.0  # a caller's change stays its own
    b = _multirate(doc, TS, opts)
    c = _rc(doc, TS, opts)
    assert len(calls) == 1
    assert b.gains["kp"] == c.extra["pid_gains"]["kp"] > 0
    # another plant (or ts) is another tuning
    _pid(doc, TS / 2, opts)
    assert len(calls) == 2


def test_tracking_discretises_the_plants_once(monkeypatch):
    count = []
    real = DiscretePlant.from_tf.__func__
    monkeypatch.setattr(
        DiscretePlant,
        "from_tf",
        classmethod(lambda cls, *a: count.append(1) or real(cls, *a)),
    )
    tracking._plants.cache_clear()
    doc = {
        "method": "smc",
        "gains": {"lam": 300.0, "eta": 50.0, "tau": 2e-3, "phi": 0.3},
        "extra": {"first_order": {"K": 0.8, "T": 8e-4}},
    }
    for _ in range(3):
        cost = tracking.tracking_cost(doc, PLANT, TS, (0.0, 150.0))
        tracking.margin_ok(doc, PLANT, TS, (0.0, 150.0))
    assert np.isfinite(cost)
    assert len(count) == 1 + len(tracking.RESONANCE_SCALES)  # nominal + shifted, once


@pytest.mark.parametrize("omega_o", [300.0, 900.0])
def test_observer_placement_is_kept_and_copied(omega_o):
    from piezoid.design.laws import observer_matrices

    a = observer_matrices(PLANT, TS, omega_o)
    a["L"][:] = 0.0  # the caller's arrays are its own
    b = observer_matrices(PLANT, TS, omega_o)
    assert np.all(b["L"] != 0.0)
