"""The exported controller's contract, run by piezoid's own per-sample laws.

The C code that :mod:`piezoid.export.cgen` writes takes one reference and one
measurement per feedback sample. This module gives the same contract in Python, built
from piezoid's own laws (:func:`piezoid.design.laws.controller_law` and the per-sample
hysteresis inverses), so the generated C can be checked against it sample by sample:

* the reference's first and second derivatives come from backward differences of
  successive references, ``ṙ(k) = (r(k) - r(k-1)) / Ts`` and
  ``r̈(k) = (ṙ(k) - ṙ(k-1)) / Ts`` (zero until the samples they need exist). A
  deployed law only knows past references; the offline simulation's central
  differences are not causal;
* the inverse-hysteresis feedforward runs on the reference and is clipped to the
  amplifier range, ``u_ff = sat(H⁻¹[r])``, then enters the law as ``u_ff``;
* for a multirate controller (with a feedforward) the loop runs as
  :func:`piezoid.validate.loop.simulate_loop` runs it: the feedforward at ``Ts / N``
  (:meth:`ExportedLaw.ff_step`, N calls per feedback sample), the feedback law at
  ``Ts`` on the feedforward of its instant, and the feedback part ``u - u_ff`` held
  in between, so every fast step drives ``sat(u_ff + u_fb)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from piezoid.errors import ParameterError

__all__ = [
    "ExportedLaw",
    "controller_period",
    "controller_slew",
    "controller_v_range",
    "feedforward_period",
    "inverse_model",
    "inverse_stepper",
    "model_period",
]

#: Methods whose controller artifact is not a feedback law.
NOT_A_LAW = ("fhan",)
#: Relative tolerance on equal sample periods (artifact periods pass through JSON and sums).
PERIOD_RTOL = 1e-6
#: Amplifier range a controller artifact without one was designed for [V].
DEFAULT_V_RANGE = (0.0, 150.0)


def controller_period(doc: dict[str, Any]) -> float:
    """The feedback sample period ``Ts`` of a controller artifact [s]."""
    try:
        ts = float(doc["discrete"]["ts"])
    except (KeyError, TypeError, ValueError):
        raise ParameterError("controller has no discrete form (discrete.ts is missing)") from None
    if not (np.isfinite(ts) and ts > 0):
        raise ParameterError(f"controller sample period discrete.ts must be > 0, got {ts}")
    return ts


def controller_v_range(doc: dict[str, Any]) -> tuple[float, float]:
    """The amplifier range the controller was designed for [V] (0-150 V when not stored)."""
    lo, hi = (float(v) for v in doc.get("extra", {}).get("v_range", DEFAULT_V_RANGE))
    if not hi > lo:
        raise ParameterError(f"controller amplifier range must have vmax > vmin, got {lo}:{hi}")
    return lo, hi


def controller_slew(doc: dict[str, Any]) -> float | None:
    """The slew limit the controller's drive keeps [V/s] (``extra.max_slew_v_per_s``), if any."""
    v = doc.get("extra", {}).get("max_slew_v_per_s")
    if v is None:
        return None
    v = float(v)
    if not (np.isfinite(v) and v > 0):
        raise ParameterError(f"controller slew limit extra.max_slew_v_per_s must be > 0, got {v}")
    return v


def feedforward_period(doc: dict[str, Any]) -> float:
    """Period the feedforward runs at: ``Ts``, or ``Ts / N`` for a multirate controller [s]."""
    ts = controller_period(doc)
    if doc["method"] == "multirate":
        return ts / int(doc["gains"]["N"])
    return ts


def model_period(doc: dict[str, Any]) -> float | None:
    """Sample period of the log a hysteresis model was identified on [s], if recorded."""
    dt = doc.get("provenance", {}).get("dt_s")
    return None if dt is None else float(dt)


def inverse_model(doc: dict[str, Any]) -> tuple[str, Any]:
    """``(model name, object)`` of a hysteresis artifact's inverse direction (µm -> V).

    PI and modified PI give their forward model (the inverse is analytic); RDPI and
    TDNN give the inverse model they were identified as. A forward-only model is refused.
    """
    from piezoid.hysteresis.fitting import model_from_artifact

    name = doc.get("model")
    pred = model_from_artifact(doc, "inverse")
    return name, getattr(pred, "model", pred)


