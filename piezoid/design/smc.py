"""Integral sliding-mode control on the first-order model (seed 001).

Model ``ẏ = -y/T + K u/T + φ``; sliding variable ``S = e + λ ∫e`` (e = y_d - y);
law ``u = (T (ẏ_d + λ e) + y_d + T ψ_av) / K`` with the switching term ``ψ = η sign(S)``
averaged by ``τ ψ̇_av + ψ_av = ψ`` (the low-pass that removes chattering). Choices:
λ from the target bandwidth (seed 001: λ = 550 1/s for a 438 1/s pole, λT ≈ 1.25),
kept below a third of the first resonance and so that the law's proportional gain
T λ / K stays below half the full plant's root-locus gain limit (a lightly damped
resonance the first-order model does not see); η above the bound of φ, estimated from the
residual of the first-order model against the full plant on a full-range 5 Hz sine;
τ = 0.2/λ, small against 1/λ. Seed 001: λ = 550, η = 20, τ = 1.8 ms.
"""

from __future__ import annotations

import numpy as np

from piezoid.design.common import Design
from piezoid.design.discrete_plant import sine_test
from piezoid.errors import FitError

__all__ = ["SMCLaw", "design_smc", "disturbance_bound"]


def disturbance_bound(
    first: dict[str, float],
    full_plant: tuple[list[float], list[float]],
    ts: float,
    v_range: tuple[float, float],
) -> float:
    """max |φ| = |ẏ + y/T - K u/T| of the full plant's response to a full-range 5 Hz sine [µm/s]."""
    _, u, y = sine_test(full_plant, ts, v_range)
    ydot = np.gradient(y, ts)
    phi = ydot + y / first["T"] - first["K"] * u / first["T"]
    return float(np.max(np.abs(phi)))


class SMCLaw:
    """Discrete integral sliding-mode law."""

    def __init__(
        self, g: dict[str, float], first: dict[str, float], ts: float, v_range: tuple[float, float]
    ):
        self.lam, self.eta, self.tau = g["lam"], g["eta"], g["tau"]
        self.T, self.K, self.ts = first["T"], first["K"], ts
        self.lo, self.hi = v_range
        self.ie = 0.0
        self.psi = 0.0
        self.a = np.exp(-ts / self.tau)

    def __call__(self, yd: float, yd_dot: float, y: float) -> float:
        e = yd - y
        self.ie += self.ts * e
        s = e + self.lam * self.ie
        self.psi = self.a * self.psi + (1 - self.a) * self.eta * np.sign(s)
        u = (self.T * (yd_dot + self.lam * e) + yd + self.T * self.psi) / self.K
        return min(max(u, self.lo), self.hi)


def design_smc(
    first: dict[str, float],
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    omega_m: float | None = None,
    lam: float | None = None,
    v_range: tuple[float, float] = (0.0, 150.0),
) -> Design:
    """Integral sliding-mode gains λ, η, τ (see the module docstring)."""
    if "error" in first:
        raise FitError(f"sliding mode needs the first-order reduction: {first['error']}")
    notes = []
    if lam is None:
        from piezoid.plant.reduce import gain_limit

        lam = 1.25 / first["T"]
        if omega_m is not None and lam > omega_m / 3:
            lam = omega_m / 3
            notes.append(f"lam capped at a third of the resonance ({omega_m:.6g} rad/s)")
        k_lim = gain_limit(np.asarray(full_plant[0], float), np.asarray(full_plant[1], float))
        lam_lim = 0.5 * k_lim * first["K"] / first["T"]
        if np.isfinite(lam_lim) and lam > lam_lim:
            lam = lam_lim
            notes.append(
                f"lam capped at {lam_lim:.4g} 1/s: T lam / K = half the full plant's gain limit "
                f"{k_lim:.4g}"
            )
    bound = disturbance_bound(first, full_plant, ts, v_range)
    eta = 1.2 * bound
    tau = 0.2 / lam
    if tau < 2 * ts:
        tau = 2 * ts
        notes.append("tau raised to two sample periods")
    notes.append(
        f"eta = 1.2 x max|phi| = 1.2 x {bound:.4g} um/s (first-order model residual on the full "
        "plant, full-range 5 Hz sine)"
    )
    notes.append(
        "predicted closed-loop figures are those of the law's linear feedback part T lam / K; "
        "the feedforward and the averaged switching term are checked by simulation"
    )
    g = {"lam": float(lam), "eta": float(eta), "tau": float(tau)}
    # linear part seen by the error (switching term averaged out): e -> T lam / K
    blocks = {"C": ([first["T"] * lam / first["K"]], [1.0])}
    return Design(
        "smc",
        g,
        blocks,
        "unity",
        (list(first["num"]), list(first["den"])),
        notes,
        {"first_order": first, "phi_bound": bound, "v_range": list(v_range)},
    )
