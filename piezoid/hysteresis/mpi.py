"""Modified Prandtl-Ishlinskii model: play operators followed by one-sided dead zones.

Kuhnen's model as Zareinejad et al. 2009 (Zareinejad et al. 2009) uses it:
``z = S[H[x] + b]`` with the PI part ``H[x] = Σ wh_i F_{r_i}[x]`` and the dead-zone
superposition ``S[v] = Σ ws_j S_{d_j}[v]``, ``S_d[v] = max(v - d, 0)`` (``S_0`` the
identity). The dead zones bend the loop's centre line, so asymmetric loops fit.

Identification (equation error, as Kuhnen's modified PI is identified): with the output shifted to
``z̃ = z - z_min >= 0`` and the *inverse* dead-zone superposition
``S'[z̃] = Σ ws'_j S_{d'_j}[z̃]`` (thresholds ``d'_j`` equally spaced on [0, max z̃)),
the model says ``H[x] + b = S'[z̃]``, which is linear in (wh, b, ws'). Writing ws' through
its partial sums ``c_j = Σ_{k<=j} ws'_k`` (the slopes of S'), ``c_0 = 1`` fixes the
scale and ``c_j > 0`` makes S' increasing and so invertible: a box-bounded linear
least-squares problem. An optional output-error refinement then minimises
``Σ (z - z_min - S'^{-1}[H[x] + b])²`` with an analytic Jacobian.

The inverse model is ``x = H^{-1}[S'[z - z_min] - b]``, both factors analytic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid.errors import ParameterError
from piezoid.hysteresis._lsq import LSAccumulator, bounded_lm
from piezoid.hysteresis.creep import CreepBank, creep_lags
from piezoid.hysteresis.operators import dead_zone, play
from piezoid.hysteresis.pi import (
    PIModel,
    check_identifiable,
    equal_thresholds,
    initial_state,
)

#: Rows per chunk of the least-squares accumulation and the Jacobian products.
LS_CHUNK = 1 << 15

__all__ = ["MPIFit", "MPIModel", "dead_zone_inverse", "fit_mpi"]

#: Smallest slope allowed for the inverse dead-zone superposition (relative to c_0 = 1).
MIN_SLOPE = 1e-3


def dead_zone_inverse(ws: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights and thresholds of the inverse of ``Σ ws_j S_{d_j}``.

    ``ws'_0 = 1/ws_0``, ``ws'_i = -ws_i / ((Σ_{j<=i} ws_j)(Σ_{j<i} ws_j))``,
    ``d'_i = Σ_{j<=i} ws_j (d_i - d_j)``; requires every partial sum > 0.
    """
    ws = np.asarray(ws, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    cum = np.cumsum(ws)
    bad = np.flatnonzero(cum <= 0)
    if bad.size:
        i = int(bad[0])
        raise ParameterError(
            f"not invertible: dead-zone weights ws0 + ... + ws{i} = {cum[i]:.6g} must be > 0"
        )
    out = np.empty_like(ws)
    out[0] = 1.0 / ws[0]
    out[1:] = -ws[1:] / (cum[1:] * cum[:-1])
    d_inv = np.array([np.sum(ws[: i + 1] * (d[i] - d[: i + 1])) for i in range(d.size)])
    return out, d_inv


def _slopes_to_weights(c: np.ndarray) -> np.ndarray:
    return np.diff(c, prepend=0.0)


@dataclass(frozen=True)
class MPIModel:
    """A modified PI model (see the module docstring).

    Attributes
    ----------
    hysteresis : PIModel
        The play part ``H`` (its ``output_offset`` is b).
    dz_thresholds : ndarray, shape (m,)
        ``d'_j`` of the inverse dead-zone superposition S' (unit of z), ``d'_0 = 0``.
    dz_slopes : ndarray, shape (m,)
        ``c_j``: slope of S' above ``d'_j`` (``c_0 = 1``).
    output_min : float
        ``z_min``, the output level S' is measured from.
    """

    hysteresis: PIModel
    dz_thresholds: np.ndarray
    dz_slopes: np.ndarray
    output_min: float

    def s_prime(self, z: np.ndarray) -> np.ndarray:
        """``S'[z - z_min]``: the inverse dead-zone superposition applied to an output."""
        ws_p = _slopes_to_weights(self.dz_slopes)
        return (
            dead_zone(np.asarray(z, dtype=np.float64) - self.output_min, self.dz_thresholds) @ ws_p
        )

    def _s_forward(self) -> tuple[np.ndarray, np.ndarray]:
        return dead_zone_inverse(_slopes_to_weights(self.dz_slopes), self.dz_thresholds)

    def __call__(self, x: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Output ``z = z_min + S'^{-1}[H[x] + b]`` (H with its creep lags, if any)."""
        v = self.hysteresis.predict(x, dt)
        ws, d = self._s_forward()
        return self.output_min + _dz_apply(v, ws, d)

    def predict(self, x: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Forward output for input ``x`` sampled at ``dt`` [s] (needed only with creep)."""
        return self(x, dt)

    def inverse_predict(self, z: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Input that produces output ``z``: ``H^{-1}[S'[z - z_min] - b]``, exact with creep."""
        return self.hysteresis.inverse_predict(self.s_prime(z), dt)

    def to_params(self) -> dict[str, Any]:
        """JSON-ready parameters, with the forward dead-zone weights for reference."""
        ws, d = self._s_forward()
        return {
            "play": self.hysteresis.to_params(),
            "deadzone_inverse": {
                "thresholds": self.dz_thresholds.tolist(),
                "weights": _slopes_to_weights(self.dz_slopes).tolist(),
            },
            "deadzone_forward": {"thresholds": d.tolist(), "weights": ws.tolist()},
            "output_min": self.output_min,
        }

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> MPIModel:
        """Rebuild from :meth:`to_params` output."""
        try:
            h = PIModel.from_params(p["play"])
            d = np.asarray(p["deadzone_inverse"]["thresholds"], dtype=np.float64)
            c = np.cumsum(np.asarray(p["deadzone_inverse"]["weights"], dtype=np.float64))
            zmin = float(p["output_min"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"MPI parameters are incomplete or malformed: {exc}") from None
        if d.size != c.size or d.size == 0:
            raise ParameterError("MPI dead-zone thresholds and weights must be equal-length lists")
        if d[0] != 0 or (np.diff(d) <= 0).any():
            raise ParameterError("MPI dead-zone thresholds must start at 0 and increase")
        bad = np.flatnonzero(c <= 0)
        if bad.size:
            raise ParameterError(f"not invertible: dead-zone weight sum up to ws'{bad[0]} is <= 0")
        return cls(h, d, c, zmin)


def _dz_apply(v: np.ndarray, ws: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``Σ ws_j S_{d_j}[v]`` (S_0 the identity, so slope ws_0 below 0).

    The sum is piecewise linear with knots at the thresholds, so it is evaluated by
    interpolation between the knot values: O(n log m) instead of an n x m matrix.
    """
    knots = np.array([np.sum(ws * np.maximum(dk - d, 0.0)) for dk in d])
    out = np.interp(v, d, knots)
    below = v < d[0]
    out[below] = ws[0] * v[below]
    above = v > d[-1]
    out[above] = knots[-1] + np.sum(ws) * (v[above] - d[-1])
    return out


@dataclass(frozen=True)
class MPIFit:
    """Result of :func:`fit_mpi`.

    Attributes
    ----------
    model : MPIModel
    equation_error_rms : float
        RMS of the equation-error residual ``H[x] + b - S'[z̃]`` (unit of z).
    output_error_rms : float
        RMS of ``z - model(x)`` on the training data (unit of z).
    refined : bool
        Whether the output-error refinement ran.
    fitted : ndarray or None
        ``model(x)`` on the training input (unit of z), computed once for the error above.
    """

    model: MPIModel
    equation_error_rms: float
    output_error_rms: float
    refined: bool
    fitted: np.ndarray | None = None


def fit_mpi(
    x: np.ndarray,
    z: np.ndarray,
    *,
    n_operators: int = 25,
    n_deadzones: int = 15,
    initial: str | np.ndarray = "zero",
    refine: bool = True,
    max_iter: int = 20,
    creep_time_constants: np.ndarray | None = None,
    dt: float | None = None,
) -> MPIFit:
    """Fit a modified PI model (Zareinejad et al. 2009 defaults: 25 play operators, 15 dead zones).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Input (V for a forward model).
    z : ndarray, shape (n,)
        Output (µm for a forward model).
    n_operators, n_deadzones : int
        Numbers of play operators (including r = 0) and dead zones (including d = 0).
    initial : {"zero", "periodic"} or ndarray
        Initial play states.
    refine : bool
        Run the output-error refinement after the equation-error solution.
    max_iter : int
        Iteration limit of the refinement.
    creep_time_constants : ndarray, optional
        τ_j [s] of creep lags of the input added to H (non-negative weights), identified
        jointly; None or empty for none.
    dt : float, optional
        Sample period [s]; required with creep.

    Returns
    -------
    MPIFit
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    z = np.asarray(z, dtype=np.float64).ravel()
    check_identifiable(x, n_operators)
    if n_deadzones < 1:
        raise ParameterError(f"number of dead zones must be >= 1, got {n_deadzones}")
    r = equal_thresholds(x, n_operators)
    y0 = initial_state(x, r, initial)
    taus = np.zeros(0) if creep_time_constants is None else np.asarray(creep_time_constants, float)
    f, _ = play(x, r, y0)
    if taus.size:
        if dt is None:
            raise ParameterError("creep lags need the sample period dt")
        # creep lags enter H like extra operators: same non-negative bound, same place
        f = np.hstack([f, creep_lags(x, taus, dt)])
    zmin = float(z.min())
    zt = z - zmin
    d = float(zt.max()) * np.arange(n_deadzones) / n_deadzones
    # play operators and creep lags (fixed columns, computed once above) share H's bound
    n_p = n_operators + taus.size
    # the equation-error system [F, 1, -(S_j - S_j+1)_(j>=1) | S_0 - S_1] and the PI start
    # [F, 1 | z] are accumulated chunk by chunk (memory independent of the log length)
    eq_acc = LSAccumulator(n_p + n_deadzones)
    pi_acc = LSAccumulator(n_p + 1)
    for s0 in range(0, zt.size, LS_CHUNK):
        e0 = min(s0 + LS_CHUNK, zt.size)
        s = dead_zone(zt[s0:e0], d)
        # columns for the slopes: Σ_j ws'_j S_j = Σ_j c_j (S_j - S_{j+1})
        ds = s - np.concatenate([s[:, 1:], np.zeros((e0 - s0, 1))], axis=1)
        head = np.column_stack([f[s0:e0], np.ones(e0 - s0)])
        eq_acc.add(np.column_stack([head, -ds[:, 1:]]), ds[:, 0])
        if refine:
            pi_acc.add(head, zt[s0:e0])
    lb = np.concatenate([np.zeros(n_p), [-np.inf], np.full(n_deadzones - 1, MIN_SLOPE)])
    ub = np.full(lb.size, np.inf)
    theta, eq_rms = eq_acc.solve(lb, ub)

    def unpack(th: np.ndarray) -> MPIModel:
        wh, b, c_rest = th[:n_operators], float(th[n_p]), th[n_p + 1 :]
        creep = CreepBank(taus, th[n_operators:n_p]) if taus.size else None
        h = PIModel(thresholds=r, weights=wh, initial_state=y0, output_offset=b, creep=creep)
        return MPIModel(h, d, np.concatenate([[1.0], c_rest]), zmin)

    refined = False
    if refine:
        # keep w0 strictly positive so H stays invertible during the search
        lb_ref = lb.copy()
        lb_ref[0] = 1e-9 * max(1.0, abs(theta[0]))
        # second start: dead zones off (c = 1), play weights by output-error LS (a PI fit)
        pi_x, _ = pi_acc.solve(lb_ref[: n_p + 1], ub[: n_p + 1])
        start_pi = np.concatenate([pi_x, np.ones(n_deadzones - 1)])
        starts = [np.clip(theta, lb_ref, ub), np.clip(start_pi, lb_ref, ub)]

        def resid(th: np.ndarray) -> np.ndarray:
            m = unpack(th)
            v = f @ th[:n_p] + th[n_p]
            ws, dd = m._s_forward()
            return _dz_apply(v, ws, dd) - zt

        jbuf = np.empty((min(LS_CHUNK, zt.size), theta.size))
        width = np.diff(np.append(d, np.inf))[1:]

        def normal(th: np.ndarray, res: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            # JᵀJ and Jᵀr over row chunks: the n x p Jacobian is never held
            m = unpack(th)
            ws, dd = m._s_forward()
            jtj = np.zeros((th.size, th.size))
            g_out = np.zeros(th.size)
            for s0 in range(0, zt.size, LS_CHUNK):
                e0 = min(s0 + LS_CHUNK, zt.size)
                fc = f[s0:e0]
                zhat = _dz_apply(fc @ th[:n_p] + th[n_p], ws, dd)
                # slope of S' at zhat: c_k on [d_k, d_k+1); below 0 the first slope
                k = np.clip(np.searchsorted(d, zhat, side="right") - 1, 0, d.size - 1)
                g = 1.0 / m.dz_slopes[k]
                # d zhat / d c_j = -(S_j - S_j+1)[zhat] / slope, where
                # S_j - S_j+1 = clip(zhat - d_j, 0, d_j+1 - d_j)
                jb = jbuf[: e0 - s0]
                np.multiply(fc, g[:, None], out=jb[:, :n_p])
                jb[:, n_p] = g
                seg = np.clip(zhat[:, None] - d[1:], 0.0, width)
                np.multiply(seg, -g[:, None], out=jb[:, n_p + 1 :])
                jtj += jb.T @ jb
                g_out += jb.T @ res[s0:e0]
            return jtj, g_out

        costs = [float(np.sum(resid(s0) ** 2)) for s0 in starts]
        x0 = starts[int(np.argmin(costs))]
        # stop when an accepted step gains less than 1e-6 of the cost: further gains are
        # below what the fit can tell from the data
        best, cost = bounded_lm(
            resid, None, x0, lb_ref, ub, max_iter=max_iter, rtol=1e-6, normal=normal
        )
        if cost < min(costs) or costs[1] < costs[0]:
            theta = best
            refined = True
    model = unpack(theta)
    fitted = model(x, dt)
    oe = float(np.sqrt(np.mean((fitted - z) ** 2)))
    return MPIFit(
        model=model, equation_error_rms=eq_rms, output_error_rms=oe, refined=refined, fitted=fitted
    )
