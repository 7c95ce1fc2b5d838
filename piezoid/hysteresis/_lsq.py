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


def bounded_lstsq(
    a: np.ndarray, b: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> tuple[np.ndarray, float]:
    """``min ||a x - b||`` subject to ``lb <= x <= ub``, for tall ``a`` (n >> p).

    The problem is first reduced by a thin QR factorisation (``||a x - b||² =
    ||R x - Qᵀb||² + const``), so the bounded solver works on a p x p system instead of
    re-factorising the n x p matrix at every active-set change.

    Returns
    -------
    x : ndarray
    rms : float
        RMS of the residual ``a x - b`` over the n rows.
    """
    from scipy.optimize import lsq_linear

    q, r = np.linalg.qr(a, mode="reduced")
    qtb = q.T @ b
    sol = lsq_linear(r, qtb, bounds=(lb, ub), method="bvls")
    resid = a @ sol.x - b
    return sol.x, float(np.sqrt(np.mean(resid**2)))
