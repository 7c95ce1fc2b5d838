"""From a plant-model artifact to controller designs: the layer ``design-controller`` calls.

Each method is designed on the reduction its paper uses, analysed on that model and on
the full identified plant, discretised, and (for the nonlinear laws) checked by a
closed-loop simulation on the full plant. No I/O here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.design._sim import DiscretePlant, run_loop
from piezoid.design.common import Design, analyse
from piezoid.errors import FitError, ParameterError

__all__ = ["METHODS", "controller_body", "design_method", "simulate_design"]

METHODS = ("pavpf", "pvpf", "pid", "smc", "backstepping", "rc", "fhan", "multirate")


def _reduced(doc: dict[str, Any], name: str, method: str) -> dict[str, Any]:
    r = doc["reduced"].get(name, {})
    if not r or "error" in r:
        why = r.get("error", "missing") if isinstance(r, dict) else "missing"
        raise FitError(
            f"{method} is designed on the {name.replace('_', '-')} reduction, "
            f"which is unavailable: {why}"
        )
    return r


def design_method(
    doc: dict[str, Any],
    method: str,
    ts: float,
    *,
    omega_b: float | None = None,
    period_s: float = 0.2,
    v_range: tuple[float, float] = (0.0, 150.0),
    hysteresis: str | None = None,
    multirate_n: int = 10,
) -> Design:
    """Design one method on a plant-model artifact (dict).

    Parameters
    ----------
    doc : dict
        A loaded ``plant-model`` artifact.
    method : str
        One of :data:`METHODS`.
    ts : float
        Sample period [s].
    omega_b : float, optional
        Butterworth radius for pavpf / pvpf [rad/s].
    period_s : float
        Reference period for the repetitive controller [s] (N = period / ts).
    v_range : (float, float)
        Amplifier range [V].
    hysteresis : str, optional
        Name of the hysteresis model used as feedforward (multirate).
    multirate_n : int
        Feedforward updates per feedback sample (multirate).
    """
    if method not in METHODS:
        raise ParameterError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    full = ([float(v) for v in doc["tf"]["num"]], [float(v) for v in doc["tf"]["den"]])
    second = doc["reduced"].get("second_order", {})
    omega_m = second.get("omega_m") if "error" not in second else None
    if method == "pavpf":
        from piezoid.design.pavpf import design_pavpf

        return design_pavpf(
            _reduced(doc, "third_order", method), full, omega_b=omega_b, omega_m=omega_m
        )
    if method == "pvpf":
        from piezoid.design.pvpf import design_pvpf

        return design_pvpf(_reduced(doc, "second_order", method), omega_b=omega_b)
    if method in ("pid", "rc", "multirate"):
        from piezoid.design.pid import design_pid

        pid = design_pid(full, ts, v_range=v_range, omega_m=omega_m)
        if method == "pid":
            return pid
        if method == "rc":
            from piezoid.design.repetitive import design_rc

            rc = design_rc(full, pid.blocks["C"], ts, period_s)
            extra = {**rc.extra, "pid_gains": pid.gains, "v_range": list(v_range)}
            return Design(
                rc.method, rc.gains, rc.blocks, rc.loop, rc.model, rc.notes + pid.notes, extra
            )
        from piezoid.design.multirate import design_multirate

        return design_multirate(pid, ts, n=multirate_n, hysteresis=hysteresis)
    if method == "smc":
        from piezoid.design.smc import design_smc

        return design_smc(
            _reduced(doc, "first_order", method), full, ts, omega_m=omega_m, v_range=v_range
        )
    if method == "backstepping":
        from piezoid.design.backstepping import design_backstepping

        return design_backstepping(_reduced(doc, "second_order", method), full, ts, v_range=v_range)
    from piezoid.design.fhan import design_fhan

    return design_fhan(_reduced(doc, "second_order", method), ts, v_range=v_range)


def simulate_design(
    design: Design, full: tuple[list[float], list[float]], ts: float
) -> dict[str, Any]:
    """Closed-loop check on the full plant: a 20 %-stroke step and a 5 Hz sine.

    Returns ``bounded``, the final step error [µm] and the sine's RMS error [µm]; for
    methods without a feedback law (fhan) an empty dict.
    """
    plant = DiscretePlant.from_tf(*full, ts)
    v_range = tuple(design.extra.get("v_range", (0.0, 150.0)))
    stroke = plant.dc * (v_range[1] - v_range[0])
    n = int(0.4 / ts)
    t = np.arange(n) * ts
    y0 = 0.4 * stroke
    step = np.where(t >= 0.02, 0.6 * stroke, y0)
    sine = 0.5 * stroke - 0.3 * stroke * np.cos(2 * np.pi * 5 * t)
    out: dict[str, Any] = {}
    for name, ref in (("step", step), ("sine", sine)):
        law = _law(design, ts, v_range, ref, plant.dc)
        if law is None:
            return {}
        ys, _ = run_loop(plant, law, n, u0=ref[0] / plant.dc)
        bounded = bool(np.all(np.isfinite(ys)) and np.max(np.abs(ys)) < 10 * stroke)
        err = ref - ys
        if name == "step":
            out["step_final_error_um"] = float(np.mean(np.abs(err[t > 0.3]))) if bounded else None
        else:
            out["sine_rmse_um"] = float(np.sqrt(np.mean(err[t > 0.2] ** 2))) if bounded else None
        out[f"{name}_bounded"] = bounded
    out["bounded"] = bool(out["step_bounded"] and out["sine_bounded"])
    return out


def _law(design: Design, ts: float, v_range, ref: np.ndarray, dc: float):
    rdot = np.gradient(ref, ts)
    rddot = np.gradient(rdot, ts)
    m = design.method
    if m in ("pid", "multirate", "rc"):
        from piezoid.design.pid import PIDLaw

        # the RC's own check is its stability bound; its feedback loop is simulated here
        gains = design.extra["pid_gains"] if m == "rc" else design.gains
        law = PIDLaw(gains, ts, v_range, ref[0] / dc)
        return lambda k, y: law(ref[k], y)
    if m in ("pavpf", "pvpf"):
        from piezoid.design.common import discretise

        blocks = discretise(design.blocks, ts)
        (cd_name, ct_name) = list(blocks)[:2]
        cd, ct = _Filter(**blocks[cd_name]), _Filter(**blocks[ct_name])
        # start the integrator at the operating point: u = Ct(e) + Cd(y) = ref0 / dc at rest
        cd.preload(ref[0], ref[0] / dc, design.blocks[cd_name], ct_is_integrator=False)
        ct.preload(
            0.0, ref[0] / dc - cd.output_at_rest, design.blocks[ct_name], ct_is_integrator=True
        )
        return lambda k, y: min(max(ct(ref[k] - y) + cd(y), v_range[0]), v_range[1])
    if m == "smc":
        from piezoid.design.smc import SMCLaw

        law = SMCLaw(design.gains, design.extra["first_order"], ts, v_range)
        return lambda k, y: law(ref[k], rdot[k], y)
    if m == "backstepping":
        from piezoid.design.backstepping import BacksteppingLaw

        law = BacksteppingLaw(design.gains, design.extra["second_order"], ts, v_range)
        return lambda k, y: law(ref[k], rdot[k], rddot[k], y)
    return None


class _Filter:
    """A difference equation ``a y = b e`` run sample by sample."""

    def __init__(self, b: list[float], a: list[float]) -> None:
        self.b = np.asarray(b, float)
        self.a = np.asarray(a, float)
        self.e = np.zeros(self.b.size)
        self.y = np.zeros(self.a.size - 1)
        self.output_at_rest = 0.0

    def preload(
        self,
        e0: float,
        target: float,
        cont: tuple[list[float], list[float]],
        *,
        ct_is_integrator: bool,
    ) -> None:
        """Start at rest: input e0 held forever (integrator: output held at ``target``)."""
        num, den = cont
        if ct_is_integrator:
            self.e[:] = 0.0
            self.y[:] = target
            self.output_at_rest = target
        else:
            g0 = float(num[-1]) / float(den[-1])
            self.e[:] = e0
            self.y[:] = g0 * e0
            self.output_at_rest = g0 * e0

    def __call__(self, e: float) -> float:
        self.e = np.roll(self.e, 1)
        self.e[0] = e
        y = float(self.b @ self.e - self.a[1:] @ self.y)
        self.y = np.roll(self.y, 1)
        if self.y.size:
            self.y[0] = y
        return y


def controller_body(
    design: Design, doc: dict[str, Any], ts: float, discretisation: str
) -> dict[str, Any]:
    """Fields of a ``controller`` artifact, with the analysis and the full-plant checks."""
    full = ([float(v) for v in doc["tf"]["num"]], [float(v) for v in doc["tf"]["den"]])
    ana = analyse(design, full, ts, method=discretisation)
    sim = simulate_design(design, full, ts)
    pf = ana.get("predicted_full", {})
    stable_full = None if not pf else bool(pf["stable"] and pf["stable_sampled"])
    if design.method == "rc":
        stable_full = bool(design.extra["rc_stable"] and stable_full)
    if design.method in ("smc", "backstepping"):
        stable_full = sim.get("bounded")
    return {
        "method": design.method,
        "gains": design.gains,
        "continuous": {k: {"num": list(n), "den": list(d)} for k, (n, d) in design.blocks.items()},
        "discrete": ana["discrete"],
        "loop": design.loop,
        "design_model": {"num": design.model[0], "den": design.model[1]},
        "predicted": {"model": ana.get("predicted_model"), "full": ana.get("predicted_full")},
        "simulation": sim,
        "stable_on_full_plant": stable_full,
        "notes": design.notes,
        "warnings": ana.get("warnings", []),
        "extra": design.extra,
    }
