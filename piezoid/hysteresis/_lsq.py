"""A small bounded Levenberg-Marquardt for the output-error refinements.

Works on the normal equations (JᵀJ is p x p with p the number of parameters, a few
dozen here), so each iteration costs one Jacobian and one small solve however long the
log: far cheaper than a trust-region method that factorises the n x p Jacobian.
Bounds are kept by an active set: a parameter sitting on a bound whose gradient
points outward is held there for the step, the others move, and the step is clipped.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["bounded_lm"]


def bounded_lm(
    fun: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    *,
    max_iter: int = 30,
    rtol: float = 1e-10,
) -> tuple[np.ndarray, float]:
    """Minimise ``Σ fun(x)²`` with ``lb <= x <= ub``.

    Returns
    -------
    x : ndarray
        The best parameters found (never worse than ``x0``).
    cost : float
        ``Σ fun(x)²`` there.
    """
    x = np.clip(np.asarray(x0, dtype=np.float64), lb, ub)
    r = fun(x)
    cost = float(r @ r)
    mu = 1e-3
    for _ in range(max_iter):
        j = jac(x)
        jtj = j.T @ j
        g = j.T @ r
        scale = np.maximum(np.diag(jtj), 1e-300)
        held = ((x <= lb) & (g > 0)) | ((x >= ub) & (g < 0))
        free = np.flatnonzero(~held)
        if free.size == 0:
            break
        sub = jtj[np.ix_(free, free)]
        improved = False
        rel = 0.0
        for _ in range(12):
            step = np.zeros_like(x)
            try:
                step[free] = np.linalg.solve(sub + mu * np.diag(scale[free]), -g[free])
            except np.linalg.LinAlgError:
                mu *= 10.0
                continue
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


def bounded_lstsq(
    a: np.ndarray, b: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> tuple[np.ndarray, float]:
    """``min ||a x - b||`` subject to ``lb <= x <= ub``, for tall ``a`` (n >> p).

    Each variable may have a lower bound, an upper bound or none (not both). The problem
    is reduced by a QR factorisation of ``[a b]`` (``||a x - b||² = ||R x - Qᵀb||² + const``) and
    the bounds are shifted to ``z >= 0`` for a Lawson-Hanson active-set solve on the
    p x p system (no scipy.optimize import, which costs half a second).

    Returns
    -------
    x : ndarray
    rms : float
        RMS of the residual ``a x - b`` over the n rows.
    """
    lb = np.asarray(lb, dtype=np.float64)
    ub = np.asarray(ub, dtype=np.float64)
    has_lo, has_hi = np.isfinite(lb), np.isfinite(ub)
    if np.any(has_lo & has_hi):
        raise ValueError("bounded_lstsq takes one bound per variable at most")
    # R of [a b] without forming Q: its last column is Qᵀb (same Householder reflections),
    # about half the work of the reduced QR plus Qᵀb
    p = a.shape[1]
    if a.shape[0] > p:
        raug = np.linalg.qr(np.column_stack([a, b]), mode="r")
        r, qtb = raug[:p, :p], raug[:p, p]
    else:
        q, r = np.linalg.qr(a, mode="reduced")
        qtb = q.T @ b
    # x = shift + sign * z with z >= 0 where bounded, sign = +1 (lower) or -1 (upper)
    sign = np.where(has_hi, -1.0, 1.0)
    shift = np.where(has_lo, lb, np.where(has_hi, ub, 0.0))
    rs = r * sign
    z = _nnls_partial(rs, qtb - r @ shift, has_lo | has_hi)
    x = shift + sign * z
    resid = a @ x - b
    return x, float(np.sqrt(np.mean(resid**2)))
