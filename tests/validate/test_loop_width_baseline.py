"""The open-loop baseline of loop_width_reduction_pct is scored over the rows' own window."""

from __future__ import annotations

import numpy as np

from piezoid.validate.report import _StaticInverse, references, run_validation

TS = 1e-4


def test_static_inverse_feedforward_reduces_nothing():
    # A plant with a slow (creep-like, 0.3 Hz) mode next to its fast one: the start-up
    # transient lasts the whole run, so the first periods' loop differs from the last two.
    # 5 um/V fast part at 800 Hz plus 1 um/V through a 0.3 Hz pole.
    wn, ws = 2 * np.pi * 800, 2 * np.pi * 0.3
    fast = np.array([5.0 * wn**2])
    den_f = np.array([1.0, 2 * 0.3 * wn, wn**2])
    num = np.polyadd(np.polymul(fast, [1.0, ws]), np.polymul([1.0 * ws], den_f))
    den = np.polymul(den_f, [1.0, ws])
    plant = (list(num), list(den))
    dc = num[-1] / den[-1]
    refs = {"triangle_5hz": references(TS, 5.0, 80.0)["triangle_5hz"]}
    val = run_validation(
        plant, TS, controllers=[], feedforward=_StaticInverse(dc), refs=refs, noise_rms=0.0
    )
    row = val.runs["triangle_5hz"]["feedforward only"]
    assert row["loop_width_pct"] > 0.5  # the slow mode does open a loop
    # "feedforward only" with the static inverse is the baseline's own simulation: an exact
    # identity, nothing reduced (before the fix the baseline took 9 periods, the row 2)
    assert abs(row["loop_width_reduction_pct"]) < 1e-9
