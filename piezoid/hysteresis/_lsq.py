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
