"""Measured-looking FRFs for the checks on data: dead time, a near-cancelled pair, sparse points.

``nanopositioner_frf`` is shaped like the commercial stage of issue 25 (302 points,
1 Hz - 12 kHz, ~210 µs of sampling and computation delay, first resonance near 660 Hz, a
lightly damped pole/zero pair near 365 Hz that nearly cancels, a second mode above the
fitted band); the numbers are ours, not that file's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: Loop sample period of the stage [s].
TS = 40e-6
#: Dead time of the measurement (sampling and computation) [s].
DELAY_S = 210e-6
#: First resonance [Hz].
F_MODE_HZ = 660.0
#: The near-cancelled pole / zero pair [Hz].
F_PAIR_POLE_HZ, F_PAIR_ZERO_HZ = 365.0, 372.0
DC = 0.73


def _pair(s: np.ndarray, f_hz: float, zeta: float) -> np.ndarray:
    w = 2 * np.pi * f_hz
    return (s * s + 2 * zeta * w * s + w * w) / (w * w)


def nanopositioner_h(freq_hz: np.ndarray, *, delay_s: float = DELAY_S) -> np.ndarray:
    """The stage's true response at ``freq_hz`` [Hz] (µm per V, dimensionless here)."""
    s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
    g = DC * _pair(s, F_PAIR_ZERO_HZ, 0.02) / _pair(s, F_PAIR_POLE_HZ, 0.02)
    g = g / _pair(s, F_MODE_HZ, 0.035) / _pair(s, 4200.0, 0.05)
    g = g / (1 + s / (2 * np.pi * 2500.0))
    return g * np.exp(-s * delay_s)


def nanopositioner_frf(
    n: int = 302, *, delay_s: float = DELAY_S, noise: float = 0.01, seed: int = 25
) -> tuple[np.ndarray, np.ndarray]:
    """(freq_hz, h): ``n`` log-spaced points 1 Hz - 12 kHz with 1 % complex noise."""
    f = np.geomspace(1.0, 12e3, n)
    h = nanopositioner_h(f, delay_s=delay_s)
    rng = np.random.default_rng(seed)
    h = h * (1 + noise * (rng.standard_normal(n) + 1j * rng.standard_normal(n)) / np.sqrt(2))
    return f, h


def sparse_frf(seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """The same stage measured at 40 points only (about one every 110 Hz near the resonance)."""
    return nanopositioner_frf(40, seed=seed)


def write_frf_csv(path: Path, freq_hz: np.ndarray, h: np.ndarray) -> Path:
    """``freq_hz,re,im`` CSV as fit-plant reads it."""
    rows = "\n".join(
        f"{f:.10g},{v.real:.10g},{v.imag:.10g}" for f, v in zip(freq_hz, h, strict=True)
    )
    path.write_text("freq_hz,re,im\n" + rows + "\n", encoding="utf-8")
    return path
