"""Rate-dependent Prandtl-Ishlinskii model of Zhu et al. 2024 (Eq. 3-6).

    y(k) = c1 x(k)³ + c2 x(k) + Σ_{i=1..N} d_i F^s_{r_i}[x](k) + c0
    F^s_r[x](k) = max(s1(k) - r, min(s2(k) + r, F^s_r[x](k-1)))
    s1 = x - c3 |x'|,   s2 = x + c4 |x'|,   x'(k) = (x(k) - x(k-1)) / T

with thresholds ``r_i = (i-1) R / N`` (R: half the input span, see
:mod:`piezoid.hysteresis.pi` for why not max|x|), c3, c4 > 0, d_i >= 0 in the forward
model and d_i <= 0 in the inverse model. The constant c0 is piezoid's addition (the
paper's sensor reads 0 at 0 V; a real log rarely does).

The inverse is identified directly by swapping input and output, as the paper does:
the (Gaussian-smoothed) displacement becomes the input, the voltage the target.
For fixed (c3, c4) the model is linear in (c1, c2, d, c0), solved by bounded least
squares; (c3, c4) are searched in an outer loop (variable projection): a coordinate
descent on a log-spaced grid (from the diagonal c3 = c4, along rows and columns), then a
Nelder-Mead polish in log coordinates.

A rate-dependent model only learns the rates its identification data contains: on a
slow log the rate terms come out near zero and say nothing about fast inputs.

Creep (:mod:`piezoid.hysteresis.creep`): optional first-order lags of the input
``Σ c_j z_j[x]`` added to y, identified in the same linear least squares as (c1, c2, d),
with the sign of d (``c_j >= 0`` forward, ``<= 0`` in the identified inverse, where
they take the drift back out of the drive).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid._blas import single_threaded_blas
from piezoid.errors import ParameterError
from piezoid.hysteresis._lsq import bounded_lstsq_r
from piezoid.hysteresis.creep import CreepBank, creep_lags
from piezoid.hysteresis.operators import rate_kernel, rate_play
from piezoid.hysteresis.pi import check_identifiable, equal_thresholds

__all__ = ["RDPIFit", "RDPIModel", "fit_rdpi", "input_rate"]


#: Ridge weight on the column-scaled coefficients, per sample (relative to a unit-RMS target).
RIDGE = 1e-8
#: Column norms at or below this are zero columns (squared, still far above underflow).
NORM_FLOOR = 1e-150


def input_rate(x: np.ndarray, dt: float) -> np.ndarray:
    """``|x'(k)| = |x(k) - x(k-1)| / T`` with ``x'(0) = 0`` [unit of x per s]."""
    x = np.asarray(x, dtype=np.float64).ravel()
    return np.abs(np.diff(x, prepend=x[0])) / dt


@dataclass(frozen=True)
class RDPIModel:
    """A rate-dependent PI model (see the module docstring).

    Attributes
    ----------
    c0, c1, c2 : float
        Offset (unit of y), cubic (y / x³) and linear (y / x) coefficients.
    d : ndarray, shape (N,)
        Operator weights (y / x).
    c3, c4 : float
        Rate coefficients [s].
    thresholds : ndarray, shape (N,)
        r_i (unit of x).
    initial_state : ndarray, shape (N,)
        Operator states before the first sample.
    direction : {"forward", "inverse"}
        Which way the model was identified (sets the sign of d).
    creep : CreepBank, optional
        Creep lags of the input added to the output (None: no creep).
    max_rate : float or None
        Input rates |x'| above this (unit of x per s) are clamped to it in the rate terms:
        the range the model was identified on (set for fitted inverse models, so a step
        in the reference does not throw the operators' states).
    """

    c0: float
    c1: float
    c2: float
    d: np.ndarray
    c3: float
    c4: float
    thresholds: np.ndarray
    initial_state: np.ndarray
    direction: str = "forward"
    creep: CreepBank | None = None
    max_rate: float | None = None

    def predict(self, x: np.ndarray, dt: float) -> np.ndarray:
        """Model output for input ``x`` sampled at period ``dt`` [s]."""
        x = np.asarray(x, dtype=np.float64).ravel()
        f, _ = rate_play(
            x, self.thresholds, self.c3, self.c4, dt, self.initial_state, max_rate=self.max_rate
        )
        out = self.c1 * x**3 + self.c2 * x + f @ self.d + self.c0
        if self.creep is not None:
            out = out + self.creep.predict(x, dt)
        return out

    def to_params(self) -> dict[str, Any]:
        """JSON-ready parameters, named as Zhu et al. 2024 Table 1 (c1, c2, d1..dN, c3, c4), c0."""
        out: dict[str, Any] = {
            "c0": self.c0,
            "c1": self.c1,
            "c2": self.c2,
            "d": self.d.tolist(),
            "c3": self.c3,
            "c4": self.c4,
            "thresholds": self.thresholds.tolist(),
            "initial_state": self.initial_state.tolist(),
            **({"max_rate": self.max_rate} if self.max_rate is not None else {}),
        }
        if self.creep is not None:
            out["creep"] = self.creep.to_params()
        return out

    @classmethod
    def from_params(cls, p: dict[str, Any], direction: str = "forward") -> RDPIModel:
        """Rebuild from :meth:`to_params` output."""
        try:
            d = np.asarray(p["d"], dtype=np.float64)
            r = np.asarray(p["thresholds"], dtype=np.float64)
            y0 = np.asarray(p["initial_state"], dtype=np.float64)
            creep = CreepBank.from_params(p["creep"]) if p.get("creep") is not None else None
            m = cls(
                float(p["c0"]),
                float(p["c1"]),
                float(p["c2"]),
                d,
                float(p["c3"]),
                float(p["c4"]),
                r,
                y0,
                direction,
                creep,
                float(p["max_rate"]) if p.get("max_rate") is not None else None,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"RDPI parameters are incomplete or malformed: {exc}") from None
        if not (d.size == r.size == y0.size > 0):
            raise ParameterError("RDPI d, thresholds and initial_state must be equal-length lists")
        if m.c3 < 0 or m.c4 < 0:
            raise ParameterError(f"RDPI c3 and c4 must be >= 0, got {m.c3}, {m.c4}")
        if creep is not None:
            sign = 1.0 if direction == "forward" else -1.0
            if (sign * creep.weights < 0).any():
                raise ParameterError(
                    f"RDPI {direction} creep weights must be {'>=' if sign > 0 else '<='} 0"
                )
        return m


@dataclass(frozen=True)
class RDPIFit:
    """Result of :func:`fit_rdpi`.

    Attributes
    ----------
    model : RDPIModel
    residual_rms : float
        RMS training residual (unit of the target).
    max_rate : float
        99.9th percentile of |x'| in the identification data [unit of x per s]:
        the model is only identified up to about this rate.
    evaluations : int
        Number of (c3, c4) points evaluated by the outer search.
    unexcited : tuple of float
        Thresholds [unit of x] whose operator never left its zero start on the
        identification input: not identified, weight 0.
    c_bounds : (float, float)
        The search box of c3 and c4 [s] it ended in (after any widening).
    on_bound : bool
        The optimum lies on the box's upper edge (for the default box: still, after
        :data:`MAX_WIDENINGS` widenings): a larger c3 or c4 might fit better.
    """

    model: RDPIModel
    residual_rms: float
    max_rate: float
    evaluations: int
    #: Thresholds whose operator never moved at the identified (c3, c4): weight 0.
    unexcited: tuple[float, ...] = ()
    c_bounds: tuple[float, float] = (0.0, 0.0)
    on_bound: bool = False


#: Times the (c3, c4) box is widened upwards when the optimum lands on its upper edge.
MAX_WIDENINGS = 2
#: Factor of each widening of the upper edge.
WIDEN_FACTOR = 8.0


#: Rows per chunk of the least-squares accumulation (bounds the memory of one evaluation;
#: a chunk's operator outputs, 16 k x N floats, stay in the processor's cache).
LS_CHUNK = 1 << 14


@dataclass(frozen=True)
class _Fixed:
    """What a fit computes once: the rate |x'|, the columns that do not move with
    (c3, c4) — x³, x, the creep lags Z (m of them, m = 0 without creep), the ones
    column — with the target y as the rows of ``rows`` (shape (m + 4, n)), and their
    Gram matrix ``rows @ rows.T``."""

    x: np.ndarray
    y: np.ndarray
    rate: np.ndarray
    rows: np.ndarray
    gram: np.ndarray

    @property
    def n_lag(self) -> int:
        return self.rows.shape[0] - 4


def _fixed(
    x: np.ndarray, y: np.ndarray, dt: float, creep_time_constants: np.ndarray | None = None
) -> _Fixed:
    taus = np.zeros(0) if creep_time_constants is None else np.asarray(creep_time_constants, float)
    m = taus.size
    rows = np.empty((m + 4, x.size))
    rows[0] = x**3
    rows[1] = x
    if m:
        creep_lags(x, taus, dt, out=rows[2 : 2 + m].T)
    rows[2 + m] = 1.0
    rows[3 + m] = y
    return _Fixed(x, y, input_rate(x, dt), rows, rows @ rows.T)


def _linear_fit(
    x: np.ndarray,
    y: np.ndarray,
    dt: float,
    r: np.ndarray,
    c3: float,
    c4: float,
    sign: int,
    fixed: _Fixed | None = None,
) -> tuple[np.ndarray, float]:
    """Bounded LS for (c1, c2, d, creep weights, c0) at fixed (c3, c4), and the RMS residual.

    The system ``[x³, x, F, Z, 1 | y]`` (Z the creep lags of ``fixed``) is never formed:
    only the operator outputs F move with (c3, c4), so an evaluation computes F chunk by
    chunk (:data:`LS_CHUNK` rows, memory independent of the log's length) and adds
    ``FᵀF`` and ``Fᵀ[x³, x, Z, 1, y]`` to the Gram blocks of the fixed columns, computed
    once per fit. The bounded solve then works on the Cholesky factor of the
    column-scaled, ridged Gram matrix: the same triangle a QR of the scaled system with
    its ridge rows gives, up to rounding.
    """
    fx = _fixed(x, y, dt) if fixed is None else fixed
    n, n_op = x.size, r.size
    n_lag = fx.n_lag
    k = fx.rows.shape[0]  # fixed rows: x³, x, Z, 1, y
    p = n_op + n_lag + 3
    s1 = x - c3 * fx.rate
    s2 = x + c4 * fx.rate
    ff = np.zeros((n_op, n_op))
    fr = np.zeros((k, n_op))
    state = np.zeros(n_op)
    buf = np.empty((min(LS_CHUNK, n), n_op))
    with single_threaded_blas():
        for s in range(0, n, LS_CHUNK):
            e = min(s + LS_CHUNK, n)
            f = rate_kernel(s1[s:e], s2[s:e], r, state, buf[: e - s])
            state = f[-1].copy()
            ff += f.T @ f
            fr += fx.rows[:, s:e] @ f
    # the Gram matrix of [x³, x, F, Z, 1 | y]: fixed rows 0, 1 -> columns 0, 1; rows
    # 2.. -> columns 2 + n_op ..; F -> columns 2 .. 2 + n_op
    at = np.concatenate([[0, 1], np.arange(2 + n_op, p + 1)])
    op = np.arange(2, 2 + n_op)
    g = np.empty((p + 1, p + 1))
    g[np.ix_(at, at)] = fx.gram
    g[np.ix_(op, op)] = ff
    g[np.ix_(at, op)] = fr
    g[np.ix_(op, at)] = fr.T
    lb = np.full(p, -np.inf)
    ub = np.full(p, np.inf)
    # operator and creep weights share the sign of the direction
    n_sign = n_op + n_lag
    if sign > 0:
        lb[2 : 2 + n_sign] = 0.0
    else:
        ub[2 : 2 + n_sign] = 0.0
    # column scaling keeps x³ (1e6 for 150 V) and the operators on one footing (RMS 1);
    # a light ridge on the scaled coefficients (not c0) settles the near-collinearity of
    # x and the r = 0 operator when c3, c4 are small
    norms = np.sqrt(np.maximum(np.diag(g)[:p], 0.0) / n)
    # a column that never moves (an operator whose threshold the rate-shifted input never
    # reaches) is all zero: scale 1, so the ridge holds its weight at 0 (a floor at tiny
    # underflows to 0 in the outer product of the norms, and 0/0 breaks the solve)
    norms = np.where(norms > NORM_FLOOR, norms, 1.0)
    aug = _ridged_factor(g, norms, RIDGE * n)
    scaled, _ = bounded_lstsq_r(aug, n + p - 1, lb * norms, ub * norms)
    theta = scaled / norms
    v = np.append(theta, -1.0)
    # ||A theta - y||² from the Gram matrix (accurate while the residual is not below
    # about 1e-8 of the target's norm)
    sq = max(float(v @ g @ v), 0.0)
    return theta, float(np.sqrt(sq / n))


def unexcited_operators(
    x: np.ndarray, dt: float, thresholds: np.ndarray, c3: float, c4: float
) -> np.ndarray:
    """Mask of the rate-dependent plays that stay at their zero start on input ``x``.

    ``F`` starts at 0 and stays there while 0 lies in ``[s1 - r, s2 + r]`` at every sample
    (``s1 = x - c3 |x'|``, ``s2 = x + c4 |x'|``): such an operator's column is all zero and
    its weight cannot be identified.
    """
    rate = input_rate(np.asarray(x, dtype=np.float64), dt)
    s1 = x - c3 * rate
    s2 = x + c4 * rate
    r = np.asarray(thresholds, dtype=np.float64)
    return (float(np.max(s1)) <= r) & (float(np.min(s2)) >= -r)


def _ridged_factor(g: np.ndarray, norms: np.ndarray, ridge: float) -> np.ndarray:
    """Triangular factor of ``[A S⁻¹; sqrt(ridge) I₀ | y; 0]`` from the Gram matrix g of [A | y].

    S = diag(norms); I₀ the identity without its last column's entry (the offset is not
    ridged). Returns the (p+1) x (p+1) upper triangle :func:`bounded_lstsq_r` takes: the
    Cholesky factor of the scaled, ridged Gram block of A, ``Qᵀy`` by a triangular solve,
    and the residual norm (clipped at 0: it is not used for the solution).
    """
    p = norms.size
    ga = g[:p, :p] / np.outer(norms, norms)
    ga[np.arange(p - 1), np.arange(p - 1)] += ridge
    aty = g[:p, p] / norms
    lower = np.linalg.cholesky(ga)
    qty = np.linalg.solve(lower, aty)
    out = np.zeros((p + 1, p + 1))
    out[:p, :p] = lower.T
    out[:p, p] = qty
    out[p, p] = np.sqrt(max(float(g[p, p]) - float(qty @ qty), 0.0))
    return out


def _grid_descent(value, size: int) -> tuple[int, int]:
    """The minimum of ``value(i, j)`` on a size x size grid, by coordinate descent.

    Starts from the best point of the diagonal (c3 = c4, where the valley of an RDPI
    fit's residual runs), then evaluates the row and the column through the best point
    so far and moves to the best point seen, until the best point is the best of its row
    and its column. On a grid whose minimum is the only point best in both its row and
    its column (a residual with one valley) this finds the same point as evaluating the
    whole grid, with 2 size + 4 to size² evaluations instead of size²; ties go to the
    first point in row-major order, as a full scan would pick.
    """
    seen: dict[tuple[int, int], float] = {}

    def visit(i: int, j: int) -> None:
        if (i, j) not in seen:
            seen[(i, j)] = value(i, j)

    def best_seen() -> tuple[int, int]:
        return min(seen, key=lambda k: (seen[k], k))

    for i in range(size):
        visit(i, i)
    best = best_seen()
    while True:
        for k in range(size):
            visit(best[0], k)
            visit(k, best[1])
        new = best_seen()
        if new == best:
            return best
        best = new


def _nelder_mead(
    fun, simplex: np.ndarray, max_iter: int, xatol: float, fatol: float = 1e-4
) -> np.ndarray:
    """Minimise ``fun`` by the Nelder-Mead simplex method from ``simplex`` ((d+1) x d).

    The classical coefficients (reflection 1, expansion 2, contraction 1/2, shrink 1/2),
    the same steps, order and stopping test (simplex within ``xatol`` of its best vertex
    and values within ``fatol`` of its best value, or ``max_iter`` iterations) as
    ``scipy.optimize.minimize(method="Nelder-Mead")``, whose import alone costs about
    half a second of a command's start-up. Returns the best vertex.
    """
    sim = np.array(simplex, dtype=np.float64)
    d = sim.shape[1]
    fsim = np.array([fun(v) for v in sim])
    order = np.argsort(fsim)
    sim, fsim = sim[order], fsim[order]
    it = 1
    while it < max_iter:
        if (
            np.max(np.abs(sim[1:] - sim[0])) <= xatol
            and np.max(np.abs(fsim[0] - fsim[1:])) <= fatol
        ):
            break
        xbar = np.add.reduce(sim[:-1], 0) / d
        xr = 2.0 * xbar - sim[-1]
        fxr = fun(xr)
        shrink = False
        if fxr < fsim[0]:
            xe = 3.0 * xbar - 2.0 * sim[-1]
            fxe = fun(xe)
            sim[-1], fsim[-1] = (xe, fxe) if fxe < fxr else (xr, fxr)
        elif fxr < fsim[-2]:
            sim[-1], fsim[-1] = xr, fxr
        elif fxr < fsim[-1]:
            xc = 1.5 * xbar - 0.5 * sim[-1]
            fxc = fun(xc)
            if fxc <= fxr:
                sim[-1], fsim[-1] = xc, fxc
            else:
                shrink = True
        else:
            xcc = 0.5 * xbar + 0.5 * sim[-1]
            fxcc = fun(xcc)
            if fxcc < fsim[-1]:
                sim[-1], fsim[-1] = xcc, fxcc
            else:
                shrink = True
        if shrink:
            for j in range(1, d + 1):
                sim[j] = sim[0] + 0.5 * (sim[j] - sim[0])
                fsim[j] = fun(sim[j])
        it += 1
        order = np.argsort(fsim)
        sim, fsim = sim[order], fsim[order]
    return sim[0]


def fit_rdpi(
    x: np.ndarray,
    y: np.ndarray,
    dt: float,
    *,
    n_operators: int = 10,
    direction: str = "forward",
    c_bounds: tuple[float, float] | None = None,
    grid: int = 6,
    polish_iter: int = 40,
    creep_time_constants: np.ndarray | None = None,
    start: tuple[float, float] | None = None,
) -> RDPIFit:
    """Fit Zhu et al. 2024's rate-dependent PI model.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Model input: voltage [V] (forward) or smoothed displacement [µm] (inverse).
    y : ndarray, shape (n,)
        Target: displacement (forward) or voltage (inverse).
    dt : float
        Sample period [s].
    n_operators : int
        N, the number of rate-dependent play operators (Zhu et al. 2024: 10).
    direction : {"forward", "inverse"}
        Sets the sign constraint of d (>= 0 forward, <= 0 inverse).
    c_bounds : (float, float), optional
        Search range of c3 and c4 [s], kept as given. Default: from 1e-6 to 0.5 of the
        time in which the fastest identification rate crosses half the input span, its
        upper edge widened (by :data:`WIDEN_FACTOR`, at most :data:`MAX_WIDENINGS` times)
        while the optimum lies on it.
    grid : int
        Points per axis of the log-spaced starting grid.
    polish_iter : int
        Nelder-Mead iterations after the grid.
    creep_time_constants : ndarray, optional
        τ_j [s] of creep lags of the input identified jointly; None or empty for none.
    start : (float, float), optional
        (c3, c4) [s] to start the polish from instead of the grid (a bootstrap refit
        starts from the estimate).

    Returns
    -------
    RDPIFit
    """
    if direction not in ("forward", "inverse"):
        raise ParameterError(f"direction must be forward or inverse, got {direction!r}")
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    if not (np.isfinite(dt) and dt > 0):
        raise ParameterError(f"sample period must be positive, got {dt}")
    check_identifiable(x, n_operators)
    sign = 1 if direction == "forward" else -1
    r = equal_thresholds(x, n_operators)
    taus = np.zeros(0) if creep_time_constants is None else np.asarray(creep_time_constants, float)
    # the rate, x³ and the creep lags do not depend on (c3, c4): computed once per fit
    fixed = _fixed(x, y, dt, taus)
    max_rate = float(np.quantile(fixed.rate, 0.999))
    default_box = c_bounds is None
    if c_bounds is None:
        half = 0.5 * float(np.ptp(x))
        c_hi = 0.5 * half / max(max_rate, np.finfo(float).tiny)
        c_bounds = (1e-6 * c_hi, c_hi)
    lo, hi = np.log(c_bounds[0]), np.log(c_bounds[1])
    cache: dict[tuple[float, float], tuple[np.ndarray, float]] = {}

    def evaluate(p: np.ndarray) -> float:
        q = np.clip(p, lo, hi)
        key = (float(q[0]), float(q[1]))
        if key not in cache:
            cache[key] = _linear_fit(
                x, y, dt, r, float(np.exp(q[0])), float(np.exp(q[1])), sign, fixed
            )
        return cache[key][1]

    if start is None:
        axis = np.linspace(lo, hi, grid)
        i, j = _grid_descent(lambda i, j: evaluate(np.array((axis[i], axis[j]))), grid)
        best = (axis[i], axis[j])
        step = (hi - lo) / (grid - 1)
    else:
        best = tuple(np.clip(np.log(np.maximum(start, c_bounds[0])), lo, hi))
        step = 0.5  # a factor 1.65 in c3 and c4 around the estimate
    simplex = np.array([best, (best[0] + step, best[1]), (best[0], best[1] + step)])
    polished = _nelder_mead(evaluate, np.clip(simplex, lo, hi), polish_iter, xatol=1e-3)
    q = np.clip(polished, lo, hi)
    key = (float(q[0]), float(q[1]))
    if key not in cache:
        evaluate(q)
    key = min(cache, key=lambda k: cache[k][1])
    # The default box ends at half the time in which the fastest rate crosses half the
    # span; on burst logs the optimum can lie just beyond (stack-a's multirate log: c3
    # 1.05 ms against a 1.00 ms edge). Widen the upper edge and polish again from there.
    widened = 0
    while max(key) >= hi - 1e-3 and widened < MAX_WIDENINGS and default_box and start is None:
        hi += np.log(WIDEN_FACTOR)
        widened += 1
        b = np.array(key)
        simplex = np.array([b, (b[0] + 0.5, b[1]), (b[0], b[1] + 0.5)])
        _nelder_mead(evaluate, np.clip(simplex, lo, hi), polish_iter, xatol=1e-3)
        key = min(cache, key=lambda k: cache[k][1])
    on_bound = max(key) >= hi - 1e-3
    theta, rms = cache[key]
    n_op = r.size
    model = RDPIModel(
        c0=float(theta[-1]),
        c1=float(theta[0]),
        c2=float(theta[1]),
        d=theta[2 : 2 + n_op],
        c3=float(np.exp(key[0])),
        c4=float(np.exp(key[1])),
        thresholds=r,
        initial_state=np.zeros(n_op),
        direction=direction,
        creep=CreepBank(taus, theta[2 + n_op : 2 + n_op + taus.size]) if taus.size else None,
        # the inverse is run on references (steps): clamp its rate to what it was fitted on
        max_rate=float(max_rate) if direction == "inverse" else None,
    )
    idle = unexcited_operators(x, dt, r, model.c3, model.c4)
    return RDPIFit(
        model=model,
        residual_rms=rms,
        max_rate=max_rate,
        evaluations=len(cache),
        unexcited=tuple(float(v) for v in r[idle]),
        c_bounds=(float(np.exp(lo)), float(np.exp(hi))),
        on_bound=bool(on_bound),
    )
