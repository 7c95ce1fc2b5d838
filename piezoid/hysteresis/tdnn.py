"""Time-delay neural network hysteresis model trained by Levenberg-Marquardt (del Rio et al. 2025).

Input vector ``[x(k), x(k-1), ..., x(k-D)]`` (a tapped delay line, D = 25 by default;
samples before the log start repeat its first value), one hidden layer of tanh
neurons (10 by default), a linear output. Inputs and targets are scaled to [-1, 1] as
MATLAB's ``mapminmax`` does; the scaling is stored with the weights. Weights start from
the Nguyen-Widrow rule with a seeded generator, so the same seed gives the same model.

Optional memory features (``memory_operators`` > 0): the outputs of that many play
operators of the input are appended to the delay line. A plain TDNN knows nothing
older than its delay line and so cannot tell the branches of nested minor loops
apart; play operators carry that memory (see the README).

Training (:func:`train_lm`) behaves as MATLAB's ``trainlm``: ``(JᵀJ + μ I) Δw = Jᵀe``,
μ0 = 1e-3, μ × 0.1 after an accepted step and × 10 after a rejected one, stop at
μ > 1e10, gradient norm < 1e-7, the epoch limit, or 6 consecutive validation
increases; the weights of the best validation epoch are returned. The Jacobian is
analytic, for all samples at once.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piezoid.errors import FitError, ParameterError
from piezoid.hysteresis.operators import play

__all__ = ["TDNNModel", "TrainRecord", "delay_matrix", "fit_tdnn", "train_lm"]

MU0, MU_DEC, MU_INC, MU_MAX = 1e-3, 0.1, 10.0, 1e10
MIN_GRAD = 1e-7
MAX_FAIL = 6


def delay_matrix(x: np.ndarray, delays: int) -> np.ndarray:
    """Rows ``[x(k), x(k-1), ..., x(k-D)]``; before the start the first value is repeated."""
    x = np.asarray(x, dtype=np.float64).ravel()
    padded = np.concatenate([np.full(delays, x[0]), x])
    idx = np.arange(x.size)[:, None] + delays - np.arange(delays + 1)[None, :]
    return padded[idx]


def _scale_params(v: np.ndarray) -> tuple[float, float]:
    lo, hi = float(np.min(v)), float(np.max(v))
    if hi == lo:
        hi = lo + 1.0
    return lo, hi


def _to_unit(v: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return 2.0 * (v - lo) / (hi - lo) - 1.0


def _from_unit(v: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (v + 1.0) * 0.5 * (hi - lo) + lo


@dataclass(frozen=True)
class TDNNModel:
    """A trained TDNN (see the module docstring).

    Attributes
    ----------
    w1 : ndarray, shape (H, P)
        Input weights (P = D + 1 + memory operators), on scaled inputs.
    b1 : ndarray, shape (H,)
    w2 : ndarray, shape (H,)
    b2 : float
    delays : int
    x_range, y_range : (float, float)
        mapminmax ranges of input and target.
    memory_thresholds : ndarray
        Thresholds of the memory play operators, in scaled input units (may be empty).
    """

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: float
    delays: int
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    memory_thresholds: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def features(self, x: np.ndarray) -> np.ndarray:
        """Scaled network inputs for an input sequence (unit of x)."""
        xs = _to_unit(np.asarray(x, dtype=np.float64).ravel(), *self.x_range)
        z = delay_matrix(xs, self.delays)
        if self.memory_thresholds.size:
            f, _ = play(xs, self.memory_thresholds, np.full(self.memory_thresholds.size, xs[0]))
            z = np.hstack([z, f])
        return z

    def predict(self, x: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Model output (unit of the target) for input x; ``dt`` is unused."""
        h = np.tanh(self.features(x) @ self.w1.T + self.b1)
        return _from_unit(h @ self.w2 + self.b2, *self.y_range)

    def to_params(self) -> dict[str, Any]:
        """JSON-ready weights and scaling."""
        return {
            "delays": self.delays,
            "hidden": int(self.w1.shape[0]),
            "w1": self.w1.tolist(),
            "b1": self.b1.tolist(),
            "w2": self.w2.tolist(),
            "b2": self.b2,
            "x_range": list(self.x_range),
            "y_range": list(self.y_range),
            "memory_thresholds": self.memory_thresholds.tolist(),
        }

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> TDNNModel:
        """Rebuild from :meth:`to_params` output, checking the shapes."""
        try:
            w1 = np.asarray(p["w1"], dtype=np.float64)
            b1 = np.asarray(p["b1"], dtype=np.float64)
            w2 = np.asarray(p["w2"], dtype=np.float64)
            mem = np.asarray(p.get("memory_thresholds", []), dtype=np.float64).ravel()
            m = cls(
                w1,
                b1,
                w2,
                float(p["b2"]),
                int(p["delays"]),
                (float(p["x_range"][0]), float(p["x_range"][1])),
                (float(p["y_range"][0]), float(p["y_range"][1])),
                mem,
            )
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ParameterError(f"TDNN parameters are incomplete or malformed: {exc}") from None
        if w1.ndim != 2 or w1.shape != (b1.size, m.delays + 1 + mem.size) or w2.shape != b1.shape:
            raise ParameterError(
                f"TDNN weight shapes do not match: w1 {w1.shape}, b1 {b1.shape}, w2 {w2.shape}, "
                f"{m.delays} delays, {mem.size} memory operators"
            )
        return m


