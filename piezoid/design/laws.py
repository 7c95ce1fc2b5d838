"""Controller artifacts as per-sample discrete laws, for closed-loop simulation.

A ``controller`` document (the artifact, or the body a design is about to become)
becomes ``law(r, rdot, rddot, y, u_ff) -> u``: PAVPF and PVPF run their stored
difference equations, PID (and multirate) its back-calculation law, RC the PID with the
repetitive block added, SMC and backstepping their own nonlinear laws. The output is
saturated to the amplifier range.

Every law adds the inverse-hysteresis feedforward ``u_ff`` [V]: ``u = sat(u_ff + u_fb)``.
The model-based laws (SMC, backstepping) contain a static inverse of their own linear
model, ``r / K`` (K the model's DC gain [µm/V]); with a feedforward
(``with_feedforward=True``) that term is replaced by ``u_ff``, as the PI + ISMC paper puts the
inverse Prandtl-Ishlinskii compensator in front of its sliding-mode law and del Rio et al. 2025 its
inverse network in front of backstepping. Each law is a small state machine (a class
whose ``__call__`` is one sample) so it can be written out for a target as it stands.

SMC and backstepping designs carry a disturbance observer (gain ``omega_o`` [rad/s], the
full identified plant in ``extra.full_plant``): a state observer of the full plant extended
by a constant input disturbance, whose estimate [V] is subtracted from the drive. The
feedforward leaves an error of about 1 µm RMS on the sample stage (hysteresis and creep the
inverse model misses), almost all of it below 30 Hz; that is what limits every loop on the
validation's references, and the observer removes it at the observer's bandwidth rather
than at the integral gain a lightly damped resonance allows. An SMC design on a plant with
a second-order reduction uses :class:`SMC2Law` (the sliding surface of the second-order
model, ``extra.sliding_surface = "second_order"``), else the PI + ISMC paper's
first-order law :class:`SMCLaw`.

:func:`controller_law` returns a :class:`FeedbackLaw`: ``start(y0, u0)`` makes the next
output the present drive (a bumpless start, :mod:`piezoid.design.bumpless`), and a slew
limit narrows the rails each law saturates to. The validation loop and the exported C
controller both start and limit the laws this way.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from piezoid.design.bumpless import BumplessStart, bumpless_wrapper, law_pack, slew_rails
from piezoid.errors import FitError, ParameterError

__all__ = [
    "BacksteppingLaw",
    "DisturbanceObserver",
    "FeedbackLaw",
    "SMC2Law",
    "SMCLaw",
    "bumpless_wrapper",
    "controller_law",
    "law_pack",
    "observer_matrices",
    "rc_filter_taps",
]


def _sign(x: float) -> float:
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


class _Filter:
    """``a y = b e`` in powers of z^-1, one sample per call."""

    def __init__(self, b: list[float], a: list[float]) -> None:
        self.b = np.asarray(b, float)
        self.a = np.asarray(a, float)
        self.e = np.zeros(self.b.size)
        self.y = np.zeros(max(self.a.size - 1, 0))

    def dc_gain(self) -> float:
        """``sum(b) / sum(a)``, 0 for a filter with a pole at z = 1 (an integrator)."""
        den = float(self.a.sum())
        return float(self.b.sum()) / den if abs(den) > 1e-12 * np.abs(self.a).sum() else 0.0

    def prime(self, x0: float) -> None:
        """At rest under a constant input ``x0`` (an integrator's output starts at 0)."""
        self.e[:] = x0
        self.y[:] = x0 * self.dc_gain()

    def __call__(self, e: float) -> float:
        self.e[1:] = self.e[:-1]
        self.e[0] = e
        out = float(self.b @ self.e - (self.a[1:] @ self.y if self.y.size else 0.0))
        if self.y.size:
            self.y[1:] = self.y[:-1]
            self.y[0] = out
        return out

    def pack(self) -> list[float]:
        """Coefficients and state in the layout of :mod:`piezoid.kernels` (filter)."""
        return [self.b.size, self.y.size, *self.b, *self.a[1 : 1 + self.y.size], *self.e, *self.y]


def rc_filter_taps(order: int) -> list[float]:
    """Zero-phase binomial low-pass ``((z^-1 + 2 + z) / 4)^order`` as 2 order + 1 taps."""
    taps = np.ones(1)
    for _ in range(order):
        taps = np.convolve(taps, [0.25, 0.5, 0.25])
    return [float(v) for v in taps]


class _Repetitive:
    """``kR Q z^(-N+m) / (1 - Q z^(-N))`` on the error: an internal model of period N.

    Q is the paper's ``Gf = (1-alpha) / (1 - alpha z^-1)`` or, with a gain ``q_order`` = p,
    the zero-phase low-pass ``((z^-1 + 2 + z)/4)^p`` (its p samples of look-ahead come
    from the memory, a period back). The lead m < N is realised by running the memory m
    samples ahead. State: ring buffers of the memory input x = q + e and of q. Per sample k::

        q[k+m] = Q{x}[k+m-N]                  (alpha q[k+m-1] + (1-alpha) x[k+m-N] for Gf)
        x[k] = q[k] + e[k]
        u_rc = kR q[k+m]
    """

    def __init__(self, g: dict[str, float]) -> None:
        self.n, self.kr = int(g["N"]), g["kR"]
        self.alpha = g.get("alpha", 0.0)
        p = int(g.get("q_order", 0))
        self.taps = rc_filter_taps(p) if p > 0 else []
        self.p = p
        self.m = min(max(int(g["m1"]), 0), self.n - 1 - p)
        self.size = self.n + 2 * p + 1
        self.x = [0.0] * self.size
        self.q = [0.0] * self.n
        self.q_ahead = 0.0
        self.k = 0

    def _ahead(self) -> None:
        j = self.k + self.m  # the memory sample computed now, used m samples later
        base = j - self.n
        if self.taps:
            val = 0.0
            for i, c in enumerate(self.taps):
                idx = base - self.p + i
                if idx >= 0:
                    val += c * self.x[idx % self.size]
            self.q_ahead = val
        else:
            old = self.x[base % self.size] if base >= 0 else 0.0
            self.q_ahead = self.alpha * self.q_ahead + (1 - self.alpha) * old
        self.q[j % self.n] = self.q_ahead

    def __call__(self, e: float) -> float:
        k = self.k
        if self.m == 0:
            self._ahead()
        self.x[k % self.size] = self.q[k % self.n] + e
        if self.m > 0:
            self._ahead()
        self.k = k + 1
        return self.kr * self.q_ahead

    def pack(self) -> list[float]:
        """Parameters and memory in the layout of :mod:`piezoid.kernels` (repetitive block)."""
        head = [self.n, self.kr, self.alpha, self.p, self.m, self.size, self.k, self.q_ahead]
        return [*head, *self.taps, *self.x, *self.q]


#: Damping the observer gives the plant's lightly damped pole pairs (its error dynamics).
OBSERVER_DAMPING = 0.7


def observer_matrices(
    full: tuple[list[float], list[float]], ts: float, omega_o: float
) -> dict[str, np.ndarray]:
    """Disturbance-observer matrices on the full identified plant, sampled by ZOH at ts.

    The plant's state x (a state-space form of the identified num/den, V -> µm) is
    extended by a constant input disturbance d [V]: ``x+ = A x + B (p + d)``, ``d+ = d``,
    ``y = C x``. The current-estimate gain L puts the estimation error's poles at the
    plant's poles with the lightly damped pairs raised to :data:`OBSERVER_DAMPING` (same
    natural frequency) and the disturbance's at ``-omega_o`` [rad/s], mapped by
    ``z = exp(s ts)``. Returns ``A``, ``B``, ``C`` (extended), ``L`` and ``x_rest``: the
    plant state at rest per µm of output (the observer starts there). The placement is
    kept for the process by (plant, ts, omega_o); each call gets its own arrays.
    """
    key = (tuple(map(float, full[0])), tuple(map(float, full[1])), float(ts), float(omega_o))
    if key not in _OBSERVERS:
        if len(_OBSERVERS) >= 64:
            _OBSERVERS.clear()
        _OBSERVERS[key] = _observer_matrices(full, ts, omega_o)
    return {k: v.copy() for k, v in _OBSERVERS[key].items()}


_OBSERVERS: dict[tuple, dict[str, np.ndarray]] = {}


def _observer_matrices(
    full: tuple[list[float], list[float]], ts: float, omega_o: float
) -> dict[str, np.ndarray]:
    from scipy.signal import place_poles

    from piezoid.design.discrete_plant import DiscretePlant

    num, den = list(full[0]), list(full[1])
    dp = DiscretePlant.from_tf(num, den, ts)
    if abs(dp.d) > 0 or not np.isfinite(dp.dc) or dp.dc <= 0:
        raise FitError(
            "the disturbance observer needs a strictly proper plant with a finite positive DC gain"
        )
    from scipy.linalg import matrix_balance

    # a diagonal change of state scale: the companion form's states span many decades,
    # which makes the pole placement (and a single-precision target) lose digits
    _, (scale, _) = matrix_balance(dp.a, permute=False, separate=True)
    n = dp.a.shape[0]
    a = np.zeros((n + 1, n + 1))
    a[:n, :n], a[:n, n], a[n, n] = dp.a * scale[None, :] / scale[:, None], dp.b / scale, 1.0
    b = np.r_[dp.b / scale, 0.0]
    c = np.r_[dp.c * scale, 0.0]
    poles = []
    for p in np.roots(np.asarray(den, float)):
        w = abs(p)
        if abs(p.imag) > 1e-9 * w:
            xi = max(-p.real / w, OBSERVER_DAMPING)
            p = complex(-xi * w, np.sign(p.imag) * w * np.sqrt(1 - xi * xi))
        poles.append(p)
    poles.append(complex(-omega_o, 0.0))
    zp = np.exp(np.asarray(poles) * ts)
    # place_poles needs distinct poles: nudge any that coincide
    for i in range(zp.size):
        while np.any(np.abs(zp[:i] - zp[i]) < 1e-6):
            zp[i] *= 1 - 1e-4
    ca = (c @ a).reshape(-1, 1)
    gain = place_poles(a.T, ca, zp).gain_matrix.ravel()
    err = np.sort_complex(np.linalg.eigvals(a - np.outer(gain, c @ a)))
    if not np.allclose(err, np.sort_complex(zp), rtol=1e-3, atol=1e-6):
        raise FitError("the disturbance observer's poles could not be placed (ill-conditioned)")
    x_rest = np.r_[dp.steady_state(1.0 / dp.dc) / scale, 0.0]
    return {"A": a, "B": b, "C": c, "L": gain, "x_rest": x_rest, "K": np.array(dp.dc)}


def velocity_filter_pole(omega_m2: float, ts: float) -> float:
    """The velocity estimate's low-pass pole, ``exp(-Ts min(4 omega_m, 0.5 / Ts))``.

    omega_m2 [rad²/s²] is the model's omega_m², ts [s] the sample period.
    """
    return float(np.exp(-ts * min(4 * np.sqrt(omega_m2), 0.5 / ts)))


class DisturbanceObserver:
    """The input-disturbance observer of :func:`observer_matrices`, one sample per call.

    ``correct(y)`` folds the measurement y [µm] into the estimate and returns the
    disturbance estimate d [V] (the first call starts the plant's state at rest at y);
    ``predict(p)`` moves the estimate one sample on under the model input p [V]: the
    drive the model sees, ``u - u_ff + r / K`` with a feedforward (the feedforward is
    meant to make the stage's static output r) and ``u`` without one.
    """

    def __init__(self, full: tuple[list[float], list[float]], ts: float, omega_o: float) -> None:
        m = observer_matrices(full, ts, omega_o)
        self.a, self.b, self.c, self.gain = m["A"], m["B"], m["C"], m["L"]
        self.x_rest, self.K = m["x_rest"], float(m["K"])
        self.xbar: np.ndarray | None = None
        self.xhat = np.zeros(self.a.shape[0])

    def start(self, y: float, p0: float) -> None:
        """Start at rest at ``y`` [µm] under the model input ``p0`` [V], the disturbance
        estimate being what holds the model there, ``y / K - p0`` (a bumpless start)."""
        self.xbar = self.x_rest * y
        self.xbar[-1] = y / self.K - p0

    def correct(self, y: float) -> float:
        if self.xbar is None:
            self.xbar = self.x_rest * y
        self.xhat = self.xbar + self.gain * (y - float(self.c @ self.xbar))
        return float(self.xhat[-1])

    def predict(self, p: float) -> None:
        self.xbar = self.a @ self.xhat + self.b * p

    def pack(self) -> list[float]:
        """Matrices and estimate in the layout of :mod:`piezoid.kernels` (observer)."""
        n1 = self.a.shape[0]
        xbar = np.zeros(n1) if self.xbar is None else self.xbar
        return [
            n1,
            self.K,
            float(self.xbar is not None),
            *self.a.ravel(),
            *self.b,
            *self.c,
            *self.gain,
            *self.x_rest,
            *xbar,
            *self.xhat,
        ]


def _obs_pack(obs: DisturbanceObserver | None) -> list[float]:
    return [0.0] if obs is None else [1.0, *obs.pack()]


class SMCLaw(BumplessStart):
    """Discrete integral sliding-mode law (the PI + ISMC paper) on the model K / (T s + 1).

    State: the error integral ``ie`` of the sliding variable, the averaged switching term
    ``psi`` and the integral term ``ui`` [V]. Per sample::

        e = r - y;  ie += Ts e;  S = e + lam ie
        psi = a psi + (1 - a) eta sat(S / phi)     (a = exp(-Ts / tau); sign(S) if phi = 0)
        ui += Ts ki e
        u_fb = T (rdot + lam e + psi) / K + ui
        u = sat(u_ff + u_fb)      with a feedforward, else sat(r / K + u_fb)

    ``ki`` [V/(µm s)] is an integral term of its own beside the sliding-mode law: in seed
    001's law the only integral action is the averaged switch acting on ``lam ie``, tied
    to the proportional gain ``T lam / K``, and on a lightly damped plant that tie leaves
    almost none (``ki = 0`` is the PI + ISMC paper's law). ``ie`` is not updated while the output
    saturates, nor while the switch is saturated (|S| > phi) and integrating would push S
    further out; ``ui`` is not updated while the output saturates (conditional
    integration: no wind-up against the amplifier's rails or the switching bound eta).
    """

    def __init__(
        self,
        g: dict[str, float],
        first: dict[str, float],
        ts: float,
        v_range: tuple[float, float],
        observer: DisturbanceObserver | None = None,
    ):
        self.obs = observer
        self.lam, self.eta, self.tau = g["lam"], g["eta"], g["tau"]
        self.phi = g.get("phi", 0.0)
        self.ki = g.get("ki", 0.0)
        self.T, self.K, self.ts = first["T"], first["K"], ts
        self.lo, self.hi = v_range
        self.ie = 0.0
        self.ui = 0.0
        self.psi = 0.0
        self.a = float(np.exp(-ts / self.tau))

    def __call__(self, r: float, rdot: float, y: float, u_ff: float | None = None) -> float:
        e = r - y
        ie_prev = self.ie
        s = e + self.lam * (ie_prev + self.ts * e)
        if abs(s) <= max(self.phi, abs(e + self.lam * ie_prev)):
            self.ie = ie_prev + self.ts * e
        else:  # the switch is saturated and integrating would push S further out
            s = e + self.lam * ie_prev
        sw = _sign(s) if s * s >= self.phi * self.phi else s / self.phi
        self.psi = self.a * self.psi + (1 - self.a) * self.eta * sw
        ui_prev = self.ui
        self.ui = ui_prev + self.ts * self.ki * e
        u_fb = self.T * (rdot + self.lam * e + self.psi) / self.K + self.ui
        _start_observer(self, r, y, u_ff)
        dh = 0.0 if self.obs is None else self.obs.correct(y)
        u = _bumpless(self, (r / self.K if u_ff is None else u_ff) - dh + u_fb)
        sat = min(max(u, self.lo), self.hi)
        if sat != u:  # conditional integration: no wind-up against the amplifier's rails
            self.ie, self.ui = ie_prev, ui_prev
        if self.obs is not None:
            self.obs.predict(sat if u_ff is None else sat - u_ff + r / self.obs.K)
        return sat

    def pack(self, use_ff: bool) -> list[float]:
        """Gains and state in the layout of :mod:`piezoid.kernels` (law 3)."""
        g = [self.lam, self.eta, self.tau, self.phi, self.ki, self.T, self.K, self.ts]
        st = [self.lo, self.hi, self.ie, self.ui, self.psi, self.a]
        return [3.0, *g, *st, float(use_ff), *_obs_pack(self.obs)]


class SMC2Law(BumplessStart):
    """Integral sliding mode on the second-order model (relative degree two).

    The PI + ISMC paper's surface ``S = e + lam int(e)`` is that of a first-order model; on
    a stage whose first resonance sits inside the loop's reach the surface has to carry the
    error's rate too (Slotine's ``S = (d/dt + lam)^2 int(e)``), and the equivalent control
    is the second-order model's dynamic inversion of the reference. Model
    ``x'' = -a1 x' - a0 x + delta u`` (a1 = 2 xi omega, a0 = omega^2, K = delta / a0).
    State: the previous measurement, the filtered velocity ``xd`` [µm/s], the error
    integral ``ie`` and the averaged switching term ``psi`` [µm/s²]. Per sample::

        xd = alpha xd + (1 - alpha) (y - y_prev) / Ts
        e = r - y;  edot = rdot - xd;  ie += Ts e
        S = edot + 2 lam e + lam^2 ie
        psi = a psi + (1 - a) eta sat(S / phi)             (a = exp(-Ts / tau))
        w = (rddot + a1 xd + a0 y + 2 lam edot + lam^2 e + psi) / delta
        u = sat(w - r / K + u_ff - d)   with a feedforward, else sat(w - d)

    so that on the model ``dS/dt = -psi``: S reaches the boundary layer, and inside it
    ``e'' + 2 lam e' + lam^2 e = 0`` (a double pole at -lam). d [V] is the disturbance
    observer's estimate (0 without one). ``ie`` is not updated while the output saturates,
    nor while the switch is saturated and integrating would push S further out.
    """

    def __init__(
        self,
        g: dict[str, float],
        second: dict[str, float],
        ts: float,
        v_range: tuple[float, float],
        observer: DisturbanceObserver | None = None,
    ):
        self.obs = observer
        self.lam, self.eta, self.tau, self.phi = g["lam"], g["eta"], g["tau"], g["phi"]
        self.a1, self.a0, self.delta = second["two_xi_omega"], second["omega_m2"], second["delta"]
        self.ts, self.lo, self.hi = ts, v_range[0], v_range[1]
        self.a = float(np.exp(-ts / self.tau))
        self.alpha = velocity_filter_pole(self.a0, ts)
        self.y_prev: float | None = None
        self.xd = 0.0
        self.ie = 0.0
        self.psi = 0.0

    def __call__(
        self, r: float, rdot: float, rddot: float, y: float, u_ff: float | None = None
    ) -> float:
        raw = 0.0 if self.y_prev is None else (y - self.y_prev) / self.ts
        self.y_prev = y
        self.xd = self.alpha * self.xd + (1 - self.alpha) * raw
        e = r - y
        edot = rdot - self.xd
        lam, lam2 = self.lam, self.lam * self.lam
        ie_prev = self.ie
        s = edot + 2 * lam * e + lam2 * (ie_prev + self.ts * e)
        if abs(s) <= max(self.phi, abs(edot + 2 * lam * e + lam2 * ie_prev)):
            self.ie = ie_prev + self.ts * e
        else:  # the switch is saturated and integrating would push S further out
            s = edot + 2 * lam * e + lam2 * ie_prev
        sw = _sign(s) if s * s >= self.phi * self.phi else s / self.phi
        self.psi = self.a * self.psi + (1 - self.a) * self.eta * sw
        w = (rddot + self.a1 * self.xd + self.a0 * y + 2 * lam * edot + lam2 * e + self.psi) / (
            self.delta
        )
        u = w if u_ff is None else w - r * self.a0 / self.delta + u_ff
        _start_observer(self, r, y, u_ff)
        if self.obs is not None:
            u -= self.obs.correct(y)
        u = _bumpless(self, u)
        sat = min(max(u, self.lo), self.hi)
        if sat != u:  # conditional integration: no wind-up against the amplifier's rails
            self.ie = ie_prev
        if self.obs is not None:
            self.obs.predict(sat if u_ff is None else sat - u_ff + r / self.obs.K)
        return sat

    def pack(self, use_ff: bool) -> list[float]:
        """Gains and state in the layout of :mod:`piezoid.kernels` (law 4)."""
        g = [self.lam, self.eta, self.tau, self.phi, self.a1, self.a0, self.delta, self.ts]
        prev = 0.0 if self.y_prev is None else self.y_prev
        st = [self.lo, self.hi, self.a, self.alpha, prev, float(self.y_prev is not None)]
        return [4.0, *g, *st, self.xd, self.ie, self.psi, float(use_ff), *_obs_pack(self.obs)]


class BacksteppingLaw(BumplessStart):
    """Discrete backstepping law, integral action, second-order model (del Rio et al. 2025).

    Model ``x'' = -a1 x' - a0 x + delta u`` (a1 = 2 xi omega, a0 = omega^2), DC gain
    K = delta / a0. State: the previous measurement, the filtered velocity ``xd`` and the
    error integral ``z``. Per sample::

        xd = alpha xd + (1 - alpha) (x - x_prev) / Ts
        e1 = x - r;  z += Ts e1
        v = rdot - k1 e1 - ki z;          vdot = rddot - k1 (xd - rdot) - ki e1
        e2 = xd - v
        w = (a1 xd + a0 x + vdot - k2 e2 - beta sign(e2)) / delta
        u = sat(w - r / K + u_ff)  with a feedforward, else sat(w)

    While the output saturates the integral is not updated (conditional integration).
    """

    def __init__(
        self,
        g: dict[str, float],
        second: dict[str, float],
        ts: float,
        v_range: tuple[float, float],
        observer: DisturbanceObserver | None = None,
    ):
        self.obs = observer
        self.k1, self.k2, self.beta = g["k1"], g["k2"], g["beta"]
        self.ki = g.get("ki", 0.0)
        self.a1, self.a0, self.delta = second["two_xi_omega"], second["omega_m2"], second["delta"]
        self.ts, self.lo, self.hi = ts, v_range[0], v_range[1]
        self.x_prev: float | None = None
        self.xd = 0.0
        self.z = 0.0
        self.alpha = velocity_filter_pole(self.a0, ts)

    def __call__(
        self, xr: float, xr_dot: float, xr_ddot: float, x: float, u_ff: float | None = None
    ) -> float:
        raw = 0.0 if self.x_prev is None else (x - self.x_prev) / self.ts
        self.x_prev = x
        self.xd = self.alpha * self.xd + (1 - self.alpha) * raw
        e1 = x - xr
        self.z += self.ts * e1
        v = xr_dot - self.k1 * e1 - self.ki * self.z
        e2 = self.xd - v
        v_dot = xr_ddot - self.k1 * (self.xd - xr_dot) - self.ki * e1
        w = (
            self.a1 * self.xd + self.a0 * x + v_dot - self.k2 * e2 - self.beta * _sign(e2)
        ) / self.delta
        u = w if u_ff is None else w - xr * self.a0 / self.delta + u_ff
        _start_observer(self, xr, x, u_ff)
        if self.obs is not None:
            u -= self.obs.correct(x)
        u = _bumpless(self, u)
        sat = min(max(u, self.lo), self.hi)
        if sat != u:  # conditional integration: no wind-up against the amplifier's rails
            self.z -= self.ts * e1
        if self.obs is not None:
            self.obs.predict(sat if u_ff is None else sat - u_ff + xr / self.obs.K)
        return sat

    def pack(self, use_ff: bool) -> list[float]:
        """Gains and state in the layout of :mod:`piezoid.kernels` (law 5)."""
        g = [self.k1, self.k2, self.beta, self.ki, self.a1, self.a0, self.delta, self.ts]
        prev = 0.0 if self.x_prev is None else self.x_prev
        st = [self.lo, self.hi, self.alpha, prev, float(self.x_prev is not None), self.xd]
        return [5.0, *g, *st, self.z, float(use_ff), *_obs_pack(self.obs)]


def _start_observer(law: Any, r: float, y: float, u_ff: float | None) -> None:
    """At a bumpless start, start the law's observer where the present drive holds the stage.

    The observer's model input is the drive (``u - u_ff + r / K`` with a feedforward), so
    with the drive at ``u0`` its disturbance estimate starts at ``y / K - p0``: the law's
    output is then ``u0`` already when ``r = y``, and the estimate does not drift off.
    """
    obs = law.obs
    if law.target is None or obs is None:
        return
    u0 = law.target
    obs.start(y, u0 if u_ff is None else u0 - u_ff + r / obs.K)


def _bumpless(law: Any, v: float) -> float:
    """``v`` [V] at a bumpless start (:mod:`piezoid.design.bumpless`), for the model-based laws.

    With a disturbance observer the difference to the present drive goes into the
    observer's disturbance estimate, which the law subtracts: the first output is the
    present drive and the estimate relaxes at the observer's bandwidth, so the law takes
    over smoothly (a constant bias would be a disturbance these laws reject only up to
    their switching gain). Without an observer the bias stays, as for the other laws.
    """
    obs = law.obs
    if law.target is not None and obs is not None:
        off = law.target - v
        obs.xhat[-1] -= off
        law.target = None
        return v + off
    return float(law._biased(v))


def law_observer(doc: dict[str, Any], ts: float) -> DisturbanceObserver | None:
    """The disturbance observer of an SMC or backstepping document (None without ``omega_o``).

    It runs on the full identified plant stored in ``extra.full_plant`` (``num``, ``den``).
    """
    wo = float(doc["gains"].get("omega_o", 0.0) or 0.0)
    if wo <= 0:
        return None
    fp = doc.get("extra", {}).get("full_plant")
    if not fp:
        raise ParameterError(
            f"the {doc['method']} controller has omega_o but no extra.full_plant to observe"
        )
    return DisturbanceObserver(
        ([float(v) for v in fp["num"]], [float(v) for v in fp["den"]]), ts, wo
    )


class _PVLaw(BumplessStart):
    """PAVPF / PVPF: ``u = sat(u_ff + Ct[r - y] + Cd[y])``, the two stored filters."""

    def __init__(self, cd: _Filter, ct: _Filter, v_range: tuple[float, float]) -> None:
        self.cd, self.ct = cd, ct
        self.lo, self.hi = v_range

    def start_at(self, y0: float, u0: float) -> None:
        super().start_at(y0, u0)
        self.cd.prime(y0)  # at rest at the measured position; Ct's integrator at 0

    def __call__(self, r: float, rdot: float, rddot: float, y: float, u_ff: float) -> float:
        v = self._biased(u_ff + self.ct(r - y) + self.cd(y))
        return min(max(v, self.lo), self.hi)

    def pack(self) -> list[float]:
        """Rails and filters in the layout of :mod:`piezoid.kernels` (law 1)."""
        return [1.0, self.lo, self.hi, *self.cd.pack(), *self.ct.pack()]


class _PIDFamily(BumplessStart):
    """PID, multirate and RC laws around one :class:`~piezoid.design.pid.PIDLaw`."""

    def __init__(
        self,
        pid: Any,
        rc: _Repetitive | None,
        sensor: _Filter | None,
        matched: _Filter | None,
        kf: float,
        ka: float,
    ) -> None:
        self.pid, self.rc, self.sensor, self.matched, self.kf, self.ka = (
            pid,
            rc,
            sensor,
            matched,
            kf,
            ka,
        )

    @property  # type: ignore[override]
    def lo(self) -> float:  # the rails are the PID's own
        return float(self.pid.lo)

    @lo.setter
    def lo(self, v: float) -> None:
        self.pid.lo = v

    @property  # type: ignore[override]
    def hi(self) -> float:
        return float(self.pid.hi)

    @hi.setter
    def hi(self, v: float) -> None:
        self.pid.hi = v

    def start_at(self, y0: float, u0: float) -> None:
        self.pid.start_at(y0, u0)
        for f in (self.sensor, self.matched):  # H on y and its copy on r, at rest at y0
            if f is not None:
                f.prime(y0)

    def __call__(self, r: float, rdot: float, rddot: float, y: float, u_ff: float) -> float:
        # type-1 (walking) designs: the sensor low-pass H on y and a copy of it on r (a
        # followed reference gives no error), velocity and acceleration feedforward
        # kf ṙ + ka r̈. The RC is plugged in at the feedback loop's reference,
        # u = C (e + G_RC e), the loop its stability bound |Q (1 - kR z^m1 T)| < 1 is for
        if self.sensor is not None and self.matched is not None:
            y, r = self.sensor(y), self.matched(r)
        extra = self.rc(r - y) if self.rc is not None else 0.0
        return float(self.pid(r + extra, y, u_ff + self.kf * rdot + self.ka * rddot))

    def pack(self) -> list[float]:
        """The PID, its blocks and offsets in the layout of :mod:`piezoid.kernels` (law 2)."""
        has_h = self.sensor is not None and self.matched is not None
        head = [2.0, *self.pid.pack(), self.kf, self.ka, float(has_h), float(self.rc is not None)]
        blocks: list[float] = []
        offs = []
        for blk in (self.sensor if has_h else None, self.matched if has_h else None, self.rc):
            offs.append(len(head) + 3 + len(blocks))
            blocks += [] if blk is None else blk.pack()
        return [*head, *offs, *blocks]


class FeedbackLaw:
    """A controller's per-sample law ``law(r, rdot, rddot, y, u_ff) -> u`` [V].

    ``start(y0, u0)`` makes it bumpless: its next output is the present drive ``u0`` [V]
    with the stage at ``y0`` [µm] (see :mod:`piezoid.design.bumpless`); without it the
    law starts from its zero state. Under a slew limit ``step`` [V per call] each output
    is within ``step`` of the one before (of ``u0`` for the first), the law saturating
    to those rails.
    """

    def __init__(
        self,
        core: Any,
        call: Callable[..., float],
        v_range: tuple[float, float],
        step: float | None = None,
    ) -> None:
        self.core, self._call = core, call
        self.v_range = (float(v_range[0]), float(v_range[1]))
        self.step = step
        self.u_prev: float | None = None

    def start(self, y0: float, u0: float) -> None:
        """Bumpless start from the measured position ``y0`` [µm] and the drive ``u0`` [V]."""
        self.core.start_at(float(y0), float(u0))
        self.u_prev = float(u0)

    def __call__(self, r: float, rdot: float, rddot: float, y: float, u_ff: float) -> float:
        if self.step is not None and self.u_prev is not None:
            self.core.lo, self.core.hi = slew_rails(self.v_range, self.u_prev, self.step)
        u = float(self._call(r, rdot, rddot, y, u_ff))
        self.u_prev = u
        return u

    #: Whether a model-based core uses the feedforward in place of its static inverse
    #: (set by :func:`controller_law`).
    use_ff: bool = False

    def pack(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The law (core) and its wrapper in the layout of :mod:`piezoid.kernels`, now.

        The wrapper: has_step, step, has_u_prev, u_prev, v_min, v_max and the core's
        bumpless start (bias, has_target, target). None for a core without a kernel.
        """
        core = self.core
        if isinstance(core, (SMCLaw, SMC2Law, BacksteppingLaw)):
            lv, src = core.pack(self.use_ff), core
        elif isinstance(core, (_PVLaw, _PIDFamily)):
            lv, src = core.pack(), (core.pid if isinstance(core, _PIDFamily) else core)
        else:
            return None
        return np.asarray(lv, dtype=np.float64), bumpless_wrapper(
            src, self.step, self.u_prev, self.v_range
        )


def controller_law(
    doc: dict[str, Any],
    ts: float,
    v_range: tuple[float, float],
    *,
    with_feedforward: bool = False,
    period_samples: int | None = None,
    max_slew_v_per_s: float | None = None,
) -> FeedbackLaw:
    """A per-sample law ``law(r, rdot, rddot, y, u_ff) -> u`` (saturated) from an artifact.

    Parameters
    ----------
    doc : dict
        A ``controller`` artifact (or body).
    ts : float
        Period at which the law is called [s].
    v_range : (float, float)
        Amplifier range [V].
    with_feedforward : bool
        Whether ``u_ff`` is an inverse-hysteresis feedforward; the model-based laws then
        use it in place of their own static model inverse (see the module docstring).
    period_samples : int, optional
        Repetitive control: the reference's period in samples (N); default the design's.
    max_slew_v_per_s : float, optional
        Largest |du/dt| of the drive [V/s]: each output within ``max_slew * ts`` of the last.

    Returns
    -------
    FeedbackLaw
        Call it once per sample; ``start(y0, u0)`` first for a bumpless start.
    """
    law = _build_law(doc, ts, v_range, with_feedforward, period_samples, max_slew_v_per_s)
    law.use_ff = bool(with_feedforward)
    return law


def _build_law(
    doc: dict[str, Any],
    ts: float,
    v_range: tuple[float, float],
    with_feedforward: bool,
    period_samples: int | None,
    max_slew_v_per_s: float | None,
) -> FeedbackLaw:
    method = doc["method"]
    g = doc["gains"]
    step = None if max_slew_v_per_s is None else float(max_slew_v_per_s) * ts
    if method in ("pavpf", "pvpf"):
        blocks = doc["discrete"]["blocks"]
        names = list(doc["continuous"])
        pv = _PVLaw(_Filter(**blocks[names[0]]), _Filter(**blocks[names[1]]), v_range)
        return FeedbackLaw(pv, pv, v_range, step)
    if method in ("pid", "multirate", "rc"):
        from piezoid.design.pid import PIDLaw

        gains = doc["extra"]["pid_gains"] if method == "rc" else g
        pid = PIDLaw(gains, ts, v_range, 0.0)
        rc = _Repetitive({**g, "N": period_samples or g["N"]}) if method == "rc" else None
        h_blk = doc.get("discrete", {}).get("blocks", {}).get("H")
        sensor = _Filter(**h_blk) if h_blk is not None else None
        matched = _Filter(**h_blk) if h_blk is not None else None
        kf, ka = float(gains.get("kf", 0.0)), float(gains.get("ka", 0.0))
        fam = _PIDFamily(pid, rc, sensor, matched, kf, ka)
        return FeedbackLaw(fam, fam, v_range, step)
    if method == "smc" and doc["extra"].get("sliding_surface") == "second_order":
        smc2 = SMC2Law(g, doc["extra"]["second_order"], ts, v_range, law_observer(doc, ts))
        if with_feedforward:
            return FeedbackLaw(smc2, smc2, v_range, step)
        return FeedbackLaw(
            smc2, lambda r, rdot, rddot, y, u_ff: smc2(r, rdot, rddot, y), v_range, step
        )
    if method == "smc":
        smc = SMCLaw(g, doc["extra"]["first_order"], ts, v_range, law_observer(doc, ts))
        if with_feedforward:
            return FeedbackLaw(
                smc, lambda r, rdot, rddot, y, u_ff: smc(r, rdot, y, u_ff), v_range, step
            )
        return FeedbackLaw(smc, lambda r, rdot, rddot, y, u_ff: smc(r, rdot, y), v_range, step)
    if method == "backstepping":
        bs = BacksteppingLaw(g, doc["extra"]["second_order"], ts, v_range, law_observer(doc, ts))
        if with_feedforward:
            return FeedbackLaw(bs, bs, v_range, step)
        return FeedbackLaw(bs, lambda r, rdot, rddot, y, u_ff: bs(r, rdot, rddot, y), v_range, step)
    raise ParameterError(f"a {method} controller is not a feedback law; it cannot close the loop")
