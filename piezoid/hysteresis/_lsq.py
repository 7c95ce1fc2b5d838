"""A small bounded Levenberg-Marquardt for the output-error refinements.

Works on the normal equations (JᵀJ is p x p with p the number of parameters, a few
dozen here), so each iteration costs one Jacobian and one small solve however long the
log: far cheaper than a trust-region method that factorises the n x p Jacobian.
Bounds are kept by an active set: a parameter sitting on a bound whose gradient
points outward is held there for the step, and a parameter whose damped Gauss-Newton
step would cross a bound is stopped on it while the others are solved again given
that (:func:`_bounded_step`). Clipping the unconstrained step instead, as a projected
method would, turns a good step into a bad one whenever correlated parameters lean on
a bound (nearly collinear creep lags do): the step is rejected, the damping grows, and
the search crawls along the bound at a small fraction of the Gauss-Newton rate.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from piezoid._blas import single_threaded_blas

__all__ = [
    "LSAccumulator",
    "bounded_lm",
    "bounded_lstsq",
    "bounded_lstsq_r",
    "triangular_factor",
]


def bounded_lm(
    fun: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], np.ndarray] | None,
    x0: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    *,
    max_iter: int = 30,
    rtol: float = 1e-10,
    normal: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
) -> tuple[np.ndarray, float]:
    """Minimise ``Σ fun(x)²`` with ``lb <= x <= ub``.

    ``normal(x, r)``, when given, returns ``(JᵀJ, Jᵀr)`` directly (e.g. accumulated over
    row chunks so the n x p Jacobian is never held); ``jac`` is then not called.

    Returns
    -------
    x : ndarray
        The best parameters found (never worse than ``x0``).
    cost : float
        ``Σ fun(x)²`` there.
    """
    with single_threaded_blas():
        return _lm(fun, jac, x0, lb, ub, max_iter, rtol, normal)


def _lm(fun, jac, x0, lb, ub, max_iter, rtol, normal):
    x = np.clip(np.asarray(x0, dtype=np.float64), lb, ub)
    r = fun(x)
    cost = float(r @ r)
    mu = 1e-3
    for _ in range(max_iter):
        if normal is not None:
            jtj, g = normal(x, r)
        else:
            j = jac(x)
            jtj = j.T @ j
            g = j.T @ r
        scale = np.maximum(np.diag(jtj), 1e-300)
        held = ((x <= lb) & (g > 0)) | ((x >= ub) & (g < 0))
        if held.all():
            break
        improved = False
        rel = 0.0
        for _ in range(12):
            try:
                step = _bounded_step(jtj + mu * np.diag(scale), g, x, lb, ub, held)
            except np.linalg.LinAlgError:
                mu *= 10.0
                continue
            # the step is feasible by construction; the clip only removes rounding
            x_new = np.clip(x + step, lb, ub)
            r_new = fun(x_new)
            c_new = float(r_new @ r_new)
            if np.isfinite(c_new) and c_new < cost:
                improved = True
                rel = (cost - c_new) / max(cost, np.finfo(float).tiny)
                x, r, cost = x_new, r_new, c_new
                mu = max(mu / 3.0, 1e-12)
                break
            mu *= 4.0
        if not improved or rel < rtol:
            break
    return x, cost


def _bounded_step(
    a: np.ndarray, g: np.ndarray, x: np.ndarray, lb: np.ndarray, ub: np.ndarray, held: np.ndarray
) -> np.ndarray:
    """A feasible step ``s`` for the model ``g·s + ½ sᵀ a s`` with ``lb <= x + s <= ub``.

    ``held`` parameters do not move. The others take the Newton step of the model; any
    that would cross a bound is put on it and held there, and the rest are solved again
    with that part of the step known, until no bound is crossed (at most one pass per
    parameter, each a small dense solve). Every pass holds at least one more
    parameter, so the loop ends. The result minimises the model over the parameters
    left free with the stopped ones on their bounds: not always the bound-constrained
    minimiser (that could release one of them again), but a step along the bounds the
    model predicts well, where a clipped step is not; :func:`_lm` checks it on the cost.
    """
    step = np.zeros_like(x)
    fixed = held.copy()
    for _ in range(x.size):
        free = np.flatnonzero(~fixed)
        if free.size == 0:
            break
        rhs = -g[free]
        if fixed.any():
            rhs = rhs - a[np.ix_(free, np.flatnonzero(fixed))] @ step[fixed]
        step[free] = np.linalg.solve(a[np.ix_(free, free)], rhs)
        trial = x + step
        lo = ~fixed & (trial < lb)
        hi = ~fixed & (trial > ub)
        if not (lo.any() or hi.any()):
            break
        step[lo] = lb[lo] - x[lo]
        step[hi] = ub[hi] - x[hi]
        fixed |= lo | hi
    return step


def _nnls_partial(r: np.ndarray, c: np.ndarray, nonneg: np.ndarray) -> np.ndarray:
    """``min ||r z - c||`` with ``z_i >= 0`` where ``nonneg`` and z_i free elsewhere.

    Lawson-Hanson active set on a small (p x p) system; the free variables never leave
    the passive set.
    """
    p = r.shape[1]
    z = np.zeros(p)
    passive = ~nonneg.copy()
    tol = 10 * np.finfo(float).eps * np.linalg.norm(r, 1) * p

    def ls(mask: np.ndarray) -> np.ndarray:
        out = np.zeros(p)
        if mask.any():
            out[mask] = np.linalg.lstsq(r[:, mask], c, rcond=None)[0]
        return out

    z = ls(passive)
    # free variables first; clip nonnegatives that a warm start might have set (none here)
    for _ in range(3 * p + 10):
        w = r.T @ (c - r @ z)
        cand = nonneg & ~passive
        if not cand.any() or w[cand].max() <= tol:
            break
        j = int(np.flatnonzero(cand)[np.argmax(w[cand])])
        passive[j] = True
        for _ in range(3 * p + 10):
            s = ls(passive)
            bad = passive & nonneg & (s <= 0)
            if not bad.any():
                z = s
                break
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(bad, z / (z - s), np.inf)
            alpha = float(np.min(ratio))
            z = z + alpha * (s - z)
            drop = passive & nonneg & (z <= tol)
            passive &= ~drop
            z[drop] = 0.0
    return z


def triangular_factor(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The triangular factor ``R`` of ``[a | b]`` from one QR in ``mode="r"`` (no Q formed).

    Returns a (p+1) x (p+1) upper-triangular array (zero rows appended when ``a`` has
    fewer than p+1 rows): ``R[:p, :p]`` is the factor of ``a``, ``R[:p, p]`` is ``Qᵀb``
    and ``|R[p, p]|`` is the norm of the unconstrained least-squares residual.
    """
    a = np.asarray(a, dtype=np.float64)
    acc = LSAccumulator(a.shape[1])
    acc.add(a, b)
    return acc.factor


