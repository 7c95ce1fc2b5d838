"""The approach run before every validation reference: from rest to its first value.

A bench run does not start a scan with the stage at rest at 0 V and the reference at a
fifth of the stroke: the stage is first brought to the scan's start and allowed to
settle. The validation loops do the same. Each reference is preceded by a smooth move
from rest (0 µm) to its first value (a raised cosine of :data:`APPROACH_S`) and a hold of
:data:`HOLD_S`, run by the same configuration (feedforward and/or feedback, from the
same initial states); the run is scored from the end of the hold, where the reference
itself begins.

Without it every reference started with an unshaped jump from rest: on a lightly damped
stage (stack-a: 206 Hz, ζ ≈ 0.014) the jump rang for tens of milliseconds, so a shaped
step inherited that ringing — feedforward-only overshot by ~20 % and feedback with a
feedforward did no better, while feedback alone damped it — and every step row scored
the jump itself as its maximum error.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from piezoid.validate.loop import LoopResult

__all__ = ["APPROACH_S", "HOLD_S", "after_approach", "with_approach"]

#: Duration of the move from rest to the reference's first value [s]: slow against a
#: piezo stage's first resonance (20 periods at 200 Hz), so it leaves no vibration.
APPROACH_S = 0.1
#: Hold at the first value before the reference starts [s].
HOLD_S = 0.15


def with_approach(r: np.ndarray, ts: float, rest: float = 0.0) -> tuple[np.ndarray, int]:
    """The reference preceded by its approach; returns it and the approach's length.

    Parameters
    ----------
    r : ndarray
        Reference [µm], one value per sample.
    ts : float
        Sample period [s].
    rest : float
        Displacement at rest, where the loop starts [µm].

    Returns
    -------
    (ndarray, int)
        The reference to run and the number of samples before ``r`` begins.
    """
    r = np.asarray(r, dtype=np.float64).ravel()
    n_move = max(round(APPROACH_S / ts), 1)
    n_hold = max(round(HOLD_S / ts), 1)
    s = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_move) / n_move))
    move = rest + (float(r[0]) - rest) * s
    return np.concatenate([move, np.full(n_hold, float(r[0])), r]), n_move + n_hold


def after_approach(res: LoopResult, n_pre: int) -> LoopResult:
    """The part of a run after its approach, its time starting at 0 s.

    An unbounded run that diverged during the approach keeps ``bounded`` False and
    its (nan) samples.
    """
    t = res.t[n_pre:] - res.t[n_pre] if res.t.size > n_pre else res.t[n_pre:]
    return replace(
        res,
        t=t,
        r=res.r[n_pre:],
        y=res.y[n_pre:],
        u=res.u[n_pre:],
        u_ff=res.u_ff[n_pre:],
    )
