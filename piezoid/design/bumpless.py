"""Bumpless start and slew-limited rails of the per-sample feedback laws.

A controller switched on while the stage is held at some drive ``u0`` must not jump:
its first output is ``u0`` and it moves on from there. Each law adds a constant
``bias`` [V] to its value before saturation; at the first sample after
:meth:`BumplessStart.start_at` the bias is set so that this value is the present drive
(bumpless transfer as Åström and Hägglund, Advanced PID Control, ISA 2006, section 3.5,
set the integrator when a loop goes from manual to automatic). For a law with integral
action a constant bias is the same as starting its integrator elsewhere; for the others
it is the offset the present operating point needs. Laws that filter the measurement
start those filters at rest at the measured position ``y0``.

The rails are the amplifier range, narrowed under a slew limit of ``step`` [V] per
sample to ``[u_prev - step, u_prev + step]``: the law saturates to them, so its
anti-windup sees the slew limit as it sees the rails.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["BumplessStart", "bumpless_wrapper", "law_pack", "slew_rails"]


class BumplessStart:
    """The bias of a bumpless start; laws inherit it (see the module docstring).

    ``lo``, ``hi`` [V] are the rails the law saturates to at its next sample.
    """

    lo: float
    hi: float
    bias: float = 0.0
    target: float | None = None

    def start_at(self, y0: float, u0: float) -> None:
        """Make the next output the present drive ``u0`` [V]; the stage is at ``y0`` [µm].

        Laws that filter the measurement override this to start the filters at ``y0``.
        """
        del y0
        self.bias = 0.0
        self.target = float(u0)

    def _biased(self, v: float) -> float:
        """``v`` [V] plus the start's bias; at the first sample the bias makes it ``u0``."""
        if self.target is not None:
            self.bias = self.target - v
            self.target = None
        return v + self.bias


def slew_rails(
    v_range: tuple[float, float], u_prev: float, step: float | None
) -> tuple[float, float]:
    """The rails of the next sample: the amplifier range within ``step`` [V] of ``u_prev``."""
    lo, hi = v_range
    if step is None:
        return lo, hi
    return max(lo, min(u_prev - step, hi)), min(hi, max(u_prev + step, lo))


def bumpless_wrapper(
    src: Any, step: float | None, u_prev: float | None, v_range: tuple[float, float]
) -> np.ndarray:
    """The wrapper array of :mod:`piezoid.kernels`: slew rails and the bumpless start of src."""
    target = getattr(src, "target", None)
    return np.array(
        [
            float(step is not None),
            0.0 if step is None else float(step),
            float(u_prev is not None),
            0.0 if u_prev is None else float(u_prev),
            float(v_range[0]),
            float(v_range[1]),
            float(getattr(src, "bias", 0.0)),
            float(target is not None),
            0.0 if target is None else float(target),
        ]
    )


def law_pack(law: Callable[..., float]) -> tuple[np.ndarray, np.ndarray] | None:
    """The packed form (law, wrapper) (:mod:`piezoid.kernels`) of a law, as it is now.

    None for a law that brings no kernel (a plug-in's): the loop then runs in Python.
    """
    pack = getattr(law, "pack", None)
    return None if pack is None else pack()
