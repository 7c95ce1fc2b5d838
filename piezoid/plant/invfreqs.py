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
5. **Dead time** (``delay``): the model becomes ``B(s)/A(s)·e^(-sτ)``. A given τ is
   removed from the data (``h·e^(jωτ)``) and the rational part fitted as above. With
   ``delay="auto"`` τ is one more Gauss-Newton parameter, fitted jointly with B and A
   (τ >= 0), from several starts: the fit without delay (τ = 0), and equation-error
   starts on the data with the delay estimated from the high-frequency phase slope
   removed. The lowest cost wins, so the delayed fit is never worse than the fit
   without delay on the same data.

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
    delay_s : float
        Dead time τ [s] of ``B/A·e^(-sτ)``; 0 without delay.
    """

    num: np.ndarray
    den: np.ndarray
    cost: float
    rel_error: float
    iterations: int
    stop_reason: str
    stable: bool
    omega0: float
    delay_s: float = 0.0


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
        self.omega0 = 1.0  # the frequency scale of s [rad/s], set by fit_tf
        self.nb, self.na = nb, na
        self.pb = _powers(s, nb)
        self.pa = _powers(s, na)

    def split(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        b = theta[: self.nb + 1]
        a = np.concatenate([theta[self.nb + 1 : self.nb + 1 + self.na], [1.0]])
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


#: Delay phase [rad] at the top fitted frequency below which the fit without delay, with
#: τ fitted from 0, is the only start (3°: the delay hardly shapes the fit there).
_DELAY_PHASE_RAD = np.radians(3.0)


class _DelayProblem(_Problem):
    """θ = (b, a, τ·ω0): the model ``B/A·e^(-sτ)`` with the delay as last parameter.

    In the scaled variable ``s' = jω/ω0`` the delay term is ``e^(-s'·τ')``, τ' = τ ω0.
    """

    def _delay(self, theta: np.ndarray) -> np.ndarray:
        return np.exp(-self.s * theta[-1])

    def residual(self, theta: np.ndarray) -> np.ndarray:
        bv, av = self.ba(theta)
        return _stack(self.sw * (self.h - bv / av * self._delay(theta)))

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        bv, av = self.ba(theta)
        e = self._delay(theta)
        model = bv / av * e
        jb = self.pb * (e / av)[:, None]
        ja = -(model / av)[:, None] * self.pa[:, : self.na]
        jt = (-self.s * model)[:, None]
        return _stack(self.sw[:, None] * np.hstack([jb, ja, jt]))


def phase_slope_delay(omega: np.ndarray, h: np.ndarray) -> float:
    """Dead time [s] from the phase slope over the top third of the band (a start value).

    The unwrapped phase of ``h`` [rad] against ω [rad/s] is fitted by a straight line
    through the top third of the points, where the rational part's phase is taken as
    settled; minus its slope is the delay. Never negative. Resonances in that range
    bias it upwards, so it only seeds the joint fit.
    """
    w = np.asarray(omega, dtype=np.float64)
    ph = np.unwrap(np.angle(h))
    k = max(2, w.size // 3)
    ww, pp = w[-k:], ph[-k:]
    slope = np.polyfit(ww, pp, 1)[0]
    return float(max(0.0, -slope))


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
            if mu < 0.1 and abs(c - cost) <= 1e-14 * cost:
                break  # shorter steps change the cost only at rounding level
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
    delay: float | str | None = None,
    start: TFFit | None = None,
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
        Gauss-Newton iterations (invfreqs' ``iter``; Li et al. 2019 uses 50).
    tol : float
        Relative step tolerance (invfreqs' ``tol``; Li et al. 2019 uses 1e-8).
    sk_iter : int
        Sanathanan-Koerner reweightings of the equation-error start.
    stable : bool
        Reflect right-half-plane poles (on by default).
    delay : None, float or "auto"
        Dead time of the model ``B/A·e^(-sτ)``: None or 0 for none, a number for a
        fixed τ [s], ``"auto"`` to fit τ jointly with B and A (see the module docstring).
    start : TFFit, optional
        A model of the same orders (e.g. the fit over a wider band) used as one more
        Gauss-Newton start; the lowest cost wins, so the result is never worse on these
        data than ``start`` itself. With ``delay="auto"`` its delay is the start of τ.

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
    tau_fixed = 0.0
    if isinstance(delay, str):
        if delay != "auto":
            raise ParameterError(f"delay must be a number of seconds or 'auto', got {delay!r}")
    elif delay is not None:
        tau_fixed = float(delay)
        if not (np.isfinite(tau_fixed) and tau_fixed >= 0):
            raise ParameterError(f"delay must be a finite number >= 0 s, got {delay}")
        hh = hh * np.exp(1j * w_rad * tau_fixed)
    omega0 = float(np.exp(np.mean(np.log(w_rad))))
    prob = _Problem(1j * w_rad / omega0, hh, wt, nb, na)
    prob.omega0 = omega0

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
    tau = tau_fixed
    if delay == "auto":
        best, tau = _fit_delay(prob, best, w_rad, hh, wt, sk_iter, max_iter, tol, stable)
    if start is not None:
        best, tau = _from_start(prob, start, best, tau, delay == "auto", max_iter, tol, stable)
    _, theta, it, stop = best

    b, a = prob.split(theta)
    k = np.arange(na + 1)
    den_asc = a * omega0 ** (na - k)
    num_asc = b * omega0 ** (na - np.arange(nb + 1))
    num, den = num_asc[::-1], den_asc[::-1]
    poles = np.roots(den)
    h_meas = np.asarray(h, dtype=np.complex128).ravel()
    model = freqresp(num, den, w_rad) * np.exp(-1j * w_rad * tau)
    v = float(np.sum(wt * np.abs(h_meas - model) ** 2))
    ref = float(np.sum(wt * np.abs(h_meas) ** 2))
    return TFFit(
        num=num,
        den=den,
        cost=v,
        rel_error=float(np.sqrt(v / ref)) if ref > 0 else float("nan"),
        iterations=it,
        stop_reason=stop,
        stable=bool(np.all(poles.real <= 0)),
        omega0=omega0,
        delay_s=float(tau),
    )


def _delay_stabiliser(dprob: _DelayProblem, stable: bool):
    """Keep τ >= 0 and, when ``stable``, reflect unstable poles (B re-solved for them)."""

    def stabilise(th: np.ndarray) -> np.ndarray:
        th = th.copy()
        th[-1] = max(th[-1], 0.0)
        if not stable:
            return th
        _, a = dprob.split(th)
        a2, moved = _reflect(a)
        if not moved:
            return th
        shifted = _Problem(
            dprob.s, dprob.h * np.exp(dprob.s * th[-1]), dprob.sw**2, dprob.nb, dprob.na
        )
        return np.concatenate([shifted.b_for(a2), a2[:-1], th[-1:]])

    return stabilise


def _scaled(fit: TFFit, omega0: float, nb: int, na: int) -> np.ndarray:
    """θ of a fitted model in the scaled coordinates of frequency scale ``omega0``."""
    num, den = np.asarray(fit.num, float), np.asarray(fit.den, float)
    if num.size != nb + 1 or den.size != na + 1:
        raise ParameterError(
            f"start model has orders nb={num.size - 1}, na={den.size - 1}; the fit has "
            f"nb={nb}, na={na}"
        )
    den = den / den[0]
    b = num[::-1] / omega0 ** (na - np.arange(nb + 1))
    a = den[::-1][:-1] / omega0 ** (na - np.arange(na))
    return np.concatenate([b, a])


def _from_start(
    prob: _Problem,
    start: TFFit,
    best: tuple[float, np.ndarray, int, str],
    tau: float,
    fit_delay: bool,
    max_iter: int,
    tol: float,
    stable: bool,
) -> tuple[tuple[float, np.ndarray, int, str], float]:
    """Gauss-Newton from a given model; keep it when it beats ``best`` (τ [s] with it)."""
    theta0 = _scaled(start, prob.omega0, prob.nb, prob.na)
    if fit_delay:
        # best[0] is already the cost of the delayed model (τ fitted)
        dprob = _DelayProblem(prob.s, prob.h, prob.sw**2, prob.nb, prob.na)
        th = np.concatenate([theta0, [max(start.delay_s, 0.0) * prob.omega0]])
        stab = _delay_stabiliser(dprob, stable)
        c, th, it, stop = _gauss_newton(dprob, stab(th), max_iter, tol, stab)
        if c < best[0]:
            return (c, th[:-1], it, stop), float(th[-1] / prob.omega0)
        return best, tau

    def stab(th: np.ndarray) -> np.ndarray:
        if not stable:
            return th
        _, a = prob.split(th)
        a2, moved = _reflect(a)
        return np.concatenate([prob.b_for(a2), a2[:-1]]) if moved else th

    c, th, it, stop = _gauss_newton(prob, stab(theta0), max_iter, tol, stab)
    return ((c, th, it, stop) if c < best[0] else best), tau


def _fit_delay(
    prob: _Problem,
    no_delay: tuple[float, np.ndarray, int, str],
    w_rad: np.ndarray,
    hh: np.ndarray,
    wt: np.ndarray,
    sk_iter: int,
    max_iter: int,
    tol: float,
    stable: bool,
) -> tuple[tuple[float, np.ndarray, int, str], float]:
    """Joint Gauss-Newton over (B, A, τ) from several starts; the best result and τ [s]."""
    omega0 = prob.omega0
    dprob = _DelayProblem(prob.s, hh, wt, prob.nb, prob.na)
    stabilise = _delay_stabiliser(dprob, stable)

    # start 1: the fit without delay, τ = 0; enough when the data show no delay
    best = _gauss_newton(
        dprob, stabilise(np.concatenate([no_delay[1], [0.0]])), max_iter, tol, stabilise
    )
    w_max = float(np.max(w_rad))
    if best[1][-1] / omega0 * w_max < _DELAY_PHASE_RAD:
        return (best[0], best[1][:-1], best[2], best[3]), float(best[1][-1] / omega0)
    # a delay worth 3° or more at the top of the band: also start from the delay-removed
    # data (equation error), at the phase-slope delay and at the delay just found, and
    # from the no-delay fit with the phase-slope delay
    starts = []
    for tau0 in sorted({phase_slope_delay(w_rad, hh) * omega0, float(best[1][-1])}):
        if tau0 <= 0:
            continue
        shifted = _Problem(prob.s, hh * np.exp(prob.s * tau0), wt, prob.nb, prob.na)
        th0 = _sk_start(shifted, np.ones(hh.size), sk_iter)
        if th0 is not None:
            starts.append(np.concatenate([th0, [tau0]]))
        if tau0 != best[1][-1]:
            starts.append(np.concatenate([no_delay[1], [tau0]]))
    for th in starts:
        c, th, it, stop = _gauss_newton(dprob, stabilise(th), max_iter, tol, stabilise)
        if c < best[0]:
            best = (c, th, it, stop)
    return (best[0], best[1][:-1], best[2], best[3]), float(best[1][-1] / omega0)