def _nguyen_widrow(
    hidden: int, inputs: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Nguyen-Widrow initial input weights and biases for inputs in [-1, 1]."""
    beta = 0.7 * hidden ** (1.0 / inputs)
    w = rng.uniform(-1.0, 1.0, size=(hidden, inputs))
    w *= beta / np.linalg.norm(w, axis=1, keepdims=True)
    b = beta * np.linspace(-1.0, 1.0, hidden) * np.sign(w[:, 0]) if hidden > 1 else np.zeros(1)
    return w, b


def _pack(w1, b1, w2, b2) -> np.ndarray:
    return np.concatenate([w1.ravel(), b1, w2, [b2]])


def _unpack(theta: np.ndarray, hidden: int, inputs: int):
    n1 = hidden * inputs
    w1 = theta[:n1].reshape(hidden, inputs)
    b1 = theta[n1 : n1 + hidden]
    w2 = theta[n1 + hidden : n1 + 2 * hidden]
    return w1, b1, w2, float(theta[-1])


def network_output(theta: np.ndarray, z: np.ndarray, hidden: int) -> np.ndarray:
    """Scaled network output for scaled inputs z."""
    w1, b1, w2, b2 = _unpack(theta, hidden, z.shape[1])
    return np.tanh(z @ w1.T + b1) @ w2 + b2


def network_jacobian(theta: np.ndarray, z: np.ndarray, hidden: int) -> np.ndarray:
    """d(output)/d(theta) for every sample, shape (n, n_params); analytic, no sample loop."""
    n, p = z.shape
    w1, b1, w2, _ = _unpack(theta, hidden, p)
    h = np.tanh(z @ w1.T + b1)
    g = (1.0 - h * h) * w2  # (n, H): d out / d hidden pre-activation
    jac = np.empty((n, hidden * p + 2 * hidden + 1))
    np.multiply(g[:, :, None], z[:, None, :], out=jac[:, : hidden * p].reshape(n, hidden, p))
    jac[:, hidden * p : hidden * p + hidden] = g
    jac[:, hidden * p + hidden : hidden * p + 2 * hidden] = h
    jac[:, -1] = 1.0
    return jac


@dataclass
class TrainRecord:
    """What happened during training (as MATLAB's ``tr``)."""

    train_mse: list[float] = field(default_factory=list)
    val_mse: list[float] = field(default_factory=list)
    test_mse: list[float] = field(default_factory=list)
    mu: list[float] = field(default_factory=list)
    best_epoch: int = 0
    stop_reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record."""
        return {
            "epochs": len(self.train_mse) - 1,
            "train_mse": self.train_mse,
            "val_mse": self.val_mse,
            "test_mse": self.test_mse,
            "mu": self.mu,
            "best_epoch": self.best_epoch,
            "stop_reason": self.stop_reason,
        }


def _division(n: int, division: str, ratios: tuple[float, float, float], rng: np.random.Generator):
    r_tr, r_va, _ = ratios
    a, b = round(r_tr * n), round((r_tr + r_va) * n)
    if division == "contiguous":
        idx = np.arange(n)
        return idx[:a], idx[a:b], idx[b:]
    if division == "random":
        perm = rng.permutation(n)
        return np.sort(perm[:a]), np.sort(perm[a:b]), np.sort(perm[b:])
    raise ParameterError(f"division must be contiguous or random, got {division!r}")


def train_lm(
    theta: np.ndarray,
    z: np.ndarray,
    t: np.ndarray,
    hidden: int,
    *,
    train: np.ndarray,
    val: np.ndarray,
    test: np.ndarray,
    epochs: int = 1000,
    progress: Callable[[int, float, float], None] | None = None,
) -> tuple[np.ndarray, TrainRecord]:
    """Levenberg-Marquardt training with trainlm's schedule (see the module docstring).

    Parameters
    ----------
    theta : ndarray
        Initial weights.
    z, t : ndarray
        Scaled inputs (n, P) and targets (n,).
    hidden : int
    train, val, test : ndarray of int
        Sample indices of the three blocks (val or test may be empty).
    epochs : int
        Epoch limit.
    progress : callable, optional
        Called as ``progress(epoch, train_mse, mu)`` after every epoch.

    Returns
    -------
    theta : ndarray
        Weights of the best validation epoch (the last epoch without validation data).
    record : TrainRecord
    """
    rec = TrainRecord()
    zt, tt = z[train], t[train]

    def mse(th: np.ndarray, idx: np.ndarray) -> float:
        if idx.size == 0:
            return float("nan")
        e = t[idx] - network_output(th, z[idx], hidden)
        return float(np.mean(e * e))

    mu = MU0
    e = tt - network_output(theta, zt, hidden)
    sse = float(e @ e)
    best_theta, best_val, fails = theta.copy(), mse(theta, val), 0
    rec.train_mse.append(sse / e.size)
    rec.val_mse.append(best_val)
    rec.test_mse.append(mse(theta, test))
    rec.mu.append(mu)
    rec.stop_reason = f"epoch limit ({epochs})"
    eye = np.eye(theta.size)
    for epoch in range(1, epochs + 1):
        jac = network_jacobian(theta, zt, hidden)
        jtj = jac.T @ jac
        jte = jac.T @ e
        if np.linalg.norm(2 * jte) < MIN_GRAD:
            rec.stop_reason = f"gradient below {MIN_GRAD:g}"
            break
        while True:
            try:
                step = np.linalg.solve(jtj + mu * eye, jte)
            except np.linalg.LinAlgError:
                mu *= MU_INC
                if mu > MU_MAX:
                    break
                continue
            cand = theta + step
            e_new = tt - network_output(cand, zt, hidden)
            sse_new = float(e_new @ e_new)
            if sse_new < sse:
                theta, e, sse = cand, e_new, sse_new
                mu *= MU_DEC
                break
            mu *= MU_INC
            if mu > MU_MAX:
                break
        rec.train_mse.append(sse / e.size)
        v = mse(theta, val)
        rec.val_mse.append(v)
        rec.test_mse.append(mse(theta, test))
        rec.mu.append(mu)
        if progress is not None:
            progress(epoch, sse / e.size, mu)
        if mu > MU_MAX:
            rec.stop_reason = f"mu above {MU_MAX:g}"
            break
        if val.size:
            if v < best_val:
                best_val, best_theta, fails = v, theta.copy(), 0
                rec.best_epoch = epoch
            else:
                fails += 1
                if fails >= MAX_FAIL:
                    rec.stop_reason = f"validation error rose {MAX_FAIL} times in a row"
                    break
        else:
            best_theta, rec.best_epoch = theta.copy(), epoch
    return best_theta, rec


def fit_tdnn(
    x: np.ndarray,
    y: np.ndarray,
    *,
    delays: int = 25,
    hidden: int = 10,
    epochs: int = 1000,
    seed: int = 0,
    division: str = "contiguous",
    ratios: tuple[float, float, float] = (0.70, 0.15, 0.15),
    memory_operators: int = 0,
    progress: Callable[[int, float, float], None] | None = None,
) -> tuple[TDNNModel, TrainRecord]:
    """Fit a TDNN from input x to target y (del Rio et al. 2025: 25 delays, 10 tanh neurons).

    Returns
    -------
    model : TDNNModel
    record : TrainRecord
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    if delays < 0 or hidden < 1 or epochs < 0 or memory_operators < 0:
        raise ParameterError(
            "delays >= 0, hidden >= 1, epochs >= 0 and memory operators >= 0 are required"
        )
    if abs(sum(ratios) - 1.0) > 1e-9 or min(ratios) < 0 or ratios[0] <= 0:
        raise ParameterError(
            f"train/validation/test ratios must be >= 0 and sum to 1, got {ratios}"
        )
    if x.size < 10 * (delays + 1):
        raise FitError(f"{x.size} samples are too few for a {delays}-delay network")
    rng = np.random.default_rng(seed)
    xr, yr = _scale_params(x), _scale_params(y)
    mem = (
        np.linspace(0.0, 1.0, memory_operators, endpoint=False) if memory_operators else np.zeros(0)
    )
    proto = TDNNModel(
        np.zeros((hidden, delays + 1 + mem.size)),
        np.zeros(hidden),
        np.zeros(hidden),
        0.0,
        delays,
        xr,
        yr,
        mem,
    )
    z = proto.features(x)
    t = _to_unit(y, *yr)
    w1, b1 = _nguyen_widrow(hidden, z.shape[1], rng)
    w2 = rng.uniform(-1.0, 1.0, size=hidden)
    theta0 = _pack(w1, b1, w2, float(rng.uniform(-1.0, 1.0)))
    tr, va, te = _division(x.size, division, ratios, rng)
    theta, rec = train_lm(
        theta0, z, t, hidden, train=tr, val=va, test=te, epochs=epochs, progress=progress
    )
    w1, b1, w2, b2 = _unpack(theta, hidden, z.shape[1])
    return TDNNModel(w1.copy(), b1.copy(), w2.copy(), b2, delays, xr, yr, mem), rec
