"""Classical Prandtl-Ishlinskii model: play operators, non-negative weights, analytic inverse.

``y = Σ_{i=0..n-1} w_i F_{r_i}[x - x_off] + b`` with ``r_0 = 0`` (so ``w_0`` is the
linear term) and thresholds equally spaced on [0, R). Seed 001 and DESIGN.md take
``R = max|x|``; piezoid takes R = half the input span, which is the same for an input
symmetric about zero and keeps every operator moving for a unipolar 0-150 V drive
(with ``R = max|x|`` the operators with r above half the span never move again after the
first loading).

Weights come from bounded least squares with ``w_i >= 0``, which keeps the model
monotone and its inverse well defined. The inverse is again a PI model
(Krejci-Kuhnen), computed in closed form by :meth:`PIModel.inverse`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid.errors import FitError, ParameterError
from piezoid.hysteresis._lsq import bounded_lstsq
from piezoid.hysteresis.operators import count_runs, play

__all__ = ["PIModel", "equal_thresholds", "fit_pi", "initial_state", "pi_inverse_params"]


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
    """

    thresholds: np.ndarray
    weights: np.ndarray
    initial_state: np.ndarray
    input_offset: float = 0.0
    output_offset: float = 0.0

    def __call__(
        self, x: np.ndarray, y0: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Output for input ``x`` and the final play states (to continue a long log)."""
        state = self.initial_state if y0 is None else y0
        f, final = play(np.asarray(x, dtype=np.float64) - self.input_offset, self.thresholds, state)
        return f @ self.weights + self.output_offset, final

    def predict(self, x: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Output for input ``x`` (``dt`` is unused; PI is rate-independent)."""
        return self(x)[0]

    def inverse(self) -> PIModel:
        """The analytic inverse: ``inverse()(self(x)) == x``."""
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
        return {
            "thresholds": self.thresholds.tolist(),
            "weights": self.weights.tolist(),
            "initial_state": self.initial_state.tolist(),
            "input_offset": self.input_offset,
            "output_offset": self.output_offset,
        }

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> PIModel:
        """Rebuild from :meth:`to_params` output, checking shapes."""
        try:
            r = np.asarray(p["thresholds"], dtype=np.float64)
            w = np.asarray(p["weights"], dtype=np.float64)
            y0 = np.asarray(p["initial_state"], dtype=np.float64)
            m = cls(r, w, y0, float(p["input_offset"]), float(p["output_offset"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"PI parameters are incomplete or malformed: {exc}") from None
        if not (r.ndim == w.ndim == y0.ndim == 1 and r.size == w.size == y0.size > 0):
            raise ParameterError(
                "PI thresholds, weights and initial_state must be equal-length lists"
            )
        if (r < 0).any():
            raise ParameterError("PI thresholds must be >= 0")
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
    """

    model: PIModel
    residual_rms: float


def fit_pi(
    x: np.ndarray,
    y: np.ndarray,
    *,
    n_operators: int = 10,
    initial: str | np.ndarray = "zero",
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

    Returns
    -------
    PIFit
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    check_identifiable(x, n_operators)
    r = equal_thresholds(x, n_operators)
    y0 = initial_state(x, r, initial)
    f, _ = play(x, r, y0)
    a = np.column_stack([f, np.ones(x.size)])
    lb = np.concatenate([np.zeros(n_operators), [-np.inf]])
    # the linear term keeps a small positive weight so the inverse exists
    lb[0] = W0_FLOOR * float(np.ptp(y)) / max(float(np.ptp(x)), np.finfo(float).tiny)
    theta, rms = bounded_lstsq(a, y, lb, np.full(n_operators + 1, np.inf))
    w, b = theta[:-1], float(theta[-1])
    model = PIModel(thresholds=r, weights=w, initial_state=y0, output_offset=b)
    return PIFit(model=model, residual_rms=rms)
