"""Multirate feedforward (Zareinejad et al. 2009): the inverse-hysteresis feedforward is
updated N times per feedback sample while the feedback loop runs at the measurement rate.

The feedforward path does not enter the feedback loop, so it does not change the loop's
stability (Zareinejad et al. 2009, section 4.2); the design is the rate ratio N (the paper
used N = 10), the fast period T_s / N, and the feedback controller at T_s (a PID tuned as
:mod:`piezoid.design.pid` does).
"""

from __future__ import annotations

from piezoid.design.common import Design
from piezoid.errors import ParameterError

__all__ = ["design_multirate"]


def design_multirate(
    feedback: Design, ts: float, *, n: int = 10, hysteresis: str | None = None
) -> Design:
    """Multirate design around a feedback design (usually PID)."""
    if n < 1:
        raise ParameterError(f"multirate ratio N must be >= 1, got {n}")
    g = {
        **{k: v for k, v in feedback.gains.items() if k in ("kp", "ki", "kd", "kb", "tau_f")},
        "N": n,
    }
    notes = [
        f"feedforward updated every Ts/N = {ts / n:.4g} s (N = {n}); feedback at Ts = {ts:.4g} s",
        *feedback.notes,
    ]
    if hysteresis is None:
        notes.append(
            "no --hysteresis model given: the feedforward inverse must be supplied at run time"
        )
    extra = {"ts_fast": ts / n, "hysteresis_model": hysteresis}
    return Design("multirate", g, feedback.blocks, feedback.loop, feedback.model, notes, extra)
