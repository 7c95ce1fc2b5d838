"""One acceptance check for single-axis and pose reports."""

from __future__ import annotations

import pytest

from piezoid.errors import ParameterError
from piezoid.validate.report import POSE_METRICS, SINGLE_AXIS_METRICS, acceptance


def test_both_reports_accept_the_same_criteria():
    assert set(POSE_METRICS) == set(SINGLE_AXIS_METRICS)


def test_pose_mean_error_criterion():
    values = {"dz_rmse_um": 0.2, "dz_max_um": 0.5, "dz_mean_abs_um": 0.15}
    checks, ok = acceptance({"max_mean_error": 0.1}, values, POSE_METRICS, "'pid'")
    assert not ok and "dz_mean_abs_um" in checks[0] and "FAIL" in checks[0]
    checks, ok = acceptance({"max_mean_error": 0.2, "max_rmse": 0.3}, values, POSE_METRICS, "'pid'")
    assert ok and len(checks) == 2 and all(c.endswith("pass") for c in checks)


def test_missing_metric_fails_and_unknown_criterion_is_refused():
    _, ok = acceptance({"max_error": 1.0}, {}, SINGLE_AXIS_METRICS, "'pid'")
    assert not ok  # an unbounded loop has no metric: never a pass
    with pytest.raises(ParameterError, match="unknown acceptance criterion 'max_iae'"):
        acceptance({"max_iae": 1.0}, {}, SINGLE_AXIS_METRICS, "'pid'")
    assert acceptance({}, {}, POSE_METRICS, "x") == (["no acceptance criteria given"], True)
