"""Butterworth pole patterns used for pole matching (Zhu et al. 2024, Eq. 13 and 28).

The n-th order pattern places n poles evenly on a half circle of radius ωb in the
left half plane: pairs at damping ξ_k = cos(θ_k) and, for odd n, a real pole at -ωb.
For n = 6 the dampings are cos 15°, cos 45°, cos 75°; for n = 5 the real pole and
cos 36°, cos 72°.
"""

from __future__ import annotations

import numpy as np

from piezoid.errors import ParameterError

__all__ = ["pattern_dampings", "pattern_poles", "pattern_polynomial"]


def pattern_dampings(order: int) -> list[float]:
    """Damping ratios of the conjugate pairs of the order-n pattern."""
    if order < 1:
        raise ParameterError(f"pattern order must be >= 1, got {order}")
    step = 180.0 / order
    # pair angles from the negative real axis: step/2, 3 step/2, ... for even n,
    # step, 2 step, ... for odd n
    first = step / 2 if order % 2 == 0 else step
    angles = np.arange(first, 90.0 - 1e-9, step)
    return [float(np.cos(np.radians(a))) for a in angles]


def pattern_poles(order: int, omega_b: float) -> np.ndarray:
    """The poles of the pattern [rad/s]."""
    if not omega_b > 0:
        raise ParameterError(f"omega_b must be positive, got {omega_b}")
    poles: list[complex] = []
    for xi in pattern_dampings(order):
        wd = omega_b * np.sqrt(1 - xi**2)
        poles += [complex(-xi * omega_b, wd), complex(-xi * omega_b, -wd)]
    if order % 2:
        poles.append(complex(-omega_b, 0.0))
    return np.array(poles)


def pattern_polynomial(order: int, omega_b: float) -> np.ndarray:
    """Monic characteristic polynomial (descending powers of s) of the pattern."""
    poly = np.array([1.0])
    for xi in pattern_dampings(order):
        poly = np.polymul(poly, [1.0, 2 * xi * omega_b, omega_b**2])
    if order % 2:
        poly = np.polymul(poly, [1.0, omega_b])
    return poly
