"""Integrating (type-1) plants: checks, velocity constant, sensor filter, velocity feedforward.

A walking (inchworm) piezo drive turns its input voltage into a stepping frequency, so
the stage's velocity, not its position, follows the voltage: the plant from volts to
micrometres has one pole at s = 0 (Li et al., Mech. Syst. Signal Process. 2019, 128,
141-152, Eq. 9 and 11). Such a plant has no finite DC gain; what characterises it is the
velocity constant

    Kv = lim_{s->0} s G(s)   [µm/s per V]

and the hybrid controller of that paper adds to the feedback a velocity feedforward
``u_ff = kf ẋd`` with ``kf = 1 / Kv`` [V per µm/s], which makes the plant follow the
reference velocity without a steady following error. The sensor is read through a
low-pass filter (100 Hz in the paper), which sits in the feedback path and must be part of
every stability and margin check.
"""

from __future__ import annotations

import numpy as np

from piezoid.errors import FitError, ParameterError

__all__ = [
    "check_drive_around_zero",
    "check_type1",
    "feedforward_residual",
    "integrator_count",
    "is_type1",
    "sensor_lowpass",
    "velocity_constant",
    "velocity_feedforward_gain",
    "velocity_lag",
    "velocity_step_peak_accel",
    "with_exact_integrator",
]

#: A pole counts as an integrator when |p| is below this fraction of the largest |p| (the
#: rule of the plant artifact's ``integrator`` flag): a fitted walking-stage model puts its
#: integrator at some -1e-7 rad/s, not exactly at 0.
INTEGRATOR_REL_TOL = 1e-6


def _poles(den: list[float] | np.ndarray) -> np.ndarray:
    d = np.trim_zeros(np.asarray(den, dtype=np.float64), "f")
    return np.roots(d) if d.size > 1 else np.array([], dtype=complex)


def integrator_count(den: list[float] | np.ndarray) -> int:
    """Number of poles at s = 0: exact zeros, or |p| below 1e-6 of the largest |p|."""
    d = np.trim_zeros(np.asarray(den, dtype=np.float64), "f")
    if d.size == 0 or not np.all(np.isfinite(d)):
        raise ParameterError("plant denominator must be finite and non-empty")
    n_exact = d.size - 1 - np.flatnonzero(d)[-1]
    d = d[: d.size - n_exact]
    p = _poles(d)
    if p.size == 0:
        return int(n_exact)
    big = max(float(np.max(np.abs(p))), 1e-300)
    return int(n_exact + np.count_nonzero(np.abs(p) < INTEGRATOR_REL_TOL * big))


def with_exact_integrator(den: list[float] | np.ndarray) -> list[float]:
    """The denominator with its near-zero constant term set to 0 (one exact integrator)."""
    d = np.trim_zeros(np.asarray(den, dtype=np.float64), "f")
    if integrator_count(d) != 1:
        raise ParameterError("with_exact_integrator needs a plant with one integrator")
    return [*d[:-1].tolist(), 0.0]


def is_type1(den: list[float] | np.ndarray) -> bool:
    """Whether the plant has exactly one integrator."""
    return integrator_count(den) == 1


def check_type1(num: list[float] | np.ndarray, den: list[float] | np.ndarray) -> None:
    """Refuse what a type-1 design cannot handle: two or more integrators, RHP poles.

    Raises
    ------
    FitError
        Naming the offending pole.
    """
    n_int = integrator_count(den)
    if n_int != 1:
        raise FitError(f"a type-1 design needs exactly one pole at s = 0; the plant has {n_int}")
    d = np.trim_zeros(np.asarray(den, dtype=np.float64), "f")[:-1]
    other = _poles(d)
    bad = other[other.real >= 0]
    if bad.size:
        p = bad[np.argmax(bad.real)]
        raise FitError(
            f"the plant has an integrator and a right-half-plane pole at "
            f"{p.real:.4g}{p.imag:+.4g}j rad/s: refused (an unstable plant is not a walking "
            "stage; refit it with the stabilised fit)"
        )
    if velocity_constant(num, den) <= 0:
        raise FitError("the plant's velocity constant Kv = lim s G(s) must be positive")


def check_drive_around_zero(v_range: tuple[float, float]) -> None:
    """Refuse a drive range [V] that does not straddle 0 V (a walking drive moves both ways).

    Raises
    ------
    ParameterError
        Naming the range and the options that set it.
    """
    if not v_range[0] < 0 < v_range[1]:
        raise ParameterError(
            f"a type-1 (walking) plant needs a drive range around 0 V to move both ways, "
            f"got {v_range[0]:g}..{v_range[1]:g} V; pass e.g. --vmin -10 --vmax 10"
        )


