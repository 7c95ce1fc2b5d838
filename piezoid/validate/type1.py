"""Validation of integrating (walking) stages: point-to-point moves and periodic tracking.

The loops run on the plant as identified (integrator kept, no DC normalisation, starting
at rest at 0 µm) or on a walking virtual stage, with the controller seeing the position
plus sensor noise. Configurations, as in Li et al. (Mech. Syst. Signal Process. 2019, 128,
141-152): feedback alone, feedback + velocity feedforward, and (for an ``rc`` controller)
+ the repetitive controller.

References:

- point-to-point moves (1, 10, 100, 300 µm by default, or ``--ptp``), each set point
  shaped by the tracking differentiator fhan, which also supplies ẋd and ẍd; figures:
  settling time into ``±band`` of the target (default 25 nm, the paper's sensor
  resolution), overshoot [µm and %], steady error (mean |e| over the last 10 %);
- the paper's sine ``x_d = A sin(2π f t - π/2) + A`` (2.5 Hz, A = 50 µm) over eight
  periods; figures e_ma, e_rms, e_MA, e_MSD [µm] and e_mr [%] over the last two.

No I/O and no plotting here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piezoid.checks import loop_verdict
from piezoid.design.velocity_ff import MOVE_ERROR_SHARE
from piezoid.errors import ParameterError

__all__ = [
    "GAIN_KEYS",
    "PAPER_PTP_SETTLING_S",
    "WalkingValidation",
    "controller_from_gains",
    "li2019_table",
    "parse_gains",
    "ptp_metrics",
    "run_walking_validation",
    "sine_metrics",
    "walking_report_document",
]

#: Li et al. 2019's settling times into 25 nm for 1, 10, 100 and 300 µm moves [s].
PAPER_PTP_SETTLING_S = {1.0: 0.04, 10.0: 0.085, 100.0: 0.1, 300.0: 0.12}
#: Li et al. 2019's sine-tracking errors with RC (e_ma, e_rms, e_MA, e_MSD [µm], e_mr [%]).
PAPER_SINE_RC = {"e_ma": 1.9938, "rmse": 1.2053, "e_MA": -0.0255, "e_MSD": 1.2051, "e_mr": 1.99}

#: Keys ``--gains`` accepts, with their units (as the report states them).
GAIN_KEYS = {
    "kp": "V/um",
    "ki": "V/(um s)",
    "kd": "V s/um",
    "kf": "V per um/s",
    "ka": "V per um/s^2",
    "a": "um/s^2",
    "v_max": "um/s",
    "sensor_hz": "Hz",
}

SINE_PERIODS = 8
SINE_SCORED_PERIODS = 2


def parse_gains(text: str) -> dict[str, float]:
    """``"kp=0.046,ki=0.005,kf=4.95e-5,a=4e6"`` -> dict; units as :data:`GAIN_KEYS`."""
    out: dict[str, float] = {}
    for item in (p.strip() for p in text.split(",")):
        if not item:
            continue
        key, sep, val = item.partition("=")
        key = key.strip()
        if not sep or key not in GAIN_KEYS:
            raise ParameterError(
                f"--gains: {item!r} is not NAME=VALUE with NAME one of {', '.join(GAIN_KEYS)}"
            )
        try:
            v = float(val)
        except ValueError:
            raise ParameterError(f"--gains: {key} must be a number, got {val!r}") from None
        if not np.isfinite(v) or v < 0:
            raise ParameterError(f"--gains: {key} must be finite and >= 0, got {v}")
        out[key] = v
    if "kp" not in out:
        raise ParameterError("--gains needs at least kp (V/um)")
    return out


def controller_from_gains(
    gains: dict[str, float], ts: float, v_range: tuple[float, float]
) -> dict[str, Any]:
    """A type-1 ``pid`` controller document from user gains (what the loop law reads)."""
    from piezoid.design.common import discretise
    from piezoid.design.type1 import sensor_lowpass

    kp, ki = gains["kp"], gains.get("ki", 0.0)
    g = {
        "kp": kp,
        "ki": ki,
        "kd": gains.get("kd", 0.0),
        "kb": ki / kp if kp > 0 and ki > 0 else 0.0,
        "tau_f": ts,
        "kf": gains.get("kf", 0.0),
        "ka": gains.get("ka", 0.0),
    }
    blocks: dict[str, tuple[list[float], list[float]]] = {"C": ([kp, ki], [1.0, 0.0])}
    if gains.get("sensor_hz"):
        blocks["H"] = sensor_lowpass(gains["sensor_hz"])
    return {
        "method": "pid",
        "gains": g,
        "continuous": {k: {"num": n, "den": d} for k, (n, d) in blocks.items()},
        "discrete": {"ts": ts, "method": "tustin", "blocks": discretise(blocks, ts)},
        "extra": {
            "plant_type": 1,
            "v_range": list(v_range),
            "sensor_lowpass_hz": gains.get("sensor_hz"),
        },
        "stable_on_full_plant": None,
        "notes": ["gains given by the user (--gains)"],
    }


def ptp_metrics(
    t: np.ndarray, target: float, y: np.ndarray, band_um: float
) -> dict[str, float | None]:
    """Settling time [s] into ±band of ``target``, overshoot [µm, %], steady error [µm]."""
    if not np.all(np.isfinite(y)):
        return {
            "settling_time_s": None,
            "overshoot_um": None,
            "overshoot_pct": None,
            "steady_error_um": None,
        }
    outside = np.flatnonzero(np.abs(y - target) > band_um)
    settle = None
    if not (outside.size and outside[-1] == y.size - 1):
        settle = float(t[outside[-1] + 1]) if outside.size else 0.0
    over = max(0.0, float(np.max((y - target) * np.sign(target)))) if target else 0.0
    tail = y[-max(1, y.size // 10) :]
    return {
        "settling_time_s": settle,
        "overshoot_um": over,
        "overshoot_pct": 100.0 * over / abs(target) if target else None,
        "steady_error_um": float(np.mean(np.abs(target - tail))),
    }


def sine_metrics(r: np.ndarray, y: np.ndarray, u: np.ndarray) -> dict[str, float]:
    """The paper's error figures [µm] with e_mr in percent (over the samples given)."""
    from piezoid.metrics import tracking_metrics

    m = tracking_metrics(r, y, u)
    return {k: m[k] for k in ("e_ma", "rmse", "e_MA", "e_MSD")} | {"e_mr": 100.0 * m["e_mr"]}


