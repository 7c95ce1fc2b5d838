"""Classical Prandtl-Ishlinskii model: play operators, non-negative weights, analytic inverse.

``y = Σ_{i=0..n-1} w_i F_{r_i}[x - x_off] + b`` with ``r_0 = 0`` (so ``w_0`` is the
linear term) and thresholds equally spaced on [0, R). The PI + ISMC paper and Zhu et al. take
``R = max|x|``; piezoid takes R = half the input span, which is the same for an input
symmetric about zero and keeps every operator moving for a unipolar 0-150 V drive
(with ``R = max|x|`` the operators with r above half the span never move again after the
first loading).

Weights come from bounded least squares with ``w_i >= 0``, which keeps the model
monotone and its inverse well defined. The inverse is again a PI model
(Krejci-Kuhnen), computed in closed form by :meth:`PIModel.inverse`.

With a creep bank (:mod:`piezoid.hysteresis.creep`) the model adds ``Σ c_j z_j[x]``,
first-order lags of the input with ``c_j >= 0`` identified in the same bounded least
squares; the inverse is then no longer a PI operator but is still exact, solved sample by
sample (:meth:`PIModel.inverse_predict`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid.errors import FitError, ParameterError
from piezoid.hysteresis.creep import CreepBank, creep_lags, lag_poles
from piezoid.hysteresis.operators import count_runs, play
from piezoid.hysteresis.reduced_lsq import reduce_lstsq, reduce_lstsq_rows, solve_reduced

__all__ = [
    "PIModel",
    "equal_thresholds",
    "fit_pi",
    "initial_state",
    "pi_bounds",
    "pi_creep_inverse",
    "pi_design",
    "pi_inverse_params",
    "pi_unpack",
]


#: Lower bound of w0 relative to the mean slope span(y)/span(x): keeps the inverse defined.
W0_FLOOR = 1e-3


def equal_thresholds(x: np.ndarray, n: int) -> np.ndarray:
    """``n`` thresholds ``r_i = i R / n``, i = 0..n-1, with R half the span of ``x``."""
    if n < 1:
        raise ParameterError(f"number of operators must be >= 1, got {n}")
    half = 0.5 * float(np.max(x) - np.min(x))
    return half * np.arange(n) / n


def initial_state(
    x: np.ndarray, thresholds: np.ndarray, mode: str | np.ndarray = "zero"
) -> np.ndarray:
    """Initial play states: ``"zero"``, ``"periodic"`` or given values.

    ``periodic`` runs the input once from zero and starts from the state it ends in, so
    a periodic input starts on its steady loop.
    """
    r = np.asarray(thresholds, dtype=np.float64)
    if isinstance(mode, str):
        if mode == "zero":
            return np.zeros(r.size)
        if mode == "periodic":
            return play(x, r)[1]
        raise ParameterError(f"initial state must be zero, periodic or values, got {mode!r}")
    y0 = np.asarray(mode, dtype=np.float64).ravel()
    if y0.size != r.size:
        raise ParameterError(f"initial state needs {r.size} values, got {y0.size}")
    return y0


def pi_inverse_params(
    weights: np.ndarray, thresholds: np.ndarray, y0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weights, thresholds and initial states of the inverse PI operator.

    With ``W_i = Σ_{j<=i} w_j``: ``w'_0 = 1/w_0``, ``w'_i = -w_i / (W_i W_{i-1})``,
    ``r'_i = Σ_{j<=i} w_j (r_i - r_j)``, ``y0'_i = Σ_{j<=i} w_j y0_i + Σ_{j>i} w_j y0_j``.

    Raises
    ------
    ParameterError
        When a partial sum ``W_i`` is not positive (the loading curve is not
        increasing, so there is no inverse); the message names the weight.
    """
    w = np.asarray(weights, dtype=np.float64)
    r = np.asarray(thresholds, dtype=np.float64)
    y0 = np.asarray(y0, dtype=np.float64)
    if r[0] != 0.0 or (np.diff(r) <= 0).any():
        raise ParameterError("thresholds must start at 0 and increase")
    big_w = np.cumsum(w)
    if w[0] <= 0:
        raise ParameterError(f"not invertible: w0 = {w[0]:.6g} must be > 0")
    bad = np.flatnonzero(big_w <= 0)
    if bad.size:
        i = int(bad[0])
        raise ParameterError(
            f"not invertible: w0 + ... + w{i} = {big_w[i]:.6g} must be > 0 "
            f"(weight w{i} = {w[i]:.6g} makes the loading curve non-increasing)"
        )
    w_inv = np.empty_like(w)
    w_inv[0] = 1.0 / w[0]
    w_inv[1:] = -w[1:] / (big_w[1:] * big_w[:-1])
    r_inv = np.array([np.sum(w[: i + 1] * (r[i] - r[: i + 1])) for i in range(r.size)])
    tail = np.concatenate([np.cumsum((w * y0)[::-1])[::-1][1:], [0.0]])
    y0_inv = big_w * y0 + tail
    return w_inv, r_inv, y0_inv


