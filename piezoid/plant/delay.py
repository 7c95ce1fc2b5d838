"""Dead time in sampled simulation and analysis: whole samples plus a fractional part.

A plant ``G(s)·e^(-sτ)`` driven through a zero-order hold at period T sees, over the
sample interval ``[kT, (k+1)T)``, the held input of sample ``k - d - 1`` for the first
``φT`` and of sample ``k - d`` for the rest, where ``τ = (d + φ) T``, d a whole number
of samples and ``0 <= φ < 1``. The exact sampled plant (Franklin, Powell and Workman,
*Digital Control of Dynamic Systems*, the modified z-transform) is therefore

    x[k+1] = Φ x[k] + Γ0 u[k-d] + Γ1 u[k-d-1],    y[k] = C x[k]

with ``Φ = e^(AT)``, ``Γ0 = ∫_0^((1-φ)T) e^(Aσ) dσ B`` and
``Γ1 = e^(A(1-φ)T) ∫_0^(φT) e^(Aσ) dσ B``; ``Γ0 + Γ1`` is the ordinary ZOH input matrix.
No approximation is made: the fractional part is not a Padé or interpolation filter.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from piezoid.errors import ParameterError

__all__ = ["DelayedPlant", "sampled_delayed_tf", "split_delay"]


def split_delay(tau: float, ts: float) -> tuple[int, float]:
    """``τ = (d + φ)·ts``: whole samples d and the fraction φ in [0, 1) of a sample.

    Raises
    ------
    ParameterError
        A negative or non-finite delay, or a non-positive sample period.
    """
    if not (np.isfinite(tau) and tau >= 0):
        raise ParameterError(f"delay must be a finite number >= 0 s, got {tau}")
    if not (np.isfinite(ts) and ts > 0):
        raise ParameterError(f"sample period must be positive, got {ts}")
    q = tau / ts
    d = int(np.floor(q + 1e-9))
    phi = max(0.0, q - d)
    return d, (0.0 if phi < 1e-9 else phi)


def _int_expm(a: np.ndarray, b: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^(At), ∫_0^t e^(Aσ) dσ B)`` from one matrix exponential."""
    from scipy.linalg import expm

    n, m = a.shape[0], b.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a * t
    big[:n, n:] = b * t
    e = expm(big)
    return e[:n, :n], e[:n, n:]


class DelayedPlant:
    """The exact ZOH sampling of ``num/den · e^(-sτ)``, stepped one sample at a time.

    Parameters
    ----------
    num, den : sequence of float
        The rational part, descending powers of s (s in rad/s); strictly proper or proper.
    ts : float
        Sample period [s].
    tau : float
        Dead time [s].

    Attributes
    ----------
    a, b0, b1, c : ndarray
        Φ, Γ0, Γ1 and C of the module docstring.
    d_feed : float
        Direct feedthrough of the rational part (applied to the delayed input).
    samples, fraction : int, float
        d and φ.
    """

    def __init__(self, num: Any, den: Any, ts: float, tau: float) -> None:
        from scipy.signal import tf2ss

        self.samples, self.fraction = split_delay(tau, ts)
        a, b, c, d = tf2ss(np.asarray(num, float), np.asarray(den, float))
        phi_full, _ = _int_expm(a, b, ts)
        e_rest, g_rest = _int_expm(a, b, (1.0 - self.fraction) * ts)
        _, g_frac = _int_expm(a, b, self.fraction * ts)
        self.a = phi_full
        self.b0 = g_rest[:, 0]
        self.b1 = (e_rest @ g_frac)[:, 0]
        self.c = c[0]
        self.d_feed = float(d[0, 0])
        self._fifo: deque[float] = deque([0.0] * (self.samples + 2), maxlen=self.samples + 2)

    def reset(self, u0: float = 0.0) -> None:
        """Fill the delay line with ``u0`` (the input held before the start)."""
        self._fifo = deque([u0] * (self.samples + 2), maxlen=self.samples + 2)

    def step(self, x: np.ndarray, u: float) -> np.ndarray:
        """The next state from state ``x`` when ``u`` is applied now (held for a sample)."""
        self._fifo.append(u)
        return self.a @ x + self.b0 * self._fifo[-1 - self.samples] + self.b1 * self._fifo[0]

    def as_state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C, D) of the whole sampled plant, the delay line as extra states."""
        n, d = self.a.shape[0], self.samples
        m = n + d + 1  # plant states, then u[k-1] .. u[k-d-1]
        a = np.zeros((m, m))
        b = np.zeros(m)
        a[:n, :n] = self.a
        if d == 0:
            b[:n] = self.b0
        else:
            a[:n, n + d - 1] = self.b0  # u[k-d]
        a[:n, n + d] = self.b1  # u[k-d-1]
        b[n] = 1.0
        for k in range(d):
            a[n + k + 1, n + k] = 1.0
        c = np.concatenate([self.c, np.zeros(d + 1)])
        return a, b[:, None], c[None, :], np.zeros((1, 1))


def sampled_delayed_tf(num: Any, den: Any, ts: float, tau: float) -> Any:
    """``num/den · e^(-sτ)`` sampled exactly by ZOH, as a discrete ``control.TransferFunction``.

    Only for a strictly proper rational part (a proper one's feedthrough is dropped).
    """
    import warnings

    import control
    from scipy.signal import BadCoefficients

    dp = DelayedPlant(num, den, ts, tau)
    with warnings.catch_warnings():
        # the delay's leading zero coefficients of the numerator are exact, not rounding
        warnings.simplefilter("ignore", BadCoefficients)
        return control.ss2tf(control.ss(*dp.as_state_space(), ts))