@dataclass
class WalkingValidation:
    """All runs: ``ptp[config][move_um]`` and ``sine[config]`` metric dicts, plus traces."""

    ptp: dict[str, dict[float, dict[str, Any]]]
    sine: dict[str, dict[str, Any]]
    traces: dict[str, Any]
    notes: list[str]
    settings: dict[str, Any]
    reference: dict[str, dict[str, Any]] = field(default_factory=dict)


def _configs(controllers: list[dict[str, Any]]) -> list[tuple[str, dict[str, Any], bool, bool]]:
    """(name, controller, velocity feedforward on, RC on) for every runnable controller."""
    out = []
    for c in controllers:
        if c["method"] not in ("pid", "rc"):
            continue
        label = c.get("label", c["method"])
        out.append((f"{label}: feedback", c, False, False))
        out.append((f"{label}: feedback + velocity ff", c, True, False))
        if c["method"] == "rc":
            out.append((f"{label}: feedback + velocity ff + RC", c, True, True))
    return out


def run_walking_validation(
    plant: tuple[list[float], list[float]],
    ts: float,
    *,
    controllers: list[dict[str, Any]],
    fhan: dict[str, float],
    moves_um: tuple[float, ...] = (1.0, 10.0, 100.0, 300.0),
    band_um: float = 0.025,
    sine_hz: float | None = 2.5,
    sine_amp_um: float = 50.0,
    stage: Any = None,
    noise_rms: float = 0.0,
    seed: int = 0,
) -> WalkingValidation:
    """Run every configuration on the moves and on the sine (see the module docstring).

    Parameters
    ----------
    plant : (num, den)
        Identified plant V -> µm with one integrator.
    ts : float
        Sample period [s].
    controllers : list of dict
        Type-1 ``pid`` / ``rc`` controller documents (an optional ``label`` names them).
    fhan : dict
        ``a`` [µm/s²] and optionally ``v_max`` [µm/s] of the set-point shaping.
    moves_um : tuple of float
        Point-to-point moves from 0 µm [µm] (empty: none).
    band_um : float
        Settling band [µm].
    sine_hz, sine_amp_um : float
        The sine's frequency [Hz] (None: no sine run) and amplitude [µm].
    stage : StageSpec, optional
        A walking virtual stage to close the loops on instead of the model.
    noise_rms : float
        Sensor noise seen by the controller [µm].
    """
    from piezoid.design.type1 import check_type1, with_exact_integrator
    from piezoid.design.velocity_ff import (
        LinearStepper,
        hybrid_law,
        move_accel,
        ptp_reference,
        run_hybrid,
    )

    check_type1(*plant)
    if not (np.isfinite(band_um) and band_um > 0):
        raise ParameterError(f"--settle-band must be positive, got {band_um}")
    if any(not np.isfinite(m) or m == 0 for m in moves_um):
        raise ParameterError(f"--ptp moves must be nonzero numbers of um, got {moves_um}")
    full = ([float(v) for v in plant[0]], with_exact_integrator(plant[1]))
    configs = _configs(controllers)
    if not configs:
        raise ParameterError("a walking-stage validation needs a pid or rc controller (or --gains)")
    if stage is not None and stage.kind != "walking":
        raise ParameterError(f"stage {stage.name} is a {stage.kind} stage; the plant is type 1")

    def plant_stepper() -> Any:
        if stage is None:
            return LinearStepper(*full, ts)
        from piezoid.stage import StageStepper

        return StageStepper(stage, 1.0 / ts)

    a, v_max = float(fhan["a"]), fhan.get("v_max")
    pid_gains = [c["gains"] for c in controllers if c["method"] == "pid"]
    ptp: dict[str, dict[float, dict[str, Any]]] = {}
    sine: dict[str, dict[str, Any]] = {}
    traces: dict[str, Any] = {"ptp": {}, "sine": {}}
    for name, c, ff, rc in configs:
        if rc or (c["method"] == "rc" and c["extra"]["pid_gains"] in pid_gains):
            continue  # RC learns periodic references; an rc design's PID may repeat a pid's
        ptp[name] = {}
        own = c.get("extra", {}).get("fhan", fhan)
        cv = own.get("v_max")
        for move in moves_um:
            ca = move_accel(move, own, full)
            t_move = 2 * np.sqrt(abs(move) / ca) + (abs(move) / cv if cv else 0.0)
            duration = max(0.4, 4 * t_move)
            x1, v1 = ptp_reference(move, ts, ca, cv, duration)
            law = hybrid_law(c, ts, use_feedforward=ff, use_rc=False)
            run = run_hybrid(law, plant_stepper(), x1, v1, ts, noise_rms=noise_rms, seed=seed)
            m: dict[str, Any] = {"bounded": run.bounded}
            m.update(ptp_metrics(run.t, move, run.y, band_um))
            ptp[name][float(move)] = m
            traces["ptp"][(name, float(move))] = run
    w = 2 * np.pi * (sine_hz or 1.0)
    period = 1.0 / (sine_hz or 1.0)
    t = np.arange(round(SINE_PERIODS * period / ts)) * ts
    r = sine_amp_um * np.sin(w * t - np.pi / 2) + sine_amp_um
    rdot = sine_amp_um * w * np.cos(w * t - np.pi / 2)
    rddot = -sine_amp_um * w * w * np.sin(w * t - np.pi / 2)
    keep = t >= t[-1] + ts - SINE_SCORED_PERIODS * period - 1e-12
    for name, c, ff, rc in configs if sine_hz else []:
        run = run_hybrid(
            hybrid_law(c, ts, use_feedforward=ff, use_rc=rc),
            plant_stepper(),
            r,
            rdot,
            ts,
            rddot=rddot,
            noise_rms=noise_rms,
            seed=seed,
        )
        m = {"bounded": run.bounded}
        if run.bounded:
            m.update(sine_metrics(r[keep], run.y[keep], run.u[keep]))
        sine[name] = m
        traces["sine"][name] = run
    notes = [
        "loops closed on "
        + (
            f"the walking virtual stage {stage.name}"
            if stage is not None
            else "the identified plant as it is (integrator kept, no DC normalisation)"
        )
        + f", starting at rest at 0 um; sensor noise {noise_rms:g} um RMS seen by the controller",
        f"moves shaped by fhan with a = {a:.4g} um/s^2"
        + (f" and |v| <= {v_max:.4g} um/s" if v_max else "")
        + "".join(
            f" ({c.get('label', c['method'])}: a = {c['extra']['fhan']['a']:.4g} um/s^2)"
            for c in controllers
            if "fhan" in c.get("extra", {})
        )
        + (
            f" (the default a, capped for short moves at {MOVE_ERROR_SHARE:.1%} of the move "
            "over the feedforward residual c2)"
            if fhan.get("cap")
            else ""
        )
        + f"; settling into +-{band_um:g} um of the target (none: still outside at the end "
        "of the run, 0.4 s or four move times)",
    ]
    if sine_hz:
        notes.append(
            f"sine x_d = {sine_amp_um:g} sin(2 pi {sine_hz:g} t - pi/2) + {sine_amp_um:g} um "
            f"over {SINE_PERIODS} periods, scored over the last {SINE_SCORED_PERIODS}"
        )
    settings = {
        "moves_um": [float(m) for m in moves_um],
        "band_um": band_um,
        "a": a,
        "v_max": v_max,
        "sine_hz": sine_hz,
        "sine_amp_um": sine_amp_um,
    }
    return WalkingValidation(ptp, sine, traces, notes, settings)