def velocity_constant(num: list[float] | np.ndarray, den: list[float] | np.ndarray) -> float:
    """Kv = lim_{s->0} s G(s) [output units/s per input unit] of a plant with one integrator."""
    n = np.asarray(num, dtype=np.float64)
    d = np.trim_zeros(np.asarray(den, dtype=np.float64), "f")
    if integrator_count(d) != 1:
        raise ParameterError("the velocity constant is defined for one integrator only")
    return float(n[-1] / d[-2])


def velocity_lag(num: list[float] | np.ndarray, den: list[float] | np.ndarray) -> float:
    """τv [s]: the first-order lag of the velocity behind the drive, ``s G(s) / Kv ≈ 1 - τv s``.

    From the Taylor expansion at s = 0 of ``s G(s) = n(s) / d(s)``: ``τv = d1/d0 - n1/n0``
    with d the denominator without its integrator.
    """
    n = np.asarray(num, dtype=np.float64)
    d = np.trim_zeros(np.asarray(den, dtype=np.float64), "f")[:-1]
    n1 = n[-2] if n.size > 1 else 0.0
    d1 = d[-2] if d.size > 1 else 0.0
    return float(d1 / d[-1] - n1 / n[-1])


def feedforward_residual(num: list[float] | np.ndarray, den: list[float] | np.ndarray) -> float:
    """c2 [s²]: following error per unit reference acceleration left by ``kf (ẋd + τv ẍd)``.

    With that feedforward the position error is ``(1 - P(s)(1 + τv s)) x_d`` with
    ``P = s G(s) / Kv``, whose Taylor expansion starts at ``c2 s²``: during a move
    accelerating at a the stage trails (or leads) by about ``|c2| a``.
    """
    n = np.asarray(num, dtype=np.float64)
    d = np.trim_zeros(np.asarray(den, dtype=np.float64), "f")[:-1]
    # Taylor coefficients of n/d at s = 0 up to s², from the constant term upwards
    nn = np.zeros(3)
    dd = np.zeros(3)
    nn[: min(3, n.size)] = n[::-1][:3]
    dd[: min(3, d.size)] = d[::-1][:3]
    p0 = nn[0] / dd[0]
    p1 = (nn[1] - p0 * dd[1]) / dd[0]
    p2 = (nn[2] - p0 * dd[2] - p1 * dd[1]) / dd[0]
    p1, p2 = p1 / p0, p2 / p0  # normalised: P = 1 + p1 s + p2 s² + ...
    tau = -p1
    return float(-(p2 + tau * p1))


def velocity_feedforward_gain(num: list[float], den: list[float]) -> float:
    """kf = 1 / Kv [V per µm/s]: the drive that holds the reference velocity."""
    return 1.0 / velocity_constant(num, den)


def sensor_lowpass(cutoff_hz: float) -> tuple[list[float], list[float]]:
    """First-order sensor low-pass ``1 / (s / ωc + 1)``, ωc = 2π·cutoff [rad/s]."""
    if not (np.isfinite(cutoff_hz) and cutoff_hz > 0):
        raise ParameterError(
            f"--sensor-lowpass must be a positive frequency in Hz, got {cutoff_hz}"
        )
    return [1.0], [1.0 / (2 * np.pi * cutoff_hz), 1.0]


def velocity_step_peak_accel(num: list[float], den: list[float]) -> float:
    """Peak acceleration [µm/s² per V] of the stage after a 1 V step of the drive.

    The velocity responds to the drive through ``P(s) = s G(s)``; the acceleration after a
    unit step is P's impulse response, whose peak is returned (computed on a time grid of
    a fiftieth of the fastest pole's time constant, over ten of the slowest).
    """
    from scipy.signal import impulse

    n = np.asarray(num, dtype=np.float64)
    d = np.trim_zeros(np.asarray(den, dtype=np.float64), "f")[:-1]
    p = np.abs(_poles(d))
    p = p[p > 0]
    if p.size == 0:
        # a pure integrator: the velocity jumps, no finite acceleration limit
        raise FitError("a pure integrator has no finite acceleration limit; pass --max-accel")
    t = np.arange(0.0, 10.0 / p.min(), 1.0 / (50.0 * p.max()))
    _, h = impulse((n, d), T=t)
    return float(np.max(np.abs(h)))