def pi_creep_inverse(
    weights: np.ndarray,
    thresholds: np.ndarray,
    initial_state: np.ndarray,
    input_offset: float,
    output_offset: float,
    creep: CreepBank,
    y: np.ndarray,
    dt: float,
) -> np.ndarray:
    """Exact inverse of ``y = Σ w_i F_{r_i}[x - x_off] + b + Σ c_j z_j[x]``, per sample.

    At sample k the creep states ``z_j(k)`` follow from the inputs already found, so
    ``x(k)`` is the analytic PI inverse (Krejci-Kuhnen) of ``y(k) - b - c·z(k)``. At the
    first sample the lags are at rest at ``x(0)`` itself, so there the linear weight is
    ``w_0 + Σ c_j``.

    Parameters
    ----------
    weights, thresholds, initial_state : ndarray, shape (n,)
        The PI part (see :class:`piezoid.hysteresis.pi.PIModel`).
    input_offset, output_offset : float
        x_off and b.
    creep : CreepBank
        Non-negative weights.
    y : ndarray, shape (N,)
        Desired output.
    dt : float
        Sample period [s].

    Returns
    -------
    ndarray, shape (N,)
        The input x.
    """
    w = np.asarray(weights, dtype=np.float64)
    r = np.asarray(thresholds, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64).ravel()
    x = np.empty_like(y)
    if y.size == 0:
        return x
    c = np.asarray(creep.weights, dtype=np.float64)
    a = lag_poles(creep.time_constants, dt)
    # first sample: creep at rest at x(0), so x(0) solves a PI with w0 + Σc
    w_first = w.copy()
    w_first[0] += float(c.sum())
    wi, ri, si = pi_inverse_params(w_first, r, initial_state)
    v0 = y[0] - output_offset - float(c.sum()) * input_offset
    s = np.minimum(np.maximum(si, v0 - ri), v0 + ri)
    x[0] = float(s @ wi) + input_offset
    # forward play states after sample 0, then the inverse of the PI part alone
    p0 = np.minimum(np.maximum(initial_state, x[0] - input_offset - r), x[0] - input_offset + r)
    wi, ri, s = pi_inverse_params(w, r, p0)
    z = np.full(a.size, x[0])
    one_minus_a = 1.0 - a
    yc = y - output_offset
    for k in range(1, y.size):
        z = a * z + one_minus_a * x[k - 1]
        v = yc[k] - float(c @ z)
        s = np.minimum(np.maximum(s, v - ri), v + ri)
        x[k] = float(s @ wi) + input_offset
    return x


