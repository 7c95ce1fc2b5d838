"""Loop widths of a reference without reversals are undefined: None in JSON, "n/a" printed."""

from __future__ import annotations

import numpy as np

from piezoid.stage import builtin_stage
from piezoid.validate.openloop import open_loop_check


def test_ramp_reference_has_no_loop_width():
    fs = 5000.0
    t = np.arange(2000) / fs
    ref = 10.0 + 40.0 * t / t[-1]  # one monotone ramp: no reversal, no loop
    drive = 20.0 + 100.0 * t / t[-1]
    ol = open_loop_check(builtin_stage("stack-a"), ref, drive, fs)
    assert ol["width_before_pct"] is None
    assert ol["width_after_pct"] is None
    assert ol["loop_reduction_pct"] is None
    assert np.isfinite(ol["rmse"])


def test_periodic_reference_keeps_its_loop_width():
    fs = 5000.0
    t = np.arange(5000) / fs
    ref = 10.0 + 20.0 * (1 - np.cos(2 * np.pi * t))
    drive = 20.0 + 50.0 * (1 - np.cos(2 * np.pi * t))
    ol = open_loop_check(builtin_stage("stack-a"), ref, drive, fs)
    assert ol["width_before_pct"] > 0 and ol["width_after_pct"] > 0
