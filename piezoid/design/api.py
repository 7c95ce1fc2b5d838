"""From a plant-model artifact to controller designs: the layer ``design-controller`` calls.

Each method is designed on the reduction its paper uses, analysed on that model and on
the full identified plant, discretised, and (for the nonlinear laws) checked by a
closed-loop simulation on the full plant. No I/O here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.design.common import LOOPS, Design, analyse
from piezoid.design.discrete_plant import DiscretePlant, run_law_loop
from piezoid.design.loopcheck import LoopCheck
from piezoid.design.sampled import MarginCriteria
from piezoid.errors import FitError, ParameterError
from piezoid.registry import DESIGN_METHODS, design_method_spec

__all__ = [
    "METHODS",
    "controller_artifact",
    "controller_body",
    "design_method",
    "loop_check",
    "plant_document",
    "simulate_design",
]

#: Design methods, from the registry (:data:`piezoid.registry.DESIGN_METHODS`).
METHODS = tuple(DESIGN_METHODS)


def _reduced(doc: dict[str, Any], name: str, method: str) -> dict[str, Any]:
    r = doc["reduced"].get(name, {})
    if not r or "error" in r:
        why = r.get("error", "missing") if isinstance(r, dict) else "missing"
        raise FitError(
            f"{method} is designed on the {name.replace('_', '-')} reduction, "
            f"which is unavailable: {why}"
        )
    return r


def plant_document(plant: Any) -> dict[str, Any]:
    """The ``plant-model`` fields of a plant given as an artifact dict or a fitted plant.

    Accepts a loaded artifact (dict), a :class:`piezoid.plant.identify.PlantFit`, or any
    object with ``to_artifact()`` (the API's typed results).
    """
    if isinstance(plant, dict):
        return plant
    if hasattr(plant, "to_artifact"):
        return plant.to_artifact()
    from piezoid.plant.identify import PlantFit, plant_body

    if isinstance(plant, PlantFit):
        return plant_body(plant)
    raise ParameterError(
        f"a plant must be a plant-model artifact or a fitted plant, got {type(plant).__name__}"
    )


def design_method(
    doc: Any,
    method: str,
    ts: float,
    *,
    omega_b: float | None = None,
    period_s: float = 0.2,
    v_range: tuple[float, float] = (0.0, 150.0),
    hysteresis: str | None = None,
    multirate_n: int = 10,
    sensor_hz: float | None = None,
    max_accel: float | None = None,
    max_velocity: float | None = None,
    discretisation: str = "tustin",
    criteria: MarginCriteria | None = None,
    frf: Any = None,
    frf_carries: str = "both",
    allow_low_margins: bool = False,
) -> Design:
    """Design one method on a plant.

    Parameters
    ----------
    doc : dict or PlantFit
        A loaded ``plant-model`` artifact, or a fitted plant (see :func:`plant_document`).
    method : str
        One of :data:`METHODS` (the design registry, :mod:`piezoid.registry`).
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
    sensor_hz : float, optional
        Sensor low-pass cut-off [Hz] in the feedback path (pid, rc).
    max_accel, max_velocity : float, optional
        fhan's limits [µm/s², µm/s].
    discretisation : {"tustin", "zoh"}
        How the blocks will be discretised (the searches check the sampled loop).
    criteria : MarginCriteria, optional
        Margins the ωb searches and the PID tuning must meet (default GM >= 6 dB,
        PM >= 45°).
    frf : (freq_hz, h), optional
        Measured points to check on; default the plant's own (:func:`loop_check`).
    frf_carries : str
        What the measured points carry of the sampled loop (hold, delay, both, none).
    allow_low_margins : bool
        A search finding nothing that meets the margins keeps its best stable design.

    Plants with an integrator (walking stages) go to
    :func:`piezoid.design.velocity_ff.design_type1_method`.
    """
    from piezoid.plant.identify import plant_delay

    spec = design_method_spec(method)
    doc = plant_document(doc)
    full = _full(doc)
    from piezoid.design.type1 import integrator_count

    if integrator_count(full[1]) > 0:
        from piezoid.design.velocity_ff import design_type1_method

        return design_type1_method(
            full,
            method,
            ts,
            period_s=period_s,
            v_range=v_range,
            sensor_hz=sensor_hz,
            max_accel=max_accel,
            max_velocity=max_velocity,
            delay_s=plant_delay(doc),
        )
    if sensor_hz is not None:
        raise ParameterError(
            "--sensor-lowpass is supported for type-1 (integrating) plants; this plant has a "
            "finite DC gain"
        )
    if max_velocity is not None:
        raise ParameterError("--max-velocity applies to type-1 (integrating) plants only")
    opts = {
        "omega_b": omega_b,
        "period_s": period_s,
        "v_range": tuple(v_range),
        "hysteresis": hysteresis,
        "multirate_n": multirate_n,
        "max_accel": max_accel,
        "check": loop_check(
            doc,
            float(ts),
            method=discretisation,
            criteria=criteria,
            frf=frf,
            carries=frf_carries,
            allow_short=allow_low_margins,
        ),
    }
    return spec.get("designer")(doc, float(ts), opts)


def loop_check(
    doc: dict[str, Any],
    ts: float,
    *,
    method: str = "tustin",
    criteria: MarginCriteria | None = None,
    frf: Any = None,
    carries: str = "both",
    allow_short: bool = False,
) -> LoopCheck:
    """The acceptance test of designs on a plant (:class:`piezoid.design.loopcheck.LoopCheck`).

    ``frf`` (freq_hz [Hz], h) replaces the plant's own measured points (its
    ``measured_frf``, else its fitted ``frf``).
    """
    from piezoid.design.measured import frf_of_plant
    from piezoid.plant.identify import plant_delay

    points = frf_of_plant(doc) if frf is None else frf
    return LoopCheck(
        _full(doc),
        plant_delay(doc),
        ts,
        method=method,
        criteria=criteria,
        frf=points,
        carries=carries,
        allow_short=allow_short,
    )


def _full(doc: dict[str, Any]) -> tuple[list[float], list[float]]:
    return [float(v) for v in doc["tf"]["num"]], [float(v) for v in doc["tf"]["den"]]


def _omega_m(doc: dict[str, Any]) -> float | None:
    second = doc["reduced"].get("second_order", {})
    return second.get("omega_m") if "error" not in second else None


def _pavpf(doc: dict[str, Any], ts: float, o: dict[str, Any]) -> Design:
    from piezoid.design.pavpf import design_pavpf

    return design_pavpf(
        _reduced(doc, "third_order", "pavpf"),
        _full(doc),
        omega_b=o["omega_b"],
        omega_m=_omega_m(doc),
        check=o["check"],
    )


def _pvpf(doc: dict[str, Any], ts: float, o: dict[str, Any]) -> Design:
    from piezoid.design.pvpf import design_pvpf

    return design_pvpf(
        _reduced(doc, "second_order", "pvpf"), omega_b=o["omega_b"], check=o["check"]
    )


def _pid(doc: dict[str, Any], ts: float, o: dict[str, Any]) -> Design:
    from piezoid.design.pid import design_pid

    return design_pid(_full(doc), ts, v_range=o["v_range"], omega_m=_omega_m(doc), check=o["check"])


def _rc(doc: dict[str, Any], ts: float, o: dict[str, Any]) -> Design:
    from piezoid.design.repetitive import design_rc

    pid = _pid(doc, ts, o)
    rc = design_rc(_full(doc), pid.blocks["C"], ts, o["period_s"])
    extra = {**rc.extra, "pid_gains": pid.gains, "v_range": list(o["v_range"])}
    return Design(rc.method, rc.gains, rc.blocks, rc.loop, rc.model, rc.notes + pid.notes, extra)


def _multirate(doc: dict[str, Any], ts: float, o: dict[str, Any]) -> Design:
    from piezoid.design.multirate import design_multirate

    return design_multirate(_pid(doc, ts, o), ts, n=o["multirate_n"], hysteresis=o["hysteresis"])


def _smc(doc: dict[str, Any], ts: float, o: dict[str, Any]) -> Design:
    from piezoid.design.smc import design_smc, design_smc_second_order

    second = doc["reduced"].get("second_order", {})
    if second and "error" not in second:
        # a resonance the loop reaches: the surface carries the error's rate (relative degree 2)
        return design_smc_second_order(second, _full(doc), ts, v_range=o["v_range"])

    return design_smc(
        _reduced(doc, "first_order", "smc"),
        _full(doc),
        ts,
        omega_m=_omega_m(doc),
        v_range=o["v_range"],
    )


def _backstepping(doc: dict[str, Any], ts: float, o: dict[str, Any]) -> Design:
    from piezoid.design.backstepping import design_backstepping

    return design_backstepping(
        _reduced(doc, "second_order", "backstepping"), _full(doc), ts, v_range=o["v_range"]
    )


def _fhan(doc: dict[str, Any], ts: float, o: dict[str, Any]) -> Design:
    from piezoid.design.fhan import design_fhan

    return design_fhan(
        _reduced(doc, "second_order", "fhan"), ts, v_range=o["v_range"], max_accel=o["max_accel"]
    )


def simulate_design(
    controller: dict[str, Any],
    full: tuple[list[float], list[float]],
    ts: float,
    delay_s: float = 0.0,
) -> dict[str, Any]:
    """Closed-loop check on the full plant: a 20 %-stroke step and a 5 Hz sine.

    The plant's dead time ``delay_s`` [s] is simulated exactly (ZOH sampling).

    ``controller`` is the controller document (gains, blocks, discretisation). The loop
    starts at rest at the amplifier minimum, settles at 40 % of the stroke and steps to
    60 % at 0.2 s (final error over the last 0.1 s); the sine spans 20-80 %. Returns
    ``bounded``, the final step error [µm] and the sine's RMS error [µm]; for methods
    without a feedback law (fhan) an empty dict.
    """
    from piezoid.design.laws import controller_law

    if not design_method_spec(controller["method"]).feedback:
        return {}
    if controller["extra"].get("plant_type") == 1:
        from piezoid.design.velocity_ff import simulate_type1_design

        return simulate_type1_design(controller, full, ts)
    plant = DiscretePlant.from_tf_delayed(*full, ts, delay_s)
    v_range = tuple(controller["extra"].get("v_range", (0.0, 150.0)))
    stroke = plant.dc * (v_range[1] - v_range[0])
    n = int(0.6 / ts)
    t = np.arange(n) * ts
    step = np.where(t >= 0.2, 0.6 * stroke, 0.4 * stroke)
    sine = 0.5 * stroke - 0.3 * stroke * np.cos(2 * np.pi * 5 * t)
    out: dict[str, Any] = {}
    for name, ref in (("step", step), ("sine", sine)):
        law = controller_law(controller, ts, v_range)
        rdot = np.gradient(ref, ts)
        rddot = np.gradient(rdot, ts)
        ys, _ = run_law_loop(plant, law, ref, rdot, rddot, u0=v_range[0])
        bounded = bool(np.all(np.isfinite(ys)) and np.max(np.abs(ys)) < 10 * stroke)
        err = ref - ys
        if name == "step":
            out["step_final_error_um"] = float(np.mean(np.abs(err[t > 0.5]))) if bounded else None
        else:
            out["sine_rmse_um"] = float(np.sqrt(np.mean(err[t > 0.2] ** 2))) if bounded else None
        out[f"{name}_bounded"] = bounded
    out["bounded"] = bool(out["step_bounded"] and out["sine_bounded"])
    return out


def controller_body(
    design: Design,
    doc: Any,
    ts: float,
    discretisation: str,
    *,
    criteria: MarginCriteria | None = None,
    frf: Any = None,
    frf_carries: str = "both",
) -> dict[str, Any]:
    """Fields of a ``controller`` artifact, with the analysis and the full-plant checks.

    A linear loop is also checked by :func:`loop_check` (``criteria``, ``frf``,
    ``frf_carries`` as there): the sampled loop on the model goes to
    ``predicted.full.sampled``, the loop on the measured points to ``predicted.measured``,
    and the verdict to ``margins``.
    """
    doc = plant_document(doc)
    full = ([float(v) for v in doc["tf"]["num"]], [float(v) for v in doc["tf"]["den"]])
    from piezoid.plant.identify import plant_delay

    ana = analyse(design, full, ts, method=discretisation, delay_s=plant_delay(doc))
    law_doc = {
        "method": design.method,
        "gains": design.gains,
        "continuous": {k: {"num": list(n), "den": list(d)} for k, (n, d) in design.blocks.items()},
        "discrete": ana["discrete"],
        "extra": design.extra,
    }
    sim = simulate_design(law_doc, full, ts, plant_delay(doc))
    pf = ana.get("predicted_full", {})
    stable_full = None if not pf else bool(pf["stable"] and pf["stable_sampled"])
    if design.method == "rc":
        stable_full = bool(design.extra["rc_stable"] and stable_full)
    if design.method in ("smc", "backstepping"):
        stable_full = sim.get("bounded")
    predicted = {"model": ana.get("predicted_model"), "full": ana.get("predicted_full")}
    notes = design.notes + ana.get("notes", [])
    warnings = list(ana.get("warnings", [])) + _reduction_warnings(design.method, doc)
    if stable_full is False:
        # a note may only claim what the artifact says
        notes = [n for n in notes if "stable on the full plant" not in n]
    margins = None
    if pf and design.loop in LOOPS:
        check = loop_check(
            doc, ts, method=discretisation, criteria=criteria, frf=frf, carries=frf_carries
        )
        v = check.verdict(design)
        predicted["full"] = {**pf, "sampled": v.model.as_dict()}
        if v.measured is not None:
            predicted["measured"] = v.measured.as_dict()
            notes += list(v.measured.notes)
        margins = {
            "criteria": check.criteria.as_dict(),
            "on": check.where(),
            "model": not v.model.shortfalls(check.criteria),
            "measured": None
            if v.measured is None
            else not v.measured.figures.shortfalls(check.criteria),
            "pass": v.ok,
            "shortfalls": v.reasons,
        }
        if "margin_range" in design.extra:
            margins["feasible"] = design.extra["margin_range"]
    return {
        "method": design.method,
        "gains": design.gains,
        "continuous": law_doc["continuous"],
        "discrete": ana["discrete"],
        "loop": design.loop,
        "design_model": {"num": design.model[0], "den": design.model[1]},
        "predicted": predicted,
        "simulation": sim,
        "stable_on_full_plant": stable_full,
        "margins": margins,
        "notes": notes,
        "warnings": warnings,
        "extra": design.extra,
    }


#: The reduction each method is designed on.
_REDUCTION_OF = {
    "pavpf": "third_order",
    "pvpf": "second_order",
    "smc": "second_order",
    "backstepping": "second_order",
    "fhan": "second_order",
}


def _reduction_warnings(method: str, doc: dict[str, Any]) -> list[str]:
    """A warning when the method's reduction departs from the measured magnitude."""
    from piezoid.plant.fiterrors import REDUCTION_DEPARTURE_DB

    name = _REDUCTION_OF.get(method)
    dep = (doc.get("diagnostics") or {}).get("reductions", {}).get(name) if name else None
    if not dep or dep["max_db"] <= REDUCTION_DEPARTURE_DB:
        return []
    return [
        f"designed on the {name.replace('_', '-')} reduction, which departs from the measured "
        f"magnitude by {dep['max_db']:.3g} dB at {dep['at_hz']:.4g} Hz (limit "
        f"{REDUCTION_DEPARTURE_DB:g} dB): judge it by its figures on the full plant and the data"
    ]


def controller_artifact(
    body: dict[str, Any], plant_doc: dict[str, Any], plant_name: str, ts: float
) -> dict[str, Any]:
    """The ``controller`` artifact of a design body (from :func:`controller_body`).

    Used by ``design-controller``, the pipeline and :func:`piezoid.design_controller`, so
    the three write the same bytes for the same plant.
    """
    from piezoid.artifacts import make_artifact

    prov = {"plant": plant_name, "plant_provenance": plant_doc.get("provenance", {}), "ts": ts}
    return make_artifact("controller", body, provenance=prov)
