"""The per-sample steppers against the vectorised models: the RDPI rate clamp and the
exact per-sample inverse of a PI model with creep."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from piezoid.hysteresis.creep import CreepBank
from piezoid.hysteresis.mpi import MPIModel
from piezoid.hysteresis.pi import PIModel
from piezoid.hysteresis.rdpi import RDPIModel, input_rate
from piezoid.hysteresis.stepper import pi_creep_inverse_stepper, stepper

DT = 1e-4
#: The same arithmetic sample by sample and vectorised: only summation order differs.
ATOL = 1e-12


def _steps_and_sine(n: int = 3000) -> np.ndarray:
    """A 20 µm sine with fast steps (to 70 µm and to -5 µm) that exceed any fitted rate."""
    k = np.arange(n)
    x = 30.0 + 20.0 * np.sin(2 * np.pi * k / 600.0)
    x[n // 5 : n // 5 + 200] = 70.0
    x[n // 2 : n // 2 + 150] = -5.0
    x[4 * n // 5 :] += 3.0 * np.sin(k[4 * n // 5 :] / 3.0)
    return x


def _rdpi(max_rate: float | None, creep: CreepBank | None = None) -> RDPIModel:
    return RDPIModel(
        c0=0.7,
        c1=-1e-5,
        c2=2.4,
        d=np.array([-0.6, -0.15, -0.1, -0.05, -0.03, -0.02]),
        c3=2e-4,
        c4=1.3e-4,
        thresholds=5.0 * np.arange(6),
        initial_state=np.zeros(6),
        direction="inverse",
        creep=creep,
        max_rate=max_rate,
    )


def test_rdpi_stepper_applies_the_rate_clamp_as_predict() -> None:
    x = _steps_and_sine()
    max_rate = 3000.0  # µm/s: above the sine's 2100 µm/s, far below the steps'
    rate = input_rate(x, DT)
    assert np.count_nonzero(rate > max_rate) >= 6  # the clamp is active
    for creep in (None, CreepBank(np.array([0.02, 0.2]), np.array([-0.05, -0.1]))):
        m = _rdpi(max_rate, creep)
        step = stepper(m, DT)
        got = np.array([step(float(v)) for v in x])
        assert_allclose(got, m.predict(x, DT), rtol=0, atol=ATOL)
        # without the clamp the steps throw the operators' states: a different output
        free = _rdpi(None, creep).predict(x, DT)
        assert np.max(np.abs(got - free)) > 1.0


def test_pi_creep_inverse_stepper_equals_the_exact_inverse() -> None:
    x = _steps_and_sine()
    w = np.array([0.5, 0.2, 0.1, 0.08, -0.02, 0.05])
    creep = CreepBank(np.array([0.01, 0.1]), np.array([0.04, 0.07]))
    pi = PIModel(6.0 * np.arange(6), w, np.zeros(6), 1.5, -0.8, creep)
    y = pi.predict(x, DT)
    step = pi_creep_inverse_stepper(pi, DT)
    got = np.array([step(float(v)) for v in y])
    assert_allclose(got, pi.inverse_predict(y, DT), rtol=0, atol=ATOL)
    # and it is the inverse: the drive comes back (an identity over 3000 samples)
    assert_allclose(got, x, rtol=0, atol=1e-9)
    # through the dead zones of a modified PI the same stepper inverts the play part
    mpi = MPIModel(pi, 4.0 * np.arange(4), np.array([1.0, 0.8, 0.7, 0.6]), -0.2)
    z = mpi.predict(x, DT)
    step = pi_creep_inverse_stepper(pi, DT)
    got = np.array([step(float(v)) for v in mpi.s_prime(z)])
    assert_allclose(got, mpi.inverse_predict(z, DT), rtol=0, atol=ATOL)
