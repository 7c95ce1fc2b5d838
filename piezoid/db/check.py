"""Re-evaluating a stage's controllers and feedforward on its newest models (pure numerics).

:func:`recheck_controller` rebuilds a controller's linear loop from its artifact
(``continuous`` blocks, ``loop``) and analyses it on another plant with the same code
that predicted its figures at design time (:func:`piezoid.design.common.analyse`):
continuous and sampled stability, gain and phase margins. :func:`feedforward_error_pct`
runs a slow full-range triangle through the inverse model in use and then through the
newest forward model: the residual error, in % of the stroke, is what the
feedforward leaves uncompensated on the actuator as it is now.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["ControllerCheck", "feedforward_error_pct", "recheck_controller"]


@dataclass(frozen=True)
class ControllerCheck:
    """A controller's figures on a plant, and the criteria that failed (empty: all hold)."""

    method: str
    stable: bool | None
    stable_sampled: bool | None
    gain_margin_db: float | None
    phase_margin_deg: float | None
    bandwidth_hz: float | None
    failures: tuple[str, ...]
    #: why it was not re-evaluated (no linear loop), else ""
    skipped: str = ""


def recheck_controller(
    controller: dict[str, Any],
    plant: dict[str, Any],
    *,
    min_gain_margin_db: float = 6.0,
    min_phase_margin_deg: float = 30.0,
) -> ControllerCheck:
    """A controller artifact's loop on a plant artifact, against margin limits.

    Parameters
    ----------
    controller, plant : dict
        Loaded ``controller`` and ``plant-model`` artifacts.
    min_gain_margin_db : float
        Least gain margin [dB].
    min_phase_margin_deg : float
        Least phase margin [deg].
    """
    from piezoid.design.common import LOOPS, Design, analyse
    from piezoid.plant.identify import plant_delay

    method = str(controller.get("method"))
    loop = controller.get("loop")
    blocks = {
        name: (list(b["num"]), list(b["den"]))
        for name, b in (controller.get("continuous") or {}).items()
        if isinstance(b, dict) and "num" in b and "den" in b
    }
    if loop not in LOOPS or not blocks:
        return ControllerCheck(method, None, None, None, None, None, (), "no linear loop")
    dm = controller.get("design_model") or {}
    design = Design(
        method=method,
        gains=dict(controller.get("gains", {})),
        blocks=blocks,
        loop=str(loop),
        model=(list(dm.get("num", plant["tf"]["num"])), list(dm.get("den", plant["tf"]["den"]))),
    )
    ts = float(controller["discrete"]["ts"])
    full = (list(plant["tf"]["num"]), list(plant["tf"]["den"]))
    disc = controller["discrete"].get("method", "tustin")
    fig = analyse(design, full, ts, method=disc, delay_s=plant_delay(plant))["predicted_full"]
    stable, sampled = bool(fig["stable"]), bool(fig.get("stable_sampled", fig["stable"]))
    gm, pm = fig.get("gain_margin_db"), fig.get("phase_margin_deg")
    failures = []
    if not stable:
        failures.append("closed loop unstable")
    elif not sampled:
        failures.append(f"sampled loop unstable at Ts = {1e6 * ts:.4g} us")
    if gm is not None and gm < min_gain_margin_db:
        failures.append(f"gain margin {gm:.3g} dB < {min_gain_margin_db:g} dB")
    if pm is not None and pm < min_phase_margin_deg:
        failures.append(f"phase margin {pm:.3g} deg < {min_phase_margin_deg:g} deg")
    return ControllerCheck(
        method, stable, sampled, gm, pm, fig.get("bandwidth_hz"), tuple(failures)
    )


def feedforward_error_pct(inverse: dict[str, Any], forward: dict[str, Any]) -> float | None:
    """RMS error [% of stroke] of ``forward(inverse(r))`` against r, r a slow triangle.

    r is a 1 Hz triangle over the forward model's identified output range (its
    ``fit.output_range``, shrunk by 5 % at each end so the inverse stays inside what it
    was identified on), sampled at the forward model's period; the second of two
    periods is scored. None when a model cannot be loaded or the range is unknown.
    """
    import numpy as np

    from piezoid.errors import ParameterError
    from piezoid.hysteresis.fitting import model_from_artifact

    rng = forward.get("fit", {}).get("output_range")
    dt = forward.get("provenance", {}).get("dt_s")
    if not (isinstance(rng, list) and len(rng) == 2 and dt):
        return None
    lo, hi = float(rng[0]), float(rng[1])
    margin = 0.05 * (hi - lo)
    lo, hi = lo + margin, hi - margin
    if not hi > lo:
        return None
    try:
        inv = model_from_artifact(inverse, "inverse")
        fwd = model_from_artifact(forward, "forward")
    except (ParameterError, KeyError, TypeError, ValueError, IndexError, ArithmeticError):
        return None  # a model this piezoid cannot run has no such figure
    n = max(round(0.5 / float(dt)), 50)
    half = np.linspace(lo, hi, n, endpoint=False)
    r = np.concatenate([half, half[::-1], half, half[::-1]])
    with np.errstate(all="ignore"):
        u = np.asarray(inv.predict(r, float(dt)), dtype=np.float64)
        y = np.asarray(fwd.predict(u, float(dt)), dtype=np.float64)
    if not np.all(np.isfinite(y)):
        return None
    e = (y - r)[2 * n :]
    return float(100.0 * np.sqrt(np.mean(e * e)) / (hi - lo))