def _best(sine: dict[str, dict[str, Any]]) -> str | None:
    ok = {k: v for k, v in sine.items() if v.get("bounded")}
    return min(ok, key=lambda k: ok[k]["rmse"]) if ok else None


def li2019_table(val: WalkingValidation) -> list[dict[str, Any]]:
    """The comparison with Li et al. 2019: sine errors with and without RC, PTP settling.

    Returns report tables (``title``, ``headers``, ``rows``).
    """
    sine_rows = [
        [name, m.get("e_ma"), m.get("rmse"), m.get("e_MA"), m.get("e_MSD"), m.get("e_mr")]
        for name, m in val.sine.items()
    ]
    p = PAPER_SINE_RC
    sine_rows.append(
        ["Li et al. 2019 (bench, with RC)", p["e_ma"], p["rmse"], p["e_MA"], p["e_MSD"], p["e_mr"]]
    )
    moves = val.settings["moves_um"]
    ptp_rows = []
    for name, per in val.ptp.items():
        ptp_rows.append([name] + [per[m]["settling_time_s"] for m in moves])
        ptp_rows.append([f"{name}: overshoot [um]"] + [per[m]["overshoot_um"] for m in moves])
    if all(m in PAPER_PTP_SETTLING_S for m in moves):
        ptp_rows.append(["Li et al. 2019 (bench)"] + [PAPER_PTP_SETTLING_S[m] for m in moves])
    s = val.settings
    extra = []
    if val.reference:
        src = next(iter(val.reference.values()))["reference"]
        extra.append(
            {
                "title": f"Reference {src} shaped by fhan: after its last set-point change",
                "headers": ["configuration", "settling [s]", "overshoot [um]", "steady error [um]"],
                "rows": [
                    [n, m["settling_time_s"], m["overshoot_um"], m["steady_error_um"]]
                    for n, m in val.reference.items()
                ],
            }
        )
    return [
        *extra,
        {
            "title": f"Sine {s['sine_hz'] or 0:g} Hz, {s['sine_amp_um']:g} um amplitude "
            f"(last {SINE_SCORED_PERIODS} periods)",
            "headers": [
                "configuration",
                "e_ma [um]",
                "e_rms [um]",
                "e_MA [um]",
                "e_MSD [um]",
                "e_mr [%]",
            ],
            "rows": sine_rows,
        },
        {
            "title": f"Point-to-point settling time into +-{s['band_um']:g} um [s]",
            "headers": ["configuration"] + [f"{m:g} um" for m in moves],
            "rows": ptp_rows,
        },
    ]


