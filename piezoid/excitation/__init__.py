"""Drive signals for a real bench: amplifier limits, soft ramps and identification plans.

A *drive* is what a DAQ plays into the amplifier: time [s] and command voltage [V] (one
column, or one per actuator), optionally the stepped-sine ``frequency_hz`` label. This
module builds drives from the signals of :mod:`piezoid.signals` under bench limits
(amplifier range, slew rate, highest frequency), adds raised-cosine ramps from and to
the rest voltage, assembles the set of drives a whole identification needs (a *plan*),
and reads drive files back for the virtual stage.

Limits are either enforced by refusal (:class:`~piezoid.errors.ParameterError` with the
reason and the size of the excess) or, with ``limit=True``, met by changing the signal
in the least intrusive way, each change reported in :attr:`Drive.adjustments`:

* range: the requested span is narrowed to the amplifier range; samples still outside
  (the Gaussian tails of noise) are clipped;
* highest frequency: grid frequencies above it are dropped (stepped sine, bursts), the
  noise band is cut, a single-frequency signal is lowered to it;
* slew rate: the amplitude is scaled about the centre of the requested range (sines,
  triangles, sawtooths, two-tone, noise, stepped sines) or about its low end (bursts and
  minor loops, which start, end and nest there) — per frequency for stepped sines and
  bursts, so low frequencies keep their full amplitude; steps are rate-limited instead.
"""

from __future__ import annotations

from piezoid.excitation.drivefile import check_drive, drive_columns, read_drive
from piezoid.excitation.limits import (
    BenchLimits,
    Drive,
    SignalSpec,
    apply_limits,
    max_slew,
    resolve_freqs,
)
from piezoid.excitation.plan import (
    PLANS,
    PlanItem,
    dense_grid,
    identification_plan,
    load_plan,
    plan_document,
    plan_logs,
)

__all__ = [
    "PLANS",
    "BenchLimits",
    "Drive",
    "PlanItem",
    "SignalSpec",
    "apply_limits",
    "check_drive",
    "dense_grid",
    "drive_columns",
    "identification_plan",
    "load_plan",
    "max_slew",
    "plan_document",
    "plan_logs",
    "read_drive",
    "resolve_freqs",
]
