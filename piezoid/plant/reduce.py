"""Reduced models, pole tables, DC gain and the root-locus gain limit.

Reductions follow Zhu et al. 2024 (Eq. 15-16, Tables 2 and 4) and the
dominant-pole argument of the PI + ISMC paper:

* third order without zeros ``Γ / (s³ + b2 s² + b1 s + b0)``: the identified
  denominator (for na > 3: the dominant pole pair and the slowest real pole) with the
  DC gain kept, ``Γ = DC · b0``;
* second order ``δ / (s² + 2ξm ωm s + ωm²)`` from the dominant pole pair,
  ``δ = DC · ωm²``;

The dominant pair is the resonance that matters to the response: the pole pair with
the largest H∞ contribution ``|r| / |Re p|`` (r the residue of the pole: the peak of its
modal term), skipping pairs that a zero nearly cancels (a zero within
:data:`NEAR_CANCEL` · |p| of the pole): such a pair is a small wiggle in the measured
response, but a second-order model built on it is a full resonance of peak
``DC / (2ξ)``. Plant artifacts of schema 1 were reduced on the most lightly damped pair
(``rule="lightest"``); they are read and checked with that rule.
* first order ``K / (T s + 1)`` from the dominant (slowest real) pole, ``K = DC``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezoid.errors import FitError

__all__ = [
    "NEAR_CANCEL",
    "RULES",
    "PoleInfo",
    "dc_gain",
    "dominant_pair",
    "first_order",
    "gain_limit",
    "pole_table",
    "second_order",
    "third_order",
]

#: A root with |imag| below this fraction of its modulus counts as real.
_REAL_TOL = 1e-9
#: A zero closer than this fraction of |p| to a pole p nearly cancels it.
NEAR_CANCEL = 0.1
#: Reduction rules: the dominant pair (schema 2) or the most lightly damped (schema 1).
RULES = ("dominant", "lightest")


@dataclass(frozen=True)
class PoleInfo:
    """One pole (or zero) with its natural frequency and damping.

    Attributes
    ----------
    value : complex
        The root [rad/s].
    omega_n : float
        |p| [rad/s].
    zeta : float
        -Re(p) / |p| (1 for a stable real pole, NaN at the origin).
    freq_hz : float
        omega_n / 2π [Hz].
    """

    value: complex
    omega_n: float
    zeta: float
    freq_hz: float


def pole_table(roots: np.ndarray) -> list[PoleInfo]:
    """Natural frequency and damping of each root, one entry per conjugate pair."""
    out = []
    for r in sorted(np.asarray(roots, dtype=complex), key=lambda z: (abs(z), -z.imag)):
        if r.imag < -_REAL_TOL * max(abs(r), 1.0):
            continue  # keep the upper member of a pair
        wn = float(abs(r))
        zeta = float(-r.real / wn) if wn > 0 else float("nan")
        out.append(PoleInfo(complex(r), wn, zeta, wn / (2 * np.pi)))
    return out


def dc_gain(num: np.ndarray, den: np.ndarray) -> float:
    """G(0); ``inf`` when the plant has an integrator (den(0) = 0)."""
    d0 = float(np.real(den[-1]))
    n0 = float(np.real(num[-1]))
    if d0 == 0.0:
        return float("inf") if n0 != 0 else float("nan")
    return n0 / d0


def _complex_pairs(poles: np.ndarray) -> list[complex]:
    return [p for p in poles if p.imag > _REAL_TOL * max(abs(p), 1.0)]


def _real_poles(poles: np.ndarray) -> list[float]:
    return [float(p.real) for p in poles if abs(p.imag) <= _REAL_TOL * max(abs(p), 1.0)]


def _lightly_damped(poles: np.ndarray) -> complex:
    pairs = _complex_pairs(poles)
    if not pairs:
        raise FitError("the plant has no complex pole pair: no resonance to reduce to")
    return min(pairs, key=lambda p: -p.real / abs(p))


def dominant_pair(num: np.ndarray, den: np.ndarray) -> tuple[complex, list[dict[str, float]]]:
    """The dominant pole pair (upper member) and the pairs skipped as near-cancelled.

    Returns
    -------
    (complex, list of dict)
        The pole [rad/s], and per skipped pair ``freq_hz`` of the pole and
        ``zero_freq_hz`` of the zero that nearly cancels it.

    Raises
    ------
    FitError
        No complex pole pair.
    """
    poles = np.roots(den)
    pairs = _complex_pairs(poles)
    if not pairs:
        raise FitError("the plant has no complex pole pair: no resonance to reduce to")
    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    zeros = np.roots(num) if num.size > 1 else np.array([])
    dden = np.polyder(np.asarray(den, dtype=float))
    kept, skipped = [], []
    for p in pairs:
        contribution = abs(np.polyval(num, p) / np.polyval(dden, p)) / max(abs(p.real), 1e-300)
        near = [z for z in zeros if abs(z - p) < NEAR_CANCEL * abs(p)]
        if near:
            z = min(near, key=lambda q: abs(q - p))
            skipped.append({"freq_hz": abs(p) / (2 * np.pi), "zero_freq_hz": abs(z) / (2 * np.pi)})
        else:
            kept.append((contribution, p))
    if not kept:  # every pair nearly cancelled: the strongest of them after all
        kept = [
            (abs(np.polyval(num, p) / np.polyval(dden, p)) / max(abs(p.real), 1e-300), p)
            for p in pairs
        ]
        skipped = []
    return max(kept, key=lambda item: item[0])[1], skipped


def _pair(num: np.ndarray, den: np.ndarray, rule: str) -> tuple[complex, dict[str, object]]:
    if rule == "lightest":
        return _lightly_damped(np.roots(den)), {}
    if rule != "dominant":
        raise ValueError(f"reduction rule must be one of {RULES}, got {rule!r}")
    p, skipped = dominant_pair(num, den)
    return p, {"skipped_near_cancelled": skipped}


def second_order(num: np.ndarray, den: np.ndarray, rule: str = "dominant") -> dict[str, float]:
    """``δ / (s² + 2ξm ωm s + ωm²)`` from the dominant pole pair (Zhu et al. 2024 Table 4).

    ``rule="lightest"``: from the most lightly damped pair (plant artifacts of schema 1).

    Returns
    -------
    dict
        ``delta``, ``two_xi_omega`` (2ξmωm [rad/s]), ``omega_m2`` (ωm² [rad²/s²]),
        ``omega_m`` [rad/s], ``xi_m``, ``freq_hz``, ``num``, ``den``; with the dominant
        rule also ``skipped_near_cancelled`` (see :func:`dominant_pair`).
    """
    p, info = _pair(num, den, rule)
    wm2 = float(abs(p) ** 2)
    two_xw = float(-2 * p.real)
    dc = dc_gain(num, den)
    if not np.isfinite(dc):
        raise FitError(
            "second-order reduction needs a finite DC gain (the plant has an integrator)"
        )
    delta = dc * wm2
    wm = float(np.sqrt(wm2))
    return {
        "delta": delta,
        "two_xi_omega": two_xw,
        "omega_m2": wm2,
        "omega_m": wm,
        "xi_m": two_xw / (2 * wm),
        "freq_hz": wm / (2 * np.pi),
        "num": [delta],
        "den": [1.0, two_xw, wm2],
        **info,
    }


def third_order(num: np.ndarray, den: np.ndarray, rule: str = "dominant") -> dict[str, float]:
    """``Γ / (s³ + b2 s² + b1 s + b0)`` keeping the DC gain (Zhu et al. 2024 Eq. 15, Table 2).

    For a third-order plant the denominator is kept as identified; for higher orders
    it is rebuilt from the dominant pair (``rule``, as :func:`second_order`) and the
    slowest real pole.
    """
    den = np.asarray(den, dtype=np.float64)
    den = den / den[0]
    info: dict[str, object] = {}
    if den.size - 1 == 3:
        b = den[1:]
    else:
        poles = np.roots(den)
        pair, info = _pair(num, den, rule)
        reals = [r for r in _real_poles(poles) if r < 0]
        if not reals:
            raise FitError("third-order reduction needs a stable real pole")
        r = max(reals)
        b = np.real(np.poly([pair, pair.conjugate(), r]))[1:]
    dc = dc_gain(num, den)
    if not np.isfinite(dc):
        raise FitError("third-order reduction needs a finite DC gain (the plant has an integrator)")
    gamma = dc * float(b[2])
    return {
        "gamma": gamma,
        "b2": float(b[0]),
        "b1": float(b[1]),
        "b0": float(b[2]),
        "num": [gamma],
        "den": [1.0, float(b[0]), float(b[1]), float(b[2])],
        **info,
    }


def first_order(num: np.ndarray, den: np.ndarray) -> dict[str, float]:
    """``K / (T s + 1)`` from the dominant pole.

    The PI + ISMC paper: poles -438 and -5913 ± j31415 give T = 1/438 s.

    The dominant pole is the stable real pole closest to the origin; without a real
    pole, the pole with the smallest |Re|.
    """
    poles = np.roots(den)
    reals = [r for r in _real_poles(poles) if r < 0]
    if reals:
        p = max(reals)
    else:
        stable = [q for q in poles if q.real < 0]
        if not stable:
            raise FitError("first-order reduction needs a stable pole")
        p = float(max(stable, key=lambda q: q.real).real)
    k = dc_gain(num, den)
    if not np.isfinite(k):
        raise FitError("first-order reduction needs a finite DC gain (the plant has an integrator)")
    t = -1.0 / p
    return {"K": k, "T": t, "pole": p, "num": [k], "den": [t, 1.0]}


def _is_stable(poly: np.ndarray) -> bool:
    return bool(np.all(np.roots(poly).real < 0))


def gain_limit(num: np.ndarray, den: np.ndarray) -> float:
    """Largest loop gain K for which ``1 + K G(s)`` keeps every closed-loop pole stable.

    Root-locus crossings of the imaginary axis are the real ω >= 0 where
    ``den(jω) + K num(jω) = 0`` with K real: the roots of ``Im(den(jω) conj(num(jω)))``.
    Returns ``inf`` when no crossing exists and 0 when the loop is unstable for every
    small K > 0. Li et al. 2019 reports 0.625 for its Eq. 11 (its sensor filter included);
    the root locus of Eq. 11 alone gives about 0.69.
    """
    num = np.asarray(num, dtype=np.float64)
    den = np.asarray(den, dtype=np.float64)
    size = max(num.size, den.size)
    n_pad = np.concatenate([np.zeros(size - num.size), num])
    d_pad = np.concatenate([np.zeros(size - den.size), den])
    # polynomials in ω of P(jω): coefficient of s^k times j^k
    deg = np.arange(size - 1, -1, -1)
    nj = n_pad * (1j**deg)
    dj = d_pad * (1j**deg)
    cross = np.polymul(dj, np.conj(nj))
    im = np.imag(cross)
    candidates = []
    if np.any(im != 0):
        for w in np.roots(np.trim_zeros(im, "f")):
            if abs(w.imag) < 1e-9 * max(1.0, abs(w)) and w.real >= 0:
                wr = float(w.real)
                nv = np.polyval(num, 1j * wr)
                if abs(nv) > 0:
                    k = -np.polyval(den, 1j * wr) / nv
                    if k.real > 0:
                        candidates.append(float(k.real))
    candidates = sorted(set(candidates))

    def stable_at(k: float) -> bool:
        return _is_stable(np.polyadd(den, k * num))

    lo = 0.0
    for k in [*candidates, np.inf]:
        mid = 0.5 * (lo + k) if np.isfinite(k) else (2 * lo if lo > 0 else 1.0)
        if not stable_at(mid):
            return lo
        lo = k
    return float("inf")