def walking_report_document(
    val: WalkingValidation,
    *,
    plant_doc: dict[str, Any],
    controllers: list[dict[str, Any]],
    criteria: dict[str, float],
    inputs: dict[str, str],
) -> dict[str, Any]:
    """The ``report`` body for a walking stage (the layout :func:`render_html` reads)."""
    best = _best(val.sine)
    hm = val.sine.get(best, {}) if best else {}
    checks, passed = [], True
    for key, limit in criteria.items():
        metric = {"max_rmse": "rmse", "max_error": "e_ma"}[key]
        value = hm.get(metric)
        ok = value is not None and value <= limit
        passed &= ok
        checks.append(
            f"{metric} of '{best}' on the sine = "
            f"{'-' if value is None else format(value, '.4g')} um <= {limit:g} um: "
            f"{'pass' if ok else 'FAIL'}"
        )
    if not checks:
        checks.append("no acceptance criteria given")
    bounded = all(m.get("bounded") for m in val.sine.values()) and all(
        m.get("bounded") for per in val.ptp.values() for m in per.values()
    )
    runs: dict[str, dict[str, Any]] = {"sine": val.sine}
    for cfg, per in val.ptp.items():
        for move, m in per.items():
            runs.setdefault(f"ptp {move:g} um", {})[cfg] = m
    # the scored window is whole periods of A sin + A: its RMS about the mean is A / sqrt(2)
    sine_rms = {"sine": float(val.settings["sine_amp_um"]) / np.sqrt(2.0)} if val.sine else {}
    passed, checks = loop_verdict(passed, checks, runs, sine_rms)
    items: dict[str, Any] = {
        "plant": inputs.get("plant", ""),
        "plant type": "1 (integrator: walking drive)",
        "controllers": ", ".join(c.get("label", c["method"]) for c in controllers) or "none",
        "best configuration (sine)": best or "none (no loop was bounded)",
        "its e_rms [um]": hm.get("rmse"),
        "its e_ma [um]": hm.get("e_ma"),
        "its e_mr [%]": hm.get("e_mr"),
        "every loop bounded": bounded,
    }
    for name, per in val.ptp.items():
        if "velocity ff" in name:
            for move, m in per.items():
                items[f"{name}: {move:g} um settles in [s]"] = m["settling_time_s"]
    diag = plant_doc.get("diagnostics", {})
    plant_rows = [
        [p["re"], p["im"], p["omega_n"], p["zeta"], p["freq_hz"]] for p in plant_doc["poles"]
    ]
    ctl_rows = []
    for c in controllers:
        g = c["gains"] if c["method"] != "rc" else {**c["extra"]["pid_gains"], **c["gains"]}
        gains = ", ".join(f"{k} {v:.4g}" for k, v in g.items() if isinstance(v, (int, float)))
        ctl_rows.append([c.get("label", c["method"]), c.get("stable_on_full_plant"), gains])
    units = ", ".join(f"{k} [{u}]" for k, u in GAIN_KEYS.items())
    sections = {
        "hysteresis": {
            "notes": ["none: a walking drive is modelled without hysteresis (Li et al. 2019)"]
        },
        "plant": {
            "tables": [
                {
                    "title": "Poles (one at s = 0: the walking drive's integrator)",
                    "headers": ["re", "im", "omega_n [rad/s]", "zeta", "f [Hz]"],
                    "rows": plant_rows,
                }
            ],
            "notes": [f"fit relative error {diag.get('rel_error', float('nan')):.4g}"],
        },
        "controllers": {
            "tables": [
                {
                    "title": "Controllers",
                    "headers": ["controller", "stable on full plant", "gains"],
                    "rows": ctl_rows,
                }
            ],
            "notes": [f"gain units: {units}"],
        },
        "closed_loop": {"tables": li2019_table(val), "notes": list(val.notes)},
    }
    return {
        "summary": {"items": items, "pass": passed, "criteria": checks},
        "sections": sections,
        "walking": {
            "ptp": {n: {f"{m:g}": v for m, v in per.items()} for n, per in val.ptp.items()},
            "sine": val.sine,
            "settings": val.settings,
            "reference": val.reference,
        },
    }


