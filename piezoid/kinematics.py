"""Tip-tilt-piston kinematics of a three-actuator stage (Zhu et al. 2024, Eq. 1-2).

The actuator output points P1, P2, P3 form an isosceles triangle: P2P3 has length
``l``, P4 is its midpoint, the height P1P4 is ``h`` and the origin O is the midpoint
of P1P4. With strokes p1, p2, p3 [µm] along Z:

    Δz     = p1/2 + (p2 + p3)/4
    tan θx = (p3 - p2) / l
    tan θy = (p1 - (p2 + p3)/2) / h

Zhu et al. 2024 uses l = 89 mm, h = 77 mm and the small-angle form θ ≈ tan θ; the exact
form is available with ``small_angle=False``. Angles are in rad, strokes and Δz in µm,
``l`` and ``h`` in mm.
"""

from __future__ import annotations

import numpy as np

from piezoid.errors import ParameterError

__all__ = ["H_MM", "L_MM", "pose_matrix", "pose_to_strokes", "strokes_to_pose"]

#: Zhu et al. 2024's stage geometry [mm].
L_MM = 89.0
H_MM = 77.0


def _check_geometry(l_mm: float, h_mm: float) -> None:
    for name, v in (("l", l_mm), ("h", h_mm)):
        if not (np.isfinite(v) and v > 0):
            raise ParameterError(f"stage geometry {name} must be positive [mm], got {v}")


def pose_matrix(l_mm: float = L_MM, h_mm: float = H_MM) -> np.ndarray:
    """Matrix M with ``(Δz [µm], θx [rad], θy [rad]) = M @ (p1, p2, p3) [µm]`` (small angles)."""
    _check_geometry(l_mm, h_mm)
    lu, hu = 1e3 * l_mm, 1e3 * h_mm  # µm
    return np.array(
        [
            [0.5, 0.25, 0.25],
            [0.0, -1.0 / lu, 1.0 / lu],
            [1.0 / hu, -0.5 / hu, -0.5 / hu],
        ]
    )


def strokes_to_pose(
    p: np.ndarray, *, l_mm: float = L_MM, h_mm: float = H_MM, small_angle: bool = True
) -> np.ndarray:
    """Actuator strokes to the stage pose.

    Parameters
    ----------
    p : array_like, shape (..., 3)
        Strokes p1, p2, p3 [µm].
    l_mm, h_mm : float
        Stage geometry [mm].
    small_angle : bool
        Return tan θ (Zhu et al. 2024's form) instead of θ = arctan(...).

    Returns
    -------
    ndarray, shape (..., 3)
        Δz [µm], θx [rad], θy [rad].
    """
    p = np.asarray(p, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise ParameterError(f"strokes must have a last axis of length 3, got shape {p.shape}")
    pose = p @ pose_matrix(l_mm, h_mm).T
    if not small_angle:
        pose[..., 1:] = np.arctan(pose[..., 1:])
    return pose


def pose_to_strokes(
    pose: np.ndarray, *, l_mm: float = L_MM, h_mm: float = H_MM, small_angle: bool = True
) -> np.ndarray:
    """Stage pose to actuator strokes (the inverse of :func:`strokes_to_pose`).

    Parameters
    ----------
    pose : array_like, shape (..., 3)
        Δz [µm], θx [rad], θy [rad].
    l_mm, h_mm : float
        Stage geometry [mm].
    small_angle : bool
        Treat the angles as tan θ (Zhu et al. 2024's form) instead of taking tan θ.

    Returns
    -------
    ndarray, shape (..., 3)
        p1 = Δz + h tanθy / 2, p2 = Δz - l tanθx / 2 - h tanθy / 2,
        p3 = Δz + l tanθx / 2 - h tanθy / 2 [µm].
    """
    q = np.array(pose, dtype=np.float64)
    if q.shape[-1:] != (3,):
        raise ParameterError(f"pose must have a last axis of length 3, got shape {q.shape}")
    if not small_angle:
        q[..., 1:] = np.tan(q[..., 1:])
    _check_geometry(l_mm, h_mm)
    lu, hu = 1e3 * l_mm, 1e3 * h_mm
    dz, tx, ty = q[..., 0], q[..., 1], q[..., 2]
    return np.stack(
        [
            dz + 0.5 * hu * ty,
            dz - 0.5 * lu * tx - 0.5 * hu * ty,
            dz + 0.5 * lu * tx - 0.5 * hu * ty,
        ],
        axis=-1,
    )