def inverse_stepper(doc: dict[str, Any], dt: float) -> Callable[[float], float]:
    """Per-sample inverse ``step(r_um) -> u_V`` (not clipped) of a hysteresis artifact.

    As the vectorised inverses compute it: PI and modified PI with creep invert the
    play part on the output less the creep lags of the drives already computed; an RDPI
    inverse clamps the reference's rate to ``max_rate`` and adds its creep lags.
    """
    from piezoid.hysteresis.stepper import pi_creep_inverse_stepper, stepper

    def play_inverse(pi: Any) -> Callable[[float], float]:
        # with creep the inverse is not a PI operator: the exact per-sample inverse
        return stepper(pi.inverse(), dt) if pi.creep is None else pi_creep_inverse_stepper(pi, dt)

    name, m = inverse_model(doc)
    if name == "pi":
        return play_inverse(m)
    if name == "mpi":
        h_inv = play_inverse(m.hysteresis)
        return lambda z: h_inv(float(m.s_prime(np.array([z]))[0]))
    return stepper(m, dt)


def check_periods(controller: dict[str, Any], hysteresis: dict[str, Any], where: str) -> None:
    """Refuse a hysteresis model identified at another period than the feedforward runs at.

    Under a multirate controller a PI, modified PI or RDPI model may also come from a
    log at the feedback period ``Ts``: the first two are rate-independent and the RDPI's
    rate is in µm/s whatever period it is differenced over. A TDNN's delay line counts
    samples, so its period must match.
    """
    ff = feedforward_period(controller)
    dt = model_period(hysteresis)
    if dt is None:
        raise ParameterError(f"{where}: the hysteresis model records no sample period (dt_s)")
    allowed = [ff]
    if controller["method"] == "multirate" and hysteresis.get("model") in ("pi", "mpi", "rdpi"):
        allowed.append(controller_period(controller))
    if not any(abs(dt - p) <= PERIOD_RTOL * p for p in allowed):
        what = "Ts/N" if controller["method"] == "multirate" else "Ts"
        raise ParameterError(
            f"{where}: sample period {dt:.6g} s of the hysteresis model differs from the "
            f"controller's feedforward period {what} = {ff:.6g} s; identify the model on a log "
            "sampled at that period"
        )


def check_exportable(controller: dict[str, Any]) -> None:
    """Refuse a controller artifact that has no per-sample feedback law."""
    method = controller.get("method")
    if method in NOT_A_LAW:
        raise ParameterError(
            f"a {method} controller is a reference shaper, not a feedback law; there is no "
            "discrete law to export"
        )
    controller_period(controller)


@dataclass
class ExportedLaw:
    """The exported controller's contract in Python (see the module docstring)."""

    controller: dict[str, Any]
    hysteresis: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        check_exportable(self.controller)
        self.reset(0.0, controller_v_range(self.controller)[0])

    def reset(self, y_um: float, u_v: float) -> None:
        """Back to the initial state (as ``piezoid_ctl_reset(s, y_um, u_v)``).

        The stage is at ``y_um`` [µm] under the drive ``u_v`` [V]: the first output is
        ``u_v`` (a bumpless start).
        """
        from piezoid.design.laws import controller_law

        self.ts = controller_period(self.controller)
        self.v_range = controller_v_range(self.controller)
        self.law = controller_law(
            self.controller,
            self.ts,
            self.v_range,
            with_feedforward=self.hysteresis is not None,
            max_slew_v_per_s=controller_slew(self.controller),
        )
        self.law.start(y_um, u_v)
        self.pending = True
        self.u0 = float(u_v)
        self.inv = (
            None
            if self.hysteresis is None
            else inverse_stepper(self.hysteresis, feedforward_period(self.controller))
        )
        self.multirate = self.controller["method"] == "multirate"
        self.n = 0
        self.r_prev = 0.0
        self.rdot_prev = 0.0
        self.u_ff = 0.0
        self.u_fb = 0.0

    def _ff(self, r: float) -> float:
        if self.inv is None:
            return 0.0
        lo, hi = self.v_range
        return min(max(self.inv(r), lo), hi)

    def ff_step(self, r_um: float) -> float:
        """Multirate only: one fast step at ``Ts / N``; ``sat(u_ff + u_fb held)`` [V]."""
        if not self.multirate:
            raise ParameterError("ff_step exists for multirate controllers only")
        self.u_ff = self._ff(r_um)
        if self.pending:  # before the first feedback sample the drive is held
            self.u_fb = self.u0 - self.u_ff
        lo, hi = self.v_range
        return min(max(self.u_ff + self.u_fb, lo), hi)

    def step(self, r_um: float, y_um: float) -> float:
        """One feedback sample: reference and measurement [µm] -> saturated drive [V]."""
        rdot = (r_um - self.r_prev) / self.ts if self.n >= 1 else 0.0
        rddot = (rdot - self.rdot_prev) / self.ts if self.n >= 2 else 0.0
        self.r_prev, self.rdot_prev = r_um, rdot
        self.n = min(self.n + 1, 2)
        u_ff = self.u_ff if self.multirate else self._ff(r_um)
        u = float(self.law(r_um, rdot, rddot, y_um, u_ff))
        self.pending = False
        self.u_fb = u - u_ff
        return u