def is_type1_plant(plant_doc: dict[str, Any]) -> bool:
    """Whether a ``plant-model`` artifact has an integrator (routes ``validate`` here)."""
    from piezoid.design.type1 import integrator_count

    return integrator_count([float(v) for v in plant_doc["tf"]["den"]]) > 0


def run_walking_report(
    *,
    plant_path: str,
    controller_paths: list[str],
    gains: dict[str, float] | None,
    stage: str | None,
    reference_path: str | None,
    moves_um: tuple[float, ...] | None,
    band_um: float,
    noise_rms: float,
    seed: int,
    criteria: dict[str, float],
) -> tuple[dict[str, Any], str]:
    """``validate`` for a type-1 plant, from artifact files: the report and its HTML."""
    from pathlib import Path

    from piezoid.artifacts import load_artifact, make_artifact
    from piezoid.design.type1 import check_type1, with_exact_integrator
    from piezoid.design.velocity_ff import default_fhan_gains
    from piezoid.validate.report import render_html

    plant_doc = load_artifact(plant_path, "plant-model")
    plant = ([float(v) for v in plant_doc["tf"]["num"]], [float(v) for v in plant_doc["tf"]["den"]])
    check_type1(*plant)
    docs = [load_artifact(p, "controller") for p in controller_paths]
    ts = plant_doc.get("provenance", {}).get("dt_s")
    if ts is None and docs:
        ts = docs[0]["discrete"]["ts"]
    if ts is None:
        raise ParameterError(f"{plant_path}: no sample period in the plant or the controllers")
    for p, c in zip(controller_paths, docs, strict=True):
        if abs(c["discrete"]["ts"] - ts) > 1e-12 * ts:
            raise ParameterError(
                f"{Path(p).name}: discretised at {c['discrete']['ts']:g} s, the plant at {ts:g} s"
            )
        if c["method"] in ("pid", "rc") and c.get("extra", {}).get("plant_type") != 1:
            raise ParameterError(
                f"{Path(p).name}: a {c['method']} design for a type-0 plant; design it on this "
                "type-1 plant (design-controller) or give --gains"
            )
    st = None
    if stage:
        from piezoid.stage import load_stage

        st = load_stage(stage)
    loops = [c for c in docs if c["method"] in ("pid", "rc")]
    v_range: tuple[float, float] = (-10.0, 10.0)
    if loops:
        v_range = tuple(loops[0]["extra"]["v_range"])
    elif st is not None:
        v_range = (st.v_min, st.v_max)
    fh = next((c for c in docs if c["method"] == "fhan"), None)
    full = (plant[0], with_exact_integrator(plant[1]))
    if fh is not None:
        fhan = {**fh["gains"], "cap": bool(fh.get("extra", {}).get("a_default"))}
    else:
        fhan = default_fhan_gains(full, ts, v_range)
    if gains is not None:
        g = dict(gains)
        if "sensor_hz" not in g and loops and loops[0]["extra"].get("sensor_lowpass_hz"):
            g["sensor_hz"] = loops[0]["extra"]["sensor_lowpass_hz"]
        given = controller_from_gains(g, ts, v_range)
        given["label"] = "given gains"
        loops.append(given)
        if "a" in gains:
            # the given a shapes the given gains' moves only
            given["extra"]["fhan"] = {"a": gains["a"], "v_max": gains.get("v_max")}
    moves = moves_um if moves_um else tuple(PAPER_PTP_SETTLING_S)
    val = run_walking_validation(
        plant,
        ts,
        controllers=loops,
        fhan=fhan,
        moves_um=moves,
        band_um=band_um,
        stage=st,
        noise_rms=noise_rms,
        seed=seed,
    )
    if reference_path:
        _add_reference(val, reference_path, plant, ts, loops, fhan, st, noise_rms, seed)
    body = walking_report_document(
        val,
        plant_doc=plant_doc,
        controllers=loops,
        criteria=criteria,
        inputs={"plant": Path(plant_path).name},
    )
    if gains is not None:
        body["sections"]["controllers"]["notes"].append(
            "--gains read as: " + ", ".join(f"{k} = {v:g} {GAIN_KEYS[k]}" for k, v in gains.items())
        )
    prov = {
        "plant": Path(plant_path).name,
        "controllers": [Path(p).name for p in controller_paths],
        "gains": gains,
        "stage": stage,
        "noise_rms_um": noise_rms,
        "seed": seed,
        "ts": ts,
    }
    from piezoid.validate.type1_plots import walking_images

    images = walking_images(val)
    body["sections"]["closed_loop"]["images"] = list(images)
    body["sections"]["closed_loop"]["captions"] = {
        name: (
            "Sine tracking over the last scored periods: reference and output [µm] of each "
            "configuration against time [s] (top), tracking error [µm] (bottom)."
            if name == "sine.png"
            else "The largest point-to-point move (fhan-shaped): distance to the target [µm, "
            "log scale] of each configuration against time [s]; the dashed line is the "
            "settling band."
        )
        for name in images
    }
    doc = make_artifact("report", body, provenance=prov)
    return doc, render_html(doc, images)


