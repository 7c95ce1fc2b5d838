"""Tip-tilt-piston kinematics (seed 000 Eq. 1-2)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from piezoid.kinematics import pose_matrix, pose_to_strokes, strokes_to_pose

ROUND = {"rtol": 1e-12, "atol": 1e-9}  # µm-scale values through two 3x3 maps


def test_paper_matrix():
    m = pose_matrix(89.0, 77.0)
    lu, hu = 89e3, 77e3  # µm
    expected = [[1 / 2, 1 / 4, 1 / 4], [0, -1 / lu, 1 / lu], [1 / hu, -1 / (2 * hu), -1 / (2 * hu)]]
    assert_allclose(m, expected, rtol=0, atol=1e-15)


def test_pure_motions():
    # equal strokes: pure piston, no tilt
    assert_allclose(strokes_to_pose([10.0, 10.0, 10.0]), [10.0, 0, 0], rtol=0, atol=1e-12)
    # p3 - p2 over l gives theta_x
    assert_allclose(strokes_to_pose([0.0, -44.5, 44.5])[1], 1e-3, rtol=1e-12, atol=0)


@given(st.floats(-100, 100), st.floats(-2.5e-3, 2.5e-3), st.floats(-2.5e-3, 2.5e-3), st.booleans())
def test_round_trip(dz, tx, ty, small):
    pose = np.array([dz, tx, ty])
    p = pose_to_strokes(pose, small_angle=small)
    assert_allclose(strokes_to_pose(p, small_angle=small), pose, **ROUND)


def test_exact_angle_differs_from_small_angle():
    p = pose_to_strokes([0.0, 0.1, 0.0], small_angle=False)
    assert_allclose(strokes_to_pose(p, small_angle=True)[1], np.tan(0.1), rtol=1e-12, atol=0)


def test_bad_shape():
    with pytest.raises(ValueError, match="last axis of length 3"):
        strokes_to_pose(np.zeros(2))
