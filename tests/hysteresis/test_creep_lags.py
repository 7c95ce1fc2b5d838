"""The blocked numpy creep lags against the per-sample recursion (issue 14, speed)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO

from piezoid.hysteresis import creep
from piezoid.hysteresis.creep import creep_lags


def _recursion(x: np.ndarray, taus: np.ndarray, dt: float) -> np.ndarray:
    """z(0) = x(0), z(k) = a z(k-1) + (1 - a) x(k-1), in extended precision."""
    a = np.exp(-dt / taus).astype(np.longdouble)
    xl = x.astype(np.longdouble)
    z = np.empty((x.size, taus.size), dtype=np.longdouble)
    z[0] = xl[0]
    for k in range(1, x.size):
        z[k] = a * z[k - 1] + (1 - a) * xl[k - 1]
    return z.astype(np.float64)


@pytest.mark.parametrize("n", [1, 2, 15, 16, 17, 1000, 12345])
def test_blocked_lags_equal_the_recursion(n):
    rng = np.random.default_rng(n)
    x = 75 + 70 * np.sin(0.003 * np.arange(n)) + rng.standard_normal(n)
    # from 5 samples to far longer than the log; 0.2 ms sample period
    taus = np.array([1e-3, 0.01, 0.3, 10.0, 1e4])
    z = creep_lags(x, taus, 2e-4)
    # the same recurrence summed blockwise: about 1e-13 of the input's size
    np.testing.assert_allclose(z, _recursion(x, taus, 2e-4), rtol=0, atol=1e-13 * 150)


def test_lags_shorter_than_a_sample_and_out_layout():
    x = np.random.default_rng(3).uniform(0, 100, 3000)
    taus = np.array([1e-6, 0.05, 2e-5])  # the first and last: far below the 1 ms period
    out = np.empty((taus.size + 1, x.size))
    got = creep_lags(x, taus, 1e-3, out=out[:-1].T)
    assert got.base is out or np.shares_memory(got, out)
    np.testing.assert_allclose(out[:-1].T, _recursion(x, taus, 1e-3), rtol=0, atol=1e-11)


def test_block_length_does_not_change_the_lags(monkeypatch):
    x = np.random.default_rng(4).uniform(0, 100, 2000)
    taus = np.array([0.004, 0.08, 1.0])
    ref = creep_lags(x, taus, 2e-4)
    for block in (1, 3, 64):
        monkeypatch.setattr(creep, "LAG_BLOCK", block)
        np.testing.assert_allclose(creep_lags(x, taus, 2e-4), ref, rtol=0, atol=1e-11)


def test_creep_fit_needs_no_scipy_signal():
    # scipy.signal costs about a second of start-up: --creep auto does without it
    code = (
        "import sys; from piezoid.hysteresis.fitting import fit_log; "
        "from piezoid.data import read_log; "
        "log = read_log('datasets/stack-a/ident_two_tone.csv'); "
        "[fit_log(log, m, creep='auto') for m in ('pi', 'mpi', 'rdpi')]; "
        "print('scipy.signal' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "False"
