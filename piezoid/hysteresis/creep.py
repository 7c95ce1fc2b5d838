"""Linear creep: a bank of first-order lags of the input with non-negative weights.

After a voltage step a piezo stack jumps most of the way at once and then keeps
drifting for seconds. piezoid models the drift as

    y_creep(k) = Σ_j c_j z_j(k),   τ_j z_j' + z_j = x   (ZOH-exact, one sample delay)
    z_j(k) = a_j z_j(k-1) + (1 - a_j) x(k-1),   a_j = exp(-T / τ_j)

added to the rate-independent hysteresis output, with time constants τ_j log-spaced
from about 10 ms to 10 s and weights ``c_j >= 0``. The lags start at rest at the first
input sample (``z_j(0) = x(0)``).

Why first-order lags of the input rather than Kuhnen's creep operator (a superposition
of creep elements driven by the hysteresis output): the lag columns depend only on the
drive, so they enter the same bounded linear least squares as the play operators (one
solve, no outer loop); non-negative weights keep the combined model monotone and its
inverse exact; and a log-spaced bank of lags approximates the logarithmic creep law
``1 + γ log10(t / τ0)`` of a piezo stack over the decades the bank spans, which a single
operator cannot. The lags see the input, not the hysteresis output: for a stack whose
creep grows with the hysteretic displacement the difference is second order (creep of a
few per cent of a loop a few per cent wide).

Because ``z_j(k)`` depends only on inputs before sample k, the inverse is solved exactly
sample by sample: the creep states are known from the drive already computed, so the
instantaneous part is the ordinary analytic PI inverse
(:func:`piezoid.hysteresis.pi.pi_creep_inverse`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid.errors import ParameterError

__all__ = [
    "CREEP_PER_DECADE",
    "CREEP_TAU_MAX_S",
    "CREEP_TAU_MIN_S",
    "CreepBank",
    "CreepChoice",
    "auto_time_constants",
    "choose_creep",
    "creep_lags",
    "lag_poles",
    "slow_content",
    "spaced_time_constants",
]

#: Shortest creep time constant [s]: faster drift belongs to the plant dynamics.
CREEP_TAU_MIN_S = 0.01
#: Longest creep time constant [s].
CREEP_TAU_MAX_S = 10.0
#: Time constants per decade of ``--creep auto``: neighbours 2.15x apart, so a single
#: lag between two of them is shared by both and still located by their weights.
CREEP_PER_DECADE = 3
#: A time constant needs the log to last this many times longer to be identified.
CREEP_LENGTH_FACTOR = 3.0
#: Shortest time constant in sample periods (the lag must be resolved by the sampling).
CREEP_MIN_SAMPLES = 5.0
#: :func:`slow_content` under which ``--creep auto`` leaves a lag out (the input never
#: holds or moves slowly on that time scale; the lag is then nearly a constant).
SLOW_CONTENT_MIN = 0.1
#: :func:`slow_content` at :data:`CREEP_CHECK_TAU_S` under which creep is reported as not
#: identifiable from the log.
CHECK_CONTENT_MIN = 0.2
#: The time scale on which an identification log must have slow content for creep to be
#: identifiable at all [s]: seconds-long drift is not seen on a log that only moves faster.
CREEP_CHECK_TAU_S = 0.1


def lag_poles(time_constants_s: np.ndarray, dt: float) -> np.ndarray:
    """Discrete lag poles ``a_j = exp(-T / τ_j)``."""
    if not (np.isfinite(dt) and dt > 0):
        raise ParameterError(f"sample period must be positive for the creep lags, got {dt}")
    return np.exp(-dt / np.asarray(time_constants_s, dtype=np.float64))


def creep_lags(
    x: np.ndarray, time_constants_s: np.ndarray, dt: float, out: np.ndarray | None = None
) -> np.ndarray:
    """Lag states ``z_j(k)`` of input ``x`` for each time constant, at rest at ``x(0)``.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Input (V for a forward model).
    time_constants_s : ndarray, shape (m,)
        τ_j [s].
    dt : float
        Sample period [s].
    out : ndarray, shape (n, m), optional
        Where to write the lags; best the transpose of a C-ordered (m, n) block, so each
        lag fills one contiguous row.

    Returns
    -------
    ndarray, shape (n, m)
        ``z_j(k)`` in the unit of x (``out`` when given).

    Notes
    -----
    All lags at once, in numpy (no scipy.signal, whose import costs about a second of a
    command's start-up): the samples are cut into blocks of :data:`LAG_BLOCK`; one
    matrix product gives every block's response from rest for every lag, the lag values
    at the block starts follow from a first-order recurrence over the blocks
    (:func:`_block_starts`), and each sample is its block's start value times ``a^t``
    plus the response. The same recurrence as the per-sample filter, summed in another
    order: equal to it to about 1e-13 of the input's size (measured against an
    extended-precision recursion: 6e-14 for τ = 10 s over 200 000 samples).
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    a = lag_poles(time_constants_s, dt)
    m, n = a.size, x.size
    if out is None:
        # one contiguous row per lag; the (n, m) result is its transpose (no copy)
        out = np.empty((m, n)).T
    elif out.shape != (n, m):
        raise ValueError(f"creep_lags: out has shape {out.shape}, expected {(n, m)}")
    if n == 0 or m == 0:
        return out
    # -ln a of the rounded poles, so a^t matches the per-sample recursion's powers of a
    with np.errstate(divide="ignore"):
        rho = -np.log(a)  # inf for a pole that underflowed to 0
    fast = rho * LAG_BLOCK > 0.25 * LAG_GROWTH
    if fast.any():
        # a lag far shorter than a sample period (only from a model run at another rate):
        # the per-sample filter, which has no range limits
        from scipy.signal import lfilter

        for j in np.flatnonzero(fast):
            out[:, j] = lfilter([0.0, 1.0 - a[j]], [1.0, -a[j]], x, zi=[x[0]])[0]
        if fast.all():
            return out
    slow = np.flatnonzero(~fast)
    z = _lags_blocked(x, a[slow], rho[slow])
    for k, j in enumerate(slow):
        out[:, j] = z[k]
    return out