#: Rows per QR update of :class:`LSAccumulator` (a block of about 1024 x 15 fits in cache).
QR_ROWS = 1024


def _square(r: np.ndarray, k: int) -> np.ndarray:
    if r.shape[0] < k:
        r = np.vstack([r, np.zeros((k - r.shape[0], k))])
    return r[:k]


class LSAccumulator:
    """The least-squares system ``min ||a x - b||`` accumulated over row chunks.

    Keeps only the (p+1) x (p+1) triangular factor of ``[a | b]``: each chunk is
    stacked under the current factor and re-factorised (``mode="r"``), so a long log
    is fitted in memory proportional to the chunk, not to its length, and the result
    equals the one-shot factor up to rounding (row signs may differ, which leaves
    every solution unchanged).

    Parameters
    ----------
    p : int
        Number of unknowns (columns of ``a``).
    """

    def __init__(self, p: int) -> None:
        self.p = int(p)
        self.n = 0
        self._r = np.zeros((0, self.p + 1))

    def add(self, a: np.ndarray, b: np.ndarray) -> None:
        """Append rows ``a`` (shape (k, p)) and targets ``b`` (shape (k,))."""
        a = np.asarray(a, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != self.p:
            raise ValueError(f"expected rows with {self.p} columns, got shape {a.shape}")
        b = np.asarray(b, dtype=np.float64).ravel()
        k = self.p + 1
        with single_threaded_blas():
            self._r = self._update(self.factor, a, b, k)
        self.n += a.shape[0]

    def _update(self, r: np.ndarray, a: np.ndarray, b: np.ndarray, k: int) -> np.ndarray:
        # blocks that stay in cache: one big QR streams the whole matrix through memory
        # once per column, small ones do not (about 4x faster at 1e5 x 15 rows)
        buf = np.empty((k + QR_ROWS, k))
        for s in range(0, a.shape[0], QR_ROWS):
            e = min(s + QR_ROWS, a.shape[0])
            m = k + e - s
            buf[:k] = r
            buf[k:m, : self.p] = a[s:e]
            buf[k:m, self.p] = b[s:e]
            r = _square(np.linalg.qr(buf[:m], mode="r"), k)
        return r

    @property
    def factor(self) -> np.ndarray:
        """The (p+1) x (p+1) triangular factor of ``[a | b]`` so far."""
        return _square(self._r, self.p + 1)

    def solve(self, lb: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray, float]:
        """:func:`bounded_lstsq` on the accumulated rows."""
        return bounded_lstsq_r(self.factor, self.n, lb, ub)


def bounded_lstsq_r(
    r_ab: np.ndarray, n: int, lb: np.ndarray, ub: np.ndarray
) -> tuple[np.ndarray, float]:
    """:func:`bounded_lstsq` from the triangular factor of ``[a | b]`` over ``n`` rows.

    ``r_ab`` is what :func:`triangular_factor` or :class:`LSAccumulator` return. The
    residual RMS comes from the factor: ``||a x - b||² = ||R x - Qᵀb||² + R[p, p]²``.
    """
    lb = np.asarray(lb, dtype=np.float64)
    ub = np.asarray(ub, dtype=np.float64)
    has_lo, has_hi = np.isfinite(lb), np.isfinite(ub)
    if np.any(has_lo & has_hi):
        raise ValueError("bounded_lstsq takes one bound per variable at most")
    p = lb.size
    r = r_ab[:p, :p]
    qtb = r_ab[:p, p]
    # x = shift + sign * z with z >= 0 where bounded, sign = +1 (lower) or -1 (upper)
    sign = np.where(has_hi, -1.0, 1.0)
    shift = np.where(has_lo, lb, np.where(has_hi, ub, 0.0))
    rs = r * sign
    z = _nnls_partial(rs, qtb - r @ shift, has_lo | has_hi)
    x = shift + sign * z
    res = r @ x - qtb
    sq = float(res @ res) + float(r_ab[p, p]) ** 2
    return x, float(np.sqrt(sq / max(n, 1)))


def bounded_lstsq(
    a: np.ndarray, b: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> tuple[np.ndarray, float]:
    """``min ||a x - b||`` subject to ``lb <= x <= ub``, for tall ``a`` (n >> p).

    Each variable may have a lower bound, an upper bound or none (not both). The problem
    is reduced by one QR factorisation of ``[a | b]`` in ``mode="r"`` (no Q is formed:
    ``||a x - b||² = ||R x - Qᵀb||² + ρ²`` with ``Qᵀb`` and ρ read off the last column)
    and the bounds are shifted to ``z >= 0`` for a Lawson-Hanson active-set solve on the
    p x p system (no scipy.optimize import, which costs half a second).

    Returns
    -------
    x : ndarray
    rms : float
        RMS of the residual ``a x - b`` over the n rows.
    """
    a = np.asarray(a, dtype=np.float64)
    return bounded_lstsq_r(triangular_factor(a, b), a.shape[0], lb, ub)
