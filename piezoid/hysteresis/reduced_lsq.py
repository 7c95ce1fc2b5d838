"""Bounded least squares on a factorisation computed once, and reused.

A hysteresis fit here is a tall problem: n = 20 000 samples, p = 10-30 coefficients.
:func:`reduce_lstsq` compresses it to p x p once — ``||A x - b||² = ||R z - c||² + ρ²``
with the columns of A scaled to unit norm (``x = z / s``) — and :func:`solve_reduced`
solves the bounds on that small system with :func:`piezoid.hysteresis._lsq.bounded_lstsq`.
A bootstrap replicate ``b* = A x̂ + e*`` only changes ``c``, to ``R⁻ᵀ S⁻¹ Aᵀ b*``, so B
replicates cost one n x p x B product and B small solves (:func:`replicate_rhs`,
:func:`solve_reduced_many`).

R comes from the Cholesky factor of the scaled Gram matrix (one BLAS product, far faster
than a Householder QR of the n x p matrix); when the Gram matrix is too ill-conditioned
for Cholesky the thin QR of ``[A b]`` is used instead.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from piezoid.hysteresis._lsq import bounded_lstsq

__all__ = [
    "ReducedLSQ",
    "reduce_lstsq",
    "reduce_lstsq_rows",
    "replicate_rhs",
    "solve_reduced",
    "solve_reduced_many",
]


@dataclass(frozen=True)
class ReducedLSQ:
    """The p x p form of ``min ||A x - b||`` (see the module docstring).

    Attributes
    ----------
    r : ndarray, shape (p, p)
        Upper-triangular factor of the column-scaled A.
    c : ndarray, shape (p,)
        ``Qᵀ b`` in the scaled coordinates.
    scale : ndarray, shape (p,)
        Column norms s of A (``x = z / s``).
    """

    r: np.ndarray
    c: np.ndarray
    scale: np.ndarray


def reduce_lstsq(a: np.ndarray, b: np.ndarray, extra_gram: np.ndarray | None = None) -> ReducedLSQ:
    """Factorise ``min ||A x - b||² (+ xᵀ D x)`` once.

    Parameters
    ----------
    a : ndarray, shape (n, p)
    b : ndarray, shape (n,)
    extra_gram : ndarray, shape (p, p), optional
        A positive semi-definite penalty D in the unscaled coordinates (a ridge).
    """
    return _reduce_gram(a.T @ a, a.T @ b, lambda: a, b, extra_gram)


def reduce_lstsq_rows(
    a: np.ndarray, rows: np.ndarray, at: int, b: np.ndarray
) -> tuple[ReducedLSQ, np.ndarray]:
    """:func:`reduce_lstsq` of ``A = [a[:, :at], rowsᵀ, a[:, at:]]`` without forming A.

    For extra regressors held as contiguous rows (the creep lags, one row per lag): the
    Gram matrix is assembled from its blocks, so the rows are never copied into the
    columns of a wider design matrix.

    Parameters
    ----------
    a : ndarray, shape (n, p1)
    rows : ndarray, shape (m, n)
        The extra regressors, one per row.
    at : int
        Column of A where the extra regressors start.
    b : ndarray, shape (n,)

    Returns
    -------
    red : ReducedLSQ
        Of the (p1 + m)-column A.
    order : ndarray of int, shape (p1 + m,)
        ``A[:, k]`` is column ``order[k]`` of ``[a, rowsᵀ]``.
    """
    p1, m = a.shape[1], rows.shape[0]
    cross = (rows @ a).T  # the faster operand order for a C-ordered a and rows
    gram = np.block([[a.T @ a, cross], [cross.T, rows @ rows.T]])
    atb = np.concatenate([a.T @ b, rows @ b])
    order = np.concatenate([np.arange(at), p1 + np.arange(m), np.arange(at, p1)])
    gram = gram[np.ix_(order, order)]

    def full() -> np.ndarray:
        return np.column_stack([a[:, :at], rows.T, a[:, at:]])

    return _reduce_gram(gram, atb[order], full, b, None), order


def _reduce_gram(
    gram: np.ndarray,
    atb: np.ndarray,
    design: Callable[[], np.ndarray],
    b: np.ndarray,
    extra_gram: np.ndarray | None,
) -> ReducedLSQ:
    """The reduction from ``Aᵀ A`` and ``Aᵀ b`` (``design()`` gives A for the QR fallback)."""
    # column norms from the Gram diagonal (no second pass over A)
    scale = np.sqrt(np.maximum(np.diag(gram), 0.0))
    scale = np.where(scale > 0, scale, 1.0)
    gram = gram / np.outer(scale, scale)
    if extra_gram is not None:
        gram = gram + extra_gram / np.outer(scale, scale)
    atb = atb / scale
    try:
        lower = np.linalg.cholesky(gram)
        if np.min(np.abs(np.diag(lower))) < 1e-7 * np.max(np.abs(np.diag(lower))):
            raise np.linalg.LinAlgError("ill-conditioned Gram matrix")
        r = lower.T
        c = np.linalg.solve(lower, atb)
    except np.linalg.LinAlgError:
        a = design()
        aug = a / scale
        if extra_gram is not None:
            # a square root of the penalty as extra rows
            w, v = np.linalg.eigh(extra_gram / np.outer(scale, scale))
            aug = np.vstack([aug, (v * np.sqrt(np.maximum(w, 0.0))).T])
            b = np.concatenate([b, np.zeros(a.shape[1])])
        raug = np.linalg.qr(np.column_stack([aug, b]), mode="r")
        p = a.shape[1]
        r, c = raug[:p, :p], raug[:p, p]
    return ReducedLSQ(r=r, c=c, scale=scale)


def solve_reduced(
    red: ReducedLSQ, lb: np.ndarray, ub: np.ndarray, c: np.ndarray | None = None
) -> np.ndarray:
    """``argmin ||A x - b||`` with ``lb <= x <= ub`` on the reduced system (or with ``c``)."""
    lb = np.asarray(lb, dtype=np.float64)
    ub = np.asarray(ub, dtype=np.float64)
    z, _ = bounded_lstsq(red.r, red.c if c is None else c, lb * red.scale, ub * red.scale)
    return z / red.scale


def replicate_rhs(red: ReducedLSQ, atb: np.ndarray) -> np.ndarray:
    """Reduced right-hand sides ``c* = R⁻ᵀ S⁻¹ Aᵀ b*`` from ``Aᵀ b*`` (p x B).

    For a replicate ``b* = A x̂ + e*``, ``Aᵀ b* = Aᵀ A x̂ + Aᵀ e*``: the caller forms it
    with one n x p x B product, and this maps it to the reduced system.
    """
    return np.linalg.solve(red.r.T, atb / red.scale[:, None])


def solve_reduced_many(
    red: ReducedLSQ, lb: np.ndarray, ub: np.ndarray, c: np.ndarray
) -> np.ndarray:
    """Bounded solves of the reduced system for many right-hand sides ``c`` (p x B).

    The variables without bounds are projected out once (their least-squares values
    follow from the bounded ones), the bounded ones are shifted and mirrored to
    ``w >= 0``, and each replicate is then one call of scipy's compiled NNLS on the
    same small matrix: exact, and a few tens of microseconds each.

    Parameters
    ----------
    red : ReducedLSQ
    lb, ub : ndarray, shape (p,)
        Bounds in the unscaled coordinates (one side per variable at most).
    c : ndarray, shape (p, B)
        Reduced right-hand sides (from :func:`replicate_rhs`).

    Returns
    -------
    ndarray, shape (B, p)
    """
    from scipy.optimize import nnls

    lb_s = np.asarray(lb, dtype=np.float64) * red.scale
    ub_s = np.asarray(ub, dtype=np.float64) * red.scale
    has_lo, has_hi = np.isfinite(lb_s), np.isfinite(ub_s)
    if np.any(has_lo & has_hi):
        raise ValueError("solve_reduced_many takes one bound per variable at most")
    r = red.r
    bnd = has_lo | has_hi
    free = ~bnd
    sign = np.where(has_hi, -1.0, 1.0)
    shift = np.where(has_lo, lb_s, np.where(has_hi, ub_s, 0.0))
    c0 = c - (r @ shift)[:, None]
    rb = r[:, bnd] * sign[bnd]
    if free.any():
        q, _ = np.linalg.qr(r[:, free])
        rb_p = rb - q @ (q.T @ rb)
        c_p = c0 - q @ (q.T @ c0)
        pinv_free = np.linalg.pinv(r[:, free])
    else:
        rb_p, c_p = rb, c0
    w = np.empty((int(bnd.sum()), c.shape[1]))
    for k in range(c.shape[1]):
        w[:, k] = nnls(rb_p, c_p[:, k], maxiter=50 * r.shape[1])[0]
    z = np.tile(shift[:, None], (1, c.shape[1]))
    z[bnd] += sign[bnd][:, None] * w
    if free.any():
        z[free] = pinv_free @ (c0 - rb @ w)
    return (z / red.scale[:, None]).T