#: Samples per block of :func:`creep_lags`.
LAG_BLOCK = 16
#: Largest exponent (natural log) of the scale factors ``a^-i`` in :func:`_block_starts`.
LAG_GROWTH = 200.0


def _lags_blocked(x: np.ndarray, a: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """The lags of :func:`creep_lags` as rows (m, n), for poles ``a = exp(-rho)``."""
    d, m, n = LAG_BLOCK, a.size, x.size
    nb = -(-n // d)
    xa = np.empty((nb, d + 1))
    flat = np.empty(nb * d)
    flat[:n] = x
    flat[n:] = x[-1]
    xa[:, :d] = flat.reshape(nb, d)
    # sample t of a block, from rest, responds to the block's inputs l < t with weight
    # (1 - a) a^(t-1-l); t = d is the next block's start
    expo = np.arange(d + 1)[None, :] - 1 - np.arange(d)[:, None]  # (d, d + 1)
    w = np.exp(-rho[:, None, None] * np.maximum(expo, 0)) * (1.0 - a)[:, None, None]
    w[:, expo < 0] = 0.0
    # lag values at the block starts: s(0) = x(0), s(i+1) = a^d s(i) + (block i's total)
    totals = xa[:, :d] @ w[:, :, d].T  # (nb, m)
    starts = _block_starts(np.ascontiguousarray(totals.T), d * rho, float(x[0]))
    # each lag: [block inputs | block start] @ [responses; a^t], written in place
    z = np.empty((m, nb * d))
    aug = np.empty((d + 1, d))
    for j in range(m):
        xa[:, d] = starts[j, :nb]
        aug[:d] = w[j, :, :d]
        aug[d] = np.exp(-rho[j] * np.arange(d))
        np.matmul(xa, aug, out=z[j].reshape(nb, d))
    return z[:, :n]


def _block_starts(v: np.ndarray, rho: np.ndarray, z0: float) -> np.ndarray:
    """``s(0) = z0``, ``s(i+1) = A s(i) + v[:, i]`` with ``A = exp(-rho)``, one row per pole.

    Closed form ``s(q) = A^q (s(0) + Σ_{l<q} A^-(l+1) v(l))`` by a cumulative sum, in
    stretches short enough that ``A^-q`` stays below ``exp(LAG_GROWTH)``.
    """
    m, nb = v.shape
    out = np.empty((m, nb + 1))
    out[:, 0] = z0
    span = int(max(1, min(nb, np.floor(LAG_GROWTH / max(float(rho.max()), 1e-300)))))
    q = np.arange(1, span + 1, dtype=np.float64)
    grow = np.exp(np.outer(rho, q))
    decay = np.exp(-np.outer(rho, q))
    prev = out[:, 0].copy()
    for s in range(0, nb, span):
        e = min(s + span, nb)
        blk = out[:, 1 + s : 1 + e]
        np.multiply(v[:, s:e], grow[:, : e - s], out=blk)
        np.cumsum(blk, axis=1, out=blk)
        blk += prev[:, None]
        blk *= decay[:, : e - s]
        prev = blk[:, -1].copy()
    return out


def auto_time_constants(duration_s: float, dt: float) -> np.ndarray:
    """Time constants of ``--creep auto`` for a log of this length and sample period.

    Log-spaced at :data:`CREEP_PER_DECADE` per decade from ``max(10 ms, 5 T)`` to
    ``min(10 s, duration / 3)``; empty when that range is empty (log too short).
    """
    lo = max(CREEP_TAU_MIN_S, CREEP_MIN_SAMPLES * dt)
    hi = min(CREEP_TAU_MAX_S, duration_s / CREEP_LENGTH_FACTOR)
    if not hi > lo:
        return np.zeros(0)
    n = int(np.ceil(np.log10(hi / lo) * CREEP_PER_DECADE)) + 1
    return np.geomspace(lo, hi, max(n, 2))


def spaced_time_constants(n: int, duration_s: float, dt: float) -> np.ndarray:
    """``n`` log-spaced time constants over the range :func:`auto_time_constants` uses."""
    if n < 1:
        raise ParameterError(f"--creep must be none, auto or a count >= 1, got {n}")
    lo = max(CREEP_TAU_MIN_S, CREEP_MIN_SAMPLES * dt)
    hi = max(min(CREEP_TAU_MAX_S, duration_s / CREEP_LENGTH_FACTOR), lo)
    return np.geomspace(lo, hi, n) if n > 1 else np.array([np.sqrt(lo * hi)])


def slow_content(x: np.ndarray, time_constants_s: np.ndarray, dt: float) -> np.ndarray:
    """Variance of the lag of ``x`` relative to the variance of ``x``, per time constant.

    ``Σ_f P(f) / (1 + (2π f τ)²) / Σ_f P(f)`` over the input's power spectrum (DC
    excluded): near 1 when the input moves slowly against τ, near 0 when it only moves
    fast (the lag is then a constant). A lag with time constant τ only differs from a
    constant, and so only shows drift, where the input changes on time scales of τ or
    longer.

    Returns
    -------
    ndarray, shape (m,)
        Fractions in [0, 1].
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    coef = np.fft.rfft(x - x.mean())[1:]
    spec = coef.real**2 + coef.imag**2
    total = float(spec.sum())
    tau = np.asarray(time_constants_s, dtype=np.float64)
    if total <= 0 or tau.size == 0:
        return np.zeros(tau.size)
    omega2 = (2 * np.pi * np.fft.rfftfreq(x.size, dt)[1:]) ** 2
    # |H(jω)|² = 1 / (1 + τ²ω²), formed in place (an m x n/2 array, three passes)
    gain = np.outer(tau**2, omega2)
    gain += 1.0
    np.reciprocal(gain, out=gain)
    return np.clip(gain @ spec / total, 0.0, 1.0)


@dataclass(frozen=True)
class CreepChoice:
    """Creep time constants chosen for a log, with the reason when creep is left out.

    Attributes
    ----------
    time_constants : ndarray, shape (m,)
        τ_j [s] to identify (empty: no creep).
    slow_content : float
        :func:`slow_content` of the input at :data:`CREEP_CHECK_TAU_S`.
    warning : str or None
        Why creep is not identifiable on this log, and what to fit it on.
    """

    time_constants: np.ndarray
    slow_content: float
    warning: str | None = None


def choose_creep(spec: str | int, x: np.ndarray, dt: float) -> CreepChoice:
    """Time constants for ``--creep none|auto|N`` on an identification input.

    ``auto`` takes :func:`auto_time_constants` for the log's length and sample period and
    keeps those with enough slow content (:data:`SLOW_CONTENT_MIN`); ``N`` takes N
    log-spaced ones over the same range. Either way, when the input has less than
    :data:`CHECK_CONTENT_MIN` of its variance on time scales of :data:`CREEP_CHECK_TAU_S`
    and longer (fast bursts, a fast sine) the drift cannot be told from rate effects:
    ``auto`` then fits no creep and both return a warning.

    Parameters
    ----------
    spec : "none", "auto" or int
    x : ndarray, shape (n,)
        Identification input.
    dt : float
        Sample period [s].
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    if spec == "none" or spec == 0:
        return CreepChoice(np.zeros(0), 0.0)
    duration = x.size * dt
    auto = auto_time_constants(duration, dt)
    content = slow_content(x, np.concatenate([[CREEP_CHECK_TAU_S], auto]), dt)
    check = float(content[0])
    if spec == "auto":
        taus = auto
        if taus.size == 0:
            return CreepChoice(
                taus,
                check,
                f"creep not fitted: the log lasts {duration:.3g} s, too short for time "
                f"constants of {CREEP_TAU_MIN_S * 1e3:.0f} ms and more; use a log of several "
                "seconds",
            )
        taus = taus[content[1:] >= SLOW_CONTENT_MIN]
    else:
        try:
            n = int(spec)
        except (TypeError, ValueError):
            raise ParameterError(f"--creep must be none, auto or a count, got {spec!r}") from None
        if auto.size == 0:
            raise ParameterError(
                f"--creep {n}: the log lasts {duration:.3g} s, too short for creep time "
                f"constants of {max(CREEP_TAU_MIN_S, CREEP_MIN_SAMPLES * dt):.3g} s and more "
                f"(they need {CREEP_LENGTH_FACTOR:g}x that length)"
            )
        taus = spaced_time_constants(n, duration, dt)
    warning = None
    if check < CHECK_CONTENT_MIN or taus.size == 0:
        warning = (
            f"creep is not identifiable from this log: only {100 * check:.0f} % of the "
            f"input's variance is slower than {CREEP_CHECK_TAU_S:g} s time scales "
            f"(fast bursts or sines); "
            + ("creep not fitted. " if spec == "auto" else "the creep weights are not creep. ")
            + "Fit creep on a slow log that holds or reverses over seconds (two-tone, steps)"
        )
        if spec == "auto":
            taus = np.zeros(0)
    return CreepChoice(taus, check, warning)


@dataclass(frozen=True)
class CreepBank:
    """Creep lags ``Σ c_j z_j`` added to a hysteresis model's output.

    Attributes
    ----------
    time_constants : ndarray, shape (m,)
        τ_j [s], increasing.
    weights : ndarray, shape (m,)
        c_j (unit of y per unit of x); non-negative in a forward model (an identified
        RDPI inverse has non-positive ones).
    """

    time_constants: np.ndarray
    weights: np.ndarray

    def lags(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Lag states, shape (n, m); see :func:`creep_lags`."""
        return creep_lags(x, self.time_constants, dt)

    def predict(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Creep output ``Σ c_j z_j(k)`` for input ``x`` sampled at ``dt`` [s]."""
        return self.weights @ self.lags(x, dt).T

    def dominant_time_constant(self) -> float:
        """The time constant carrying most weight [s], 0 when all weights are 0.

        Located between the bank's points: the weight-weighted geometric mean over the
        largest weight and its two neighbours (a single true lag between two bank
        points is shared by both).
        """
        w = np.abs(self.weights)
        if w.size == 0 or not w.any():
            return 0.0
        k = int(np.argmax(w))
        sl = slice(max(k - 1, 0), k + 2)
        ww, tt = w[sl], self.time_constants[sl]
        return float(np.exp(np.sum(ww * np.log(tt)) / np.sum(ww)))

    def to_params(self) -> dict[str, Any]:
        """JSON-ready parameters (``params.creep`` of a hysteresis-model artifact)."""
        return {
            "time_constants_s": self.time_constants.tolist(),
            "weights": self.weights.tolist(),
            "dominant_time_constant_s": self.dominant_time_constant(),
            "initial_state": "rest at the first input sample",
        }

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> CreepBank:
        """Rebuild from :meth:`to_params` output, checking shapes and signs."""
        try:
            tau = np.asarray(p["time_constants_s"], dtype=np.float64)
            w = np.asarray(p["weights"], dtype=np.float64)
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"creep parameters are incomplete or malformed: {exc}") from None
        if tau.ndim != 1 or tau.shape != w.shape:
            raise ParameterError("creep time_constants_s and weights must be equal-length lists")
        if (tau <= 0).any() or not np.isfinite(tau).all() or not np.isfinite(w).all():
            raise ParameterError("creep time constants must be positive and finite")
        return cls(tau, w)
