"""Transfer-function fit to a frequency response, in the manner of MATLAB's invfreqs.

``G(s) = B(s) / A(s)``, ``deg B = nb``, ``deg A = na``, A monic, s in rad/s. Steps:

1. **Frequency scaling**: s is replaced by s/ω0 with ω0 the geometric mean of the
   fitted frequencies, and every least-squares column is normalised. Without this a
   6th-order fit over 0.5 Hz - 1 kHz has coefficients spanning 1e21 and singular
   normal equations.
2. **Equation error** (Levy): linear least squares on ``Σ w |A(jω) h - B(jω)|²``,
   followed by ``sk_iter`` Sanathanan-Koerner reweightings by ``1/|A_prev(jω)|²``.
3. **Output error** by damped Gauss-Newton on ``V = Σ w |h - B(jω)/A(jω)|²``: the full
   Gauss-Newton step is halved until V decreases.
4. **Stability**: poles in the right half plane are reflected into the left half plane
   (``s -> -conj(s)``), B re-solved for the new A, and the iterations continue.

Stopping rule (what ``tol`` means): iterations stop when the Gauss-Newton step is
small relative to the parameters in the scaled coordinates,
``||Δθ|| <= tol (1 + ||θ||)``, or when no step size lowers V by more than a relative
``tol²`` (the optimum is flat at the floating-point level), or after ``max_iter``
iterations. The rule is scale-free: it does not change when h or ω are rescaled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezoid.errors import FitError, ParameterError

__all__ = ["TFFit", "fit_tf", "freqresp"]


def freqresp(num: np.ndarray, den: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``B(jω) / A(jω)`` for coefficients in descending powers of s (s in rad/s)."""
    s = 1j * np.asarray(omega, dtype=np.float64)
    return np.polyval(num, s) / np.polyval(den, s)


@dataclass(frozen=True)
class TFFit:
    """Result of :func:`fit_tf`.

    Attributes
    ----------
    num, den : ndarray
        Coefficients in descending powers of s (s in rad/s), ``den[0] = 1``.
    cost : float
        ``V = Σ w |h - B/A|²`` at the result.
    rel_error : float
        ``sqrt(V / Σ w |h|²)``: weighted relative error.
    iterations : int
        Gauss-Newton iterations run.
    stop_reason : str
    stable : bool
        All poles have negative real part (a pole at the origin counts as stable).
    omega0 : float
        Frequency scale used [rad/s].
    """

    num: np.ndarray
    den: np.ndarray
    cost: float
    rel_error: float
    iterations: int
    stop_reason: str
    stable: bool
    omega0: float


def _powers(s: np.ndarray, n: int) -> np.ndarray:
    """Columns s^0 .. s^n (ascending)."""
    return s[:, None] ** np.arange(n + 1)[None, :]