def _add_reference(
    val: WalkingValidation,
    path: str,
    plant: tuple[list[float], list[float]],
    ts: float,
    loops: list[dict[str, Any]],
    fhan: dict[str, Any],
    stage: Any,
    noise_rms: float,
    seed: int,
) -> None:
    """A set-point CSV, shaped by fhan, run with every non-RC configuration."""
    from piezoid.data import read_reference
    from piezoid.design.fhan import td_profile
    from piezoid.design.type1 import with_exact_integrator
    from piezoid.design.velocity_ff import LinearStepper, hybrid_law, run_hybrid

    ref = read_reference(path)
    if abs(ref.dt - ts) > 1e-6 * ts:
        raise ParameterError(f"{ref.source}: sampled at {ref.dt:g} s, the loops run at {ts:g} s")
    x1, v1 = td_profile(ref.r, fhan["a"], ts, v_max=fhan.get("v_max"))
    changes = np.flatnonzero(np.diff(ref.r) != 0)
    k0 = int(changes[-1]) + 1 if changes.size else 0
    full = (plant[0], with_exact_integrator(plant[1]))
    for name, c, ff, rc in _configs(loops):
        if rc:
            continue
        if stage is None:
            stepper: Any = LinearStepper(*full, ts)
        else:
            from piezoid.stage import StageStepper

            stepper = StageStepper(stage, 1.0 / ts)
        run = run_hybrid(
            hybrid_law(c, ts, use_feedforward=ff, use_rc=False),
            stepper,
            x1,
            v1,
            ts,
            noise_rms=noise_rms,
            seed=seed,
        )
        m: dict[str, Any] = {"bounded": run.bounded, "reference": ref.source}
        m.update(
            ptp_metrics(
                run.t[k0:] - run.t[k0], float(ref.r[-1]), run.y[k0:], val.settings["band_um"]
            )
        )
        val.reference[name] = m