@dataclass(frozen=True)
class PIModel:
    """A PI operator ``y = Σ w_i F_{r_i}[x - input_offset] + output_offset``.

    Attributes
    ----------
    thresholds : ndarray, shape (n,)
        ``r_0 = 0 < r_1 < ...`` (unit of x).
    weights : ndarray, shape (n,)
        Operator weights (unit of y per unit of x).
    initial_state : ndarray, shape (n,)
        Play states before the first sample (unit of x).
    input_offset, output_offset : float
        Shifts of the input and the output.
    creep : CreepBank, optional
        Creep lags of the input added to the output (None: no creep).
    """

    thresholds: np.ndarray
    weights: np.ndarray
    initial_state: np.ndarray
    input_offset: float = 0.0
    output_offset: float = 0.0
    creep: CreepBank | None = None

    def __call__(
        self, x: np.ndarray, y0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Output of the PI part for input ``x`` and the final play states (no creep)."""
        state = self.initial_state if y0 is None else y0
        f, final = play(np.asarray(x, dtype=np.float64) - self.input_offset, self.thresholds, state)
        return f @ self.weights + self.output_offset, final

    def _need_dt(self, dt: float | None) -> float:
        if dt is None:
            raise ParameterError("a PI model with creep needs the sample period dt")
        return float(dt)

    def predict(self, x: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Output for input ``x`` sampled at ``dt`` [s] (needed only with creep)."""
        out = self(x)[0]
        if self.creep is not None:
            out = out + self.creep.predict(x, self._need_dt(dt))
        return out

    def inverse_predict(self, y: np.ndarray, dt: float | None = None) -> np.ndarray:
        """The input that gives output ``y``: exact, with or without creep."""
        if self.creep is None:
            return self.inverse().predict(y)
        return pi_creep_inverse(
            self.weights,
            self.thresholds,
            self.initial_state,
            self.input_offset,
            self.output_offset,
            self.creep,
            y,
            self._need_dt(dt),
        )

    def inverse(self) -> PIModel:
        """The analytic inverse of the PI part: ``inverse()(self(x)) == x`` without creep.

        With creep use :meth:`inverse_predict` (the inverse is then not a PI operator).
        """
        w_inv, r_inv, y0_inv = pi_inverse_params(self.weights, self.thresholds, self.initial_state)
        return PIModel(
            thresholds=r_inv,
            weights=w_inv,
            initial_state=y0_inv,
            input_offset=self.output_offset,
            output_offset=self.input_offset,
        )

    def to_params(self) -> dict[str, Any]:
        """JSON-ready parameters (the ``params`` of a hysteresis-model artifact)."""
        out: dict[str, Any] = {
            "thresholds": self.thresholds.tolist(),
            "weights": self.weights.tolist(),
            "initial_state": self.initial_state.tolist(),
            "input_offset": self.input_offset,
            "output_offset": self.output_offset,
        }
        if self.creep is not None:
            out["creep"] = self.creep.to_params()
        return out

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> PIModel:
        """Rebuild from :meth:`to_params` output, checking shapes."""
        try:
            r = np.asarray(p["thresholds"], dtype=np.float64)
            w = np.asarray(p["weights"], dtype=np.float64)
            y0 = np.asarray(p["initial_state"], dtype=np.float64)
            creep = CreepBank.from_params(p["creep"]) if p.get("creep") is not None else None
            m = cls(r, w, y0, float(p["input_offset"]), float(p["output_offset"]), creep)
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"PI parameters are incomplete or malformed: {exc}") from None
        if not (r.ndim == w.ndim == y0.ndim == 1 and r.size == w.size == y0.size > 0):
            raise ParameterError(
                "PI thresholds, weights and initial_state must be equal-length lists"
            )
        if (r < 0).any():
            raise ParameterError("PI thresholds must be >= 0")
        if creep is not None and (creep.weights < 0).any():
            raise ParameterError("PI creep weights must be >= 0")
        return m


def check_identifiable(x: np.ndarray, n_operators: int, what: str = "input") -> None:
    """Refuse fits that the data cannot support: no reversal, too few distinct levels."""
    if x.size == 0:
        raise FitError("empty training range: no samples to fit")
    if count_runs(x) < 2:
        raise FitError(f"the {what} never reverses: there is no hysteresis loop to fit")
    levels = np.unique(x).size
    if n_operators > levels:
        raise FitError(
            f"{n_operators} operators but the {what} has only {levels} distinct levels; "
            "use fewer operators"
        )


@dataclass(frozen=True)
class PIFit:
    """Result of :func:`fit_pi`.

    Attributes
    ----------
    model : PIModel
    residual_rms : float
        RMS of the training residual (unit of y).
    fitted : ndarray, shape (n,), optional
        The model's output on the training input (unit of y).
    """

    model: PIModel
    residual_rms: float
    fitted: np.ndarray | None = None


