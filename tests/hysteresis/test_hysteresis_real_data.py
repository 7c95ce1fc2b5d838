"""The measured actuator in tests/data/real (MIT licence, see its LICENSE)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shared_path

from piezoid.data import read_log
from piezoid.hysteresis.mpi import fit_mpi
from piezoid.hysteresis.pi import fit_pi
from piezoid.metrics import fit_metrics


@pytest.fixture(scope="module")
def split():
    log = read_log(shared_path("data", "real", "smarthys-piezo-150V-1Hz", "piezo_150V_1Hz.csv"))
    start = int(np.argmax(log.u != 0))  # the sine starts at t = 3.26 s
    cut = start + round(3.0 / log.dt)  # three 1 Hz cycles
    return log, start, cut


def _held_out_rmse_pct(predict, log, start, cut):
    y_model = predict(log.u[start:])[cut - start :]
    m = fit_metrics(log.y[cut:], y_model)
    return 100 * m["rmse"] / np.ptp(log.y)


def test_pi_and_mpi_on_measured_actuator(split):
    log, start, cut = split
    pi = fit_pi(log.u[start:cut], log.y[start:cut]).model
    mpi = fit_mpi(log.u[start:cut], log.y[start:cut]).model
    pi_pct = _held_out_rmse_pct(pi.predict, log, start, cut)
    mpi_pct = _held_out_rmse_pct(mpi.predict, log, start, cut)
    assert pi_pct <= 0.6  # issue 3: a plain 10-operator PI reaches about 0.4 %
    assert mpi_pct <= pi_pct


def test_tdnn_on_measured_actuator(split):
    from piezoid.hysteresis.tdnn import fit_tdnn

    log, start, cut = split
    plain, _ = fit_tdnn(log.u[start:cut], log.y[start:cut])
    memory, _ = fit_tdnn(log.u[start:cut], log.y[start:cut], memory_operators=6)
    plain_pct = _held_out_rmse_pct(plain.predict, log, start, cut)
    memory_pct = _held_out_rmse_pct(memory.predict, log, start, cut)
    # measured: 0.49 % and 0.33 % of the span (PI: 0.39 %); bounds leave room for BLAS rounding
    assert plain_pct <= 1.0
    assert memory_pct <= 0.6