def _lstsq_scaled(m: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(m, axis=0)
    norms[norms == 0] = 1.0
    sol, *_ = np.linalg.lstsq(m / norms, rhs, rcond=None)
    return sol / norms


def _stack(z: np.ndarray) -> np.ndarray:
    return np.concatenate([z.real, z.imag], axis=0)


class _Problem:
    """The fit in scaled coordinates: θ = (b_0..b_nb, a_0..a_{na-1}), ascending powers."""

    def __init__(self, s: np.ndarray, h: np.ndarray, w: np.ndarray, nb: int, na: int) -> None:
        self.s, self.h, self.sw = s, h, np.sqrt(w)
        self.nb, self.na = nb, na
        self.pb = _powers(s, nb)
        self.pa = _powers(s, na)

    def split(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        b = theta[: self.nb + 1]
        a = np.concatenate([theta[self.nb + 1 :], [1.0]])
        return b, a

    def ba(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        b, a = self.split(theta)
        return self.pb @ b, self.pa @ a

    def residual(self, theta: np.ndarray) -> np.ndarray:
        bv, av = self.ba(theta)
        return _stack(self.sw * (self.h - bv / av))

    def cost(self, theta: np.ndarray) -> float:
        r = self.residual(theta)
        return float(r @ r)

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Jacobian of the model B/A (weighted, stacked real/imag)."""
        bv, av = self.ba(theta)
        jb = self.pb / av[:, None]
        ja = -(bv / av**2)[:, None] * self.pa[:, : self.na]
        return _stack(self.sw[:, None] * np.hstack([jb, ja]))

    def levy(self, weight: np.ndarray) -> np.ndarray:
        """Equation-error solution with extra weights (Sanathanan-Koerner)."""
        sw = self.sw * np.sqrt(weight)
        m = np.hstack([-self.pb, self.h[:, None] * self.pa[:, : self.na]])
        rhs = -self.h * self.pa[:, self.na]
        return _lstsq_scaled(_stack(sw[:, None] * m), _stack(sw * rhs))

    def b_for(self, a: np.ndarray) -> np.ndarray:
        """Best numerator for a fixed denominator (linear least squares)."""
        av = self.pa @ a
        m = self.sw[:, None] * self.pb / av[:, None]
        return _lstsq_scaled(_stack(m), _stack(self.sw * self.h))


def _reflect(a: np.ndarray) -> tuple[np.ndarray, bool]:
    """Monic A (ascending) with right-half-plane roots reflected; whether any were."""
    roots = np.roots(a[::-1])
    bad = roots.real > 0
    if not bad.any():
        return a, False
    roots = np.where(bad, -roots.conj(), roots)
    return np.real(np.poly(roots))[::-1], True


def _sk_start(prob: _Problem, extra: np.ndarray, sk_iter: int) -> np.ndarray | None:
    """Levy solution and Sanathanan-Koerner reweightings, with extra weights."""
    extra = np.where(np.isfinite(extra), extra, 0.0)
    theta = prob.levy(extra)
    for _ in range(sk_iter):
        _, av = prob.ba(theta)
        sk = extra / np.maximum(np.abs(av) ** 2, 1e-300)
        theta = prob.levy(sk / sk.max())
    return theta if np.all(np.isfinite(theta)) else None


def _gauss_newton(
    prob: _Problem, theta: np.ndarray, max_iter: int, tol: float, stabilise
) -> tuple[float, np.ndarray, int, str]:
    """Damped Gauss-Newton with step halving; returns (cost, θ, iterations, reason)."""
    cost = prob.cost(theta)
    stop = f"iteration limit ({max_iter})"
    it = 0
    while it < max_iter:
        it += 1
        step = _lstsq_scaled(prob.jacobian(theta), prob.residual(theta))
        mu = 1.0
        accepted = False
        for _ in range(40):
            cand = stabilise(theta + mu * step)
            c = prob.cost(cand)
            if np.isfinite(c) and c < cost:
                accepted = True
                break
            mu *= 0.5
        if not accepted:
            stop = "converged: no step lowers the cost"
            break
        gain = (cost - c) / max(cost, np.finfo(float).tiny)
        size = mu * np.linalg.norm(step)
        theta, cost = cand, c
        if size <= tol * (1.0 + np.linalg.norm(theta)):
            stop = f"converged: step below tol={tol:g}"
            break
        if gain < tol * tol:
            stop = f"converged: cost decrease below tol²={tol * tol:g}"
            break
    return cost, theta, it, stop


def fit_tf(
    omega: np.ndarray,
    h: np.ndarray,
    nb: int,
    na: int,
    *,
    weights: np.ndarray | None = None,
    max_iter: int = 50,
    tol: float = 1e-8,
    sk_iter: int = 3,
    stable: bool = True,
) -> TFFit:
    """Fit ``B(s)/A(s)`` to a frequency response (see the module docstring).

    Parameters
    ----------
    omega : ndarray, shape (m,)
        Frequencies [rad/s], positive.
    h : ndarray of complex, shape (m,)
        Measured response.
    nb, na : int
        Numerator and denominator degrees (``0 <= nb <= na``, ``na >= 1``).
    weights : ndarray, shape (m,), optional
        Non-negative weights of ``|h - B/A|²`` (invfreqs' ``wt``); default ones.
    max_iter : int
        Gauss-Newton iterations (invfreqs' ``iter``; seed 002 uses 50).
    tol : float
        Relative step tolerance (invfreqs' ``tol``; seed 002 uses 1e-8).
    sk_iter : int
        Sanathanan-Koerner reweightings of the equation-error start.
    stable : bool
        Reflect right-half-plane poles (on by default).

    Returns
    -------
    TFFit

    Raises
    ------
    ParameterError
        Bad orders, too few points, non-finite or non-positive inputs.
    FitError
        When the equation-error start fails.
    """
    w_rad = np.asarray(omega, dtype=np.float64).ravel()
    hh = np.asarray(h, dtype=np.complex128).ravel()
    if not (isinstance(nb, int) and isinstance(na, int)) or na < 1 or nb < 0 or nb > na:
        raise ParameterError(f"orders must satisfy 0 <= nb <= na and na >= 1, got nb={nb}, na={na}")
    n_par = nb + 1 + na
    if w_rad.size != hh.size:
        raise ParameterError(f"omega and h differ in length: {w_rad.size} vs {hh.size}")
    if 2 * w_rad.size < n_par:
        raise ParameterError(
            f"{w_rad.size} frequency points give {2 * w_rad.size} real equations, fewer than "
            f"the {n_par} parameters of nb={nb}, na={na}"
        )
    if not (np.all(np.isfinite(w_rad)) and np.all(np.isfinite(hh))):
        raise ParameterError("frequency response contains NaN or inf")
    if (w_rad <= 0).any():
        raise ParameterError("frequencies must be positive")
    wt = np.ones(w_rad.size) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
    if wt.size != w_rad.size or (wt < 0).any() or not np.all(np.isfinite(wt)) or not wt.any():
        raise ParameterError("weights must be finite, non-negative, one per frequency, not all 0")
    omega0 = float(np.exp(np.mean(np.log(w_rad))))
    prob = _Problem(1j * w_rad / omega0, hh, wt, nb, na)

    def stabilise(th: np.ndarray) -> np.ndarray:
        if not stable:
            return th
        _, a = prob.split(th)
        a2, moved = _reflect(a)
        if not moved:
            return th
        return np.concatenate([prob.b_for(a2), a2[:-1]])

    # two equation-error starts: the given weights, and relative weights 1/|h|² (well
    # posed when |h| spans decades, as with an integrator); Gauss-Newton from each
    rel = 1.0 / np.maximum(np.abs(hh) ** 2, 1e-300)
    starts = [np.ones(w_rad.size), rel / (wt * rel).max() / np.maximum(wt, 1e-300)]
    best: tuple[float, np.ndarray, int, str] | None = None
    for extra0 in starts:
        theta0 = _sk_start(prob, extra0, sk_iter)
        if theta0 is None:
            continue
        c, th, it, stop = _gauss_newton(prob, stabilise(theta0), max_iter, tol, stabilise)
        if best is None or c < best[0]:
            best = (c, th, it, stop)
    if best is None:
        raise FitError("the equation-error start is not finite; try lower orders")
    _, theta, it, stop = best

    b, a = prob.split(theta)
    k = np.arange(na + 1)
    den_asc = a * omega0 ** (na - k)
    num_asc = b * omega0 ** (na - np.arange(nb + 1))
    num, den = num_asc[::-1], den_asc[::-1]
    poles = np.roots(den)
    v = float(np.sum(wt * np.abs(hh - freqresp(num, den, w_rad)) ** 2))
    ref = float(np.sum(wt * np.abs(hh) ** 2))
    return TFFit(
        num=num,
        den=den,
        cost=v,
        rel_error=float(np.sqrt(v / ref)) if ref > 0 else float("nan"),
        iterations=it,
        stop_reason=stop,
        stable=bool(np.all(poles.real <= 0)),
        omega0=omega0,
    )