def pi_design(
    x: np.ndarray,
    thresholds: np.ndarray,
    y0: np.ndarray,
    creep_time_constants: np.ndarray | None = None,
    dt: float | None = None,
) -> np.ndarray:
    """Regressors of the PI least squares: play outputs, creep lags, then a ones column.

    Returns
    -------
    ndarray, shape (n, n_operators + n_creep + 1)
    """
    f, _ = play(x, thresholds, y0)
    m = 0 if creep_time_constants is None else len(creep_time_constants)
    if m and dt is None:
        raise ParameterError("creep lags need the sample period dt")
    n_op = f.shape[1]
    a = np.empty((x.size, n_op + m + 1))
    a[:, :n_op] = f
    if m:
        a[:, n_op : n_op + m] = creep_lags(x, np.asarray(creep_time_constants, float), dt)
    a[:, -1] = 1.0
    return a


def pi_bounds(x: np.ndarray, y: np.ndarray, n_columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of :func:`pi_design`'s coefficients: weights >= 0 (w0 above a floor), free offset."""
    lb = np.zeros(n_columns)
    lb[-1] = -np.inf
    # the linear term keeps a small positive weight so the inverse exists
    lb[0] = W0_FLOOR * float(np.ptp(y)) / max(float(np.ptp(x)), np.finfo(float).tiny)
    return lb, np.full(n_columns, np.inf)


def pi_unpack(
    theta: np.ndarray, thresholds: np.ndarray, y0: np.ndarray, creep_time_constants: np.ndarray
) -> PIModel:
    """The model of a coefficient vector laid out as :func:`pi_design`'s columns."""
    n = thresholds.size
    m = len(creep_time_constants)
    creep = CreepBank(np.asarray(creep_time_constants, float), theta[n : n + m]) if m else None
    return PIModel(
        thresholds=thresholds,
        weights=theta[:n],
        initial_state=y0,
        output_offset=float(theta[-1]),
        creep=creep,
    )


def fit_pi(
    x: np.ndarray,
    y: np.ndarray,
    *,
    n_operators: int = 10,
    initial: str | np.ndarray = "zero",
    creep_time_constants: np.ndarray | None = None,
    dt: float | None = None,
) -> PIFit:
    """Fit a classical PI model by least squares with non-negative weights.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Input (V for a forward model).
    y : ndarray, shape (n,)
        Output (µm for a forward model).
    n_operators : int
        Number of play operators including the linear one (r = 0).
    initial : {"zero", "periodic"} or ndarray
        Initial play states.
    creep_time_constants : ndarray, optional
        τ_j [s] of a creep bank identified jointly (non-negative weights); None or
        empty for none.
    dt : float, optional
        Sample period [s]; required with creep.

    Returns
    -------
    PIFit
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    check_identifiable(x, n_operators)
    r = equal_thresholds(x, n_operators)
    y0 = initial_state(x, r, initial)
    taus = np.zeros(0) if creep_time_constants is None else np.asarray(creep_time_constants, float)
    if taus.size:
        if dt is None:
            raise ParameterError("creep lags need the sample period dt")
        # the lags stay one contiguous row each: the Gram matrix is assembled by blocks,
        # so they are never copied into the columns of a wider design matrix
        # (the play outputs as they come, the ones column as the last row after the lags)
        f, _ = play(x, r, y0)
        m = taus.size
        rows = np.empty((m + 1, x.size))
        creep_lags(x, taus, dt, out=rows[:m].T)
        rows[m] = 1.0
        lb, ub = pi_bounds(x, y, r.size + m + 1)
        red, _ = reduce_lstsq_rows(f, rows, r.size, y)
        theta = solve_reduced(red, lb, ub)
        fitted = f @ theta[: r.size] + theta[r.size :] @ rows
    else:
        a = pi_design(x, r, y0)
        lb, ub = pi_bounds(x, y, a.shape[1])
        theta = solve_reduced(reduce_lstsq(a, y), lb, ub)
        fitted = a @ theta
    rms = float(np.sqrt(np.mean((fitted - y) ** 2)))
    return PIFit(model=pi_unpack(theta, r, y0, taus), residual_rms=rms, fitted=fitted)
