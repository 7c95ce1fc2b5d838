"""Validation runs and the report: configurations side by side, metrics, HTML and JSON.

Configurations compared, as Zhu et al. 2024 Table 6 and del Rio et al. 2025 Table 6 do:
feedforward only (the inverse hysteresis model, open loop), each controller alone, and each
controller with the feedforward added (the composite). Metrics per run (as Li et al. 2019
and del Rio et al. 2025 define them) are computed after the first tenth of the run
(start-up).
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piezoid import progress
from piezoid.checks import loop_verdict
from piezoid.design.prediction import Prediction
from piezoid.metrics import loop_width, tracking_metrics
from piezoid.validate.approach import APPROACH_S, HOLD_S, after_approach, with_approach
from piezoid.validate.loop import LoopResult, simulate_loop
from piezoid.validate.report_html import render_html

__all__ = ["Validation", "references", "render_html", "run_validation", "step_metrics"]

#: Controllers whose law adds the inverse-hysteresis feedforward (SMC and backstepping
#: replace their own static model inverse by it).
FF_COMPATIBLE = ("pavpf", "pvpf", "pid", "rc", "multirate", "smc", "backstepping")

#: Periods [s] of the periodic references that run :data:`N_PERIODS` periods and are
#: scored over the last two (the slower ones, 1 Hz and the 1 s multi-frequency profile,
#: run about one period, scored after the first tenth: ten periods of them would
#: multiply the validation's time).
PERIODS = {
    "triangle_5hz": 0.2,
    "sine_5hz": 0.2,
    "sine_10hz": 0.1,
    "sine_15hz": 1 / 15,
    "sine_20hz": 0.05,
}
N_PERIODS = 10
#: References run only for the configurations of the paper table they serve (time).
REF_CONFIGS = {
    "triangle_1hz": ("pid", "pid + feedforward", "backstepping", "backstepping + feedforward"),
    "sine_15hz": ("feedforward only", "pid + feedforward", "smc", "smc + feedforward"),
}
#: References the multirate row runs on: its plant runs N times faster, so it is
#: simulated where it shows (the triangle, a 10 Hz sine, the step).
MULTIRATE_REFS = ("triangle_5hz", "sine_10hz", "step")
#: Periods [s] of the slower periodic references (RC's N on them; not run ten times).
SLOW_PERIODS = {"sine_1hz": 1.0, "triangle_1hz": 1.0, "multi": 1.0}


def step_shaping_accel(plant: tuple[list[float], list[float]], move_um: float) -> float | None:
    """Acceleration limit a [µm/s²] of the tracking differentiator for a step of move_um.

    The time-optimal move (accelerate, then brake, each for half the move) is given
    pulses one period of the plant's least-damped resonance long, so the two pulses
    leave (nearly) no residual vibration: ``a = move / T_m²``. None without a resonance.
    """
    poles = np.roots(np.asarray(plant[1], dtype=float))
    osc = poles[np.abs(poles.imag) > 1e-9]
    if osc.size == 0 or move_um <= 0:
        return None
    p = osc[np.argmin(-osc.real / np.abs(osc))]  # the least damped pair
    t_m = 2 * np.pi / abs(p.imag)
    return float(move_um / t_m**2)


def shape_step(r: np.ndarray, ts: float, a: float) -> np.ndarray:
    """A step reference run through the tracking differentiator fhan (Li et al. 2019, Eq. 12-13)."""
    from piezoid.design.fhan import td_profile

    x, _ = td_profile(r, a, ts, x0=float(r[0]))
    return x


def references(
    ts: float, low: float, high: float, *, step_accel: float | None = None
) -> dict[str, np.ndarray]:
    """The standard references [µm] between ``low`` and ``high``.

    ``step`` (from 20 % to 60 % of the range at 0.02 s), ``triangle_5hz`` (the full range,
    as Zhu et al. 2024's 5 Hz triangle), sines at 1, 5, 10, 20 Hz (the PI + ISMC paper),
    and a multi-frequency profile (1 + 5 + 10 Hz). Periodic references start at their
    minimum; those in :data:`PERIODS` run :data:`N_PERIODS` periods (repetitive control
    needs them to learn).
    With ``step_accel`` [µm/s²] the step is shaped by the tracking differentiator
    (:func:`shape_step`) and the raw one is kept as ``step_unshaped``.
    """
    span = high - low

    def tvec(d: float) -> np.ndarray:
        return np.arange(round(d / ts)) * ts

    out: dict[str, np.ndarray] = {}
    t = tvec(0.25)
    out["step"] = np.where(t >= 0.02, low + 0.6 * span, low + 0.2 * span)
    if step_accel is not None:
        out["step_unshaped"] = out["step"]
        out["step"] = shape_step(out["step"], ts, step_accel)
    t = tvec(N_PERIODS * PERIODS["triangle_5hz"])
    out["triangle_5hz"] = low + span * (1 - np.abs(2 * ((5 * t) % 1) - 1))
    t = tvec(1.2)
    out["triangle_1hz"] = low + span * (1 - np.abs(2 * (t % 1) - 1))
    for f in (1, 5, 10, 15, 20):
        t = tvec(N_PERIODS * PERIODS.get(f"sine_{f}hz", 0.12))
        out[f"sine_{f}hz"] = low + 0.5 * span * (1 - np.cos(2 * np.pi * f * t))
    t = tvec(1.2)
    multi = (
        (1 - np.cos(2 * np.pi * t))
        + 0.4 * (1 - np.cos(2 * np.pi * 5 * t))
        + 0.2 * (1 - np.cos(2 * np.pi * 10 * t))
    )
    out["multi"] = low + span * multi / multi.max()
    return out


def step_start(r: np.ndarray) -> int:
    """First sample at which a step reference leaves its start value (0 if it never does).

    Step metrics are measured from there: before it the loop only settles from rest onto
    the reference's start value, an error that says nothing about the controller.
    """
    moved = np.flatnonzero(np.asarray(r) != r[0])
    return max(int(moved[0]) - 1, 0) if moved.size else 0


def step_metrics(
    t: np.ndarray, r: np.ndarray, y: np.ndarray, band: float
) -> dict[str, float | None]:
    """Overshoot [%] and settling time [s] into ±band of the final reference, after the step."""
    k = int(np.flatnonzero(np.diff(r) != 0)[0]) + 1 if np.any(np.diff(r) != 0) else 0
    r0, r1 = r[k - 1] if k else r[0], r[-1]
    change = r1 - r0
    yy = y[k:]
    if change == 0 or not np.all(np.isfinite(yy)):
        return {"overshoot_pct": None, "settling_time_s": None}
    over = 100.0 * max(0.0, float(np.max((yy - r1) * np.sign(change))) / abs(change))
    outside = np.flatnonzero(np.abs(yy - r1) > band)
    settle = (
        None
        if outside.size and outside[-1] == yy.size - 1
        else float((outside[-1] + 1 if outside.size else 0) * (t[1] - t[0]))
    )
    return {"overshoot_pct": over, "settling_time_s": settle}


def _runs_on(rname: str, name: str) -> bool:
    """Whether configuration ``name`` runs on reference ``rname`` (progress counts)."""
    if rname in REF_CONFIGS and name not in REF_CONFIGS[rname]:
        return False
    return not (name == "multirate + feedforward" and rname not in MULTIRATE_REFS)


@dataclass
class Validation:
    """All runs of a validation: ``runs[reference][configuration] -> metrics``.

    ``multirate`` holds the slower-feedback comparison (Zareinejad et al. 2009 Fig. 5), if any.
    """

    runs: dict[str, dict[str, dict[str, Any]]]
    traces: dict[str, dict[str, LoopResult]]
    config_names: list[str]
    notes: list[str]
    multirate: dict[str, Any] | None = None
    smc_inverse: dict[str, Any] | None = None
    #: Reference -> its RMS about its mean over the scored window [µm] (the size tracking
    #: must beat; see :func:`piezoid.checks.loop_verdict`).
    reference_rms: dict[str, float] = field(default_factory=dict)


def run_validation(
    plant: tuple[list[float], list[float]],
    ts: float,
    *,
    controllers: list[dict[str, Any]],
    hysteresis: Any = None,
    feedforward: Any = None,
    refs: dict[str, np.ndarray],
    stage: Any = None,
    noise_rms: float = 0.015,
    band_um: float = 0.05,
    seed: int = 0,
    channel: int = 0,
    feedback_ts: float | None = None,
    delay_s: float = 0.0,
) -> Validation:
    """Run every configuration on every reference (see the module docstring).

    ``feedback_ts`` [s] is the slower feedback period of the multirate comparison
    (default 5 Ts); ``delay_s`` is the plant's dead time [s], simulated in every loop.
    """
    configs: list[tuple[str, Any, dict[str, Any] | None]] = []
    if feedforward is not None:
        configs.append(("feedforward only", feedforward, None))
    for c in controllers:
        if c["method"] == "fhan":
            continue
        if c["method"] != "multirate":  # without a feedforward it is the PID, row for row
            configs.append((c["method"], None, c))
        if feedforward is not None and c["method"] in FF_COMPATIBLE:
            configs.append((f"{c['method']} + feedforward", feedforward, c))
    notes = []
    if any(c["method"] == "fhan" for c in controllers):
        notes.append(
            "fhan is a reference-shaping filter, not a feedback law: not simulated as a loop"
        )
    if stage is not None:
        notes.append(
            f"loops closed on the virtual stage {stage.name} (its own hysteresis, creep, dynamics)"
        )
    elif hysteresis is not None:
        notes.append(
            "loops closed on the forward hysteresis model followed by the plant's "
            "normalised dynamics"
        )
    else:
        notes.append("loops closed on the identified linear plant (no hysteresis model given)")
    notes.append(
        f"{', '.join(k for k in PERIODS if k in refs)} run {N_PERIODS} periods and are scored "
        "over the last two (rmse_first_two_periods: the first two); repetitive control's N is "
        "the reference's period; other references are scored after their first tenth"
    )
    notes.append(
        f"each reference is preceded by an approach from rest to its first value "
        f"({APPROACH_S:g} s raised-cosine move, {HOLD_S:g} s hold) run by the same "
        "configuration, as a bench run starts once the stage has settled at the scan's start; "
        "scores and plots begin where the reference does"
    )
    notes.append(
        "smc and backstepping + feedforward: the inverse-hysteresis model replaces the laws' "
        "own static model inverse (u = u_ff + u_fb); both subtract a disturbance observer's "
        "estimate of what the feedforward leaves (observer on the full identified plant)"
    )
    notes.append(
        "multirate + feedforward runs on "
        + ", ".join(MULTIRATE_REFS)
        + " (plant and feedforward at Ts/N); "
        + "; ".join(f"{k} only for {', '.join(v)}" for k, v in REF_CONFIGS.items())
    )
    runs: dict[str, dict[str, dict[str, Any]]] = {}
    traces: dict[str, dict[str, LoopResult]] = {}
    n_loops = sum(_runs_on(rname, name) for rname in refs for name, _, _ in configs)
    n_done = 0
    ref_rms: dict[str, float] = {}
    for rname, r in refs.items():
        runs[rname], traces[rname] = {}, {}
        period = round(PERIODS[rname] / ts) if rname in PERIODS else None
        rc_n = period
        if period is None or r.size < 4 * period:
            period = None
            rc_n = round(SLOW_PERIODS[rname] / ts) if rname in SLOW_PERIODS else None
        skip = score_start(rname, r.size, ts)
        if rname.startswith("step"):
            skip = step_start(r)  # the move, not the settling from rest onto r[0]
        # the reference's own size, which a loop must track better than: its RMS about its
        # mean over the scored window; a step is scored from its move, where the reference
        # already sits (nearly) at its final value, so its size is taken with its start
        ref_rms[rname] = float(np.std(r if rname.startswith("step") else r[skip:]))
        base = None
        if not rname.startswith("step"):
            # the uncompensated open loop: the reference scaled linearly onto the drive range,
            # scored over the same window as the configurations it is compared with
            base = _open_loop_width(plant, ts, r, hysteresis, stage, seed, channel, skip)
        for name, ff, ctl in configs:
            if rname in REF_CONFIGS and name not in REF_CONFIGS[rname]:
                continue
            if name == "multirate + feedforward" and rname not in MULTIRATE_REFS:
                continue
            r_run, n_pre = with_approach(r, ts)
            res = simulate_loop(
                r_run,
                ts,
                plant,
                hysteresis=hysteresis,
                feedforward=ff,
                controller=ctl,
                noise_rms=noise_rms,
                seed=seed,
                stage=stage,
                channel=channel,
                period_samples=rc_n,
                delay_s=delay_s,
            )
            res = after_approach(res, n_pre)
            traces[rname][name] = res
            n_done += 1
            progress.advance("validation: closed loops", n_done, n_loops)
            m: dict[str, Any] = {"bounded": res.bounded}
            if res.bounded:
                m.update(tracking_metrics(r[skip:], res.y[skip:], res.u[skip:]))
                if period is not None:
                    e2 = r[: 2 * period] - res.y[: 2 * period]
                    m["rmse_first_two_periods"] = float(np.sqrt(np.mean(e2**2)))
                if rname.startswith("step"):
                    m.update(step_metrics(res.t, r, res.y, band_um))
                else:
                    half = 0.5 * float(np.ptp(r[skip:]))
                    if half > 0:
                        m["e_ma_pct_amplitude"] = 100.0 * m["e_ma"] / half
                    w = loop_width(r[skip:], res.y[skip:])
                    m["loop_width_pct"] = 100.0 * w / max(float(np.ptp(res.y[skip:])), 1e-300)
                    if base:
                        m["loop_width_reduction_pct"] = 100.0 * (1.0 - m["loop_width_pct"] / base)
            runs[rname][name] = m
    mr = None
    mctl = next((c for c in controllers if c["method"] == "multirate"), None)
    if mctl is not None and feedforward is not None and "triangle_5hz" in refs:
        mr = _multirate_comparison(
            plant,
            ts,
            mctl,
            hysteresis,
            feedforward,
            refs["triangle_5hz"],
            stage,
            noise_rms,
            seed,
            channel,
            feedback_ts,
            delay_s,
        )
    smc_doc = next((c for c in controllers if c["method"] == "smc"), None)
    diag = None
    if smc_doc is not None and feedforward is not None:
        dc = float(plant[0][-1]) / float(plant[1][-1])
        diag = smc_inverse_diagnosis(traces, ts, dc, smc_doc)
    return Validation(runs, traces, [c[0] for c in configs], notes, mr, diag, ref_rms)


#: Sine frequencies [Hz] of the sliding-mode table (the PI + ISMC paper's Table 1).
SMC_TABLE_FREQS = (1, 5, 10, 15)
#: Shortest window [s] over which a disturbance is smoothed before its curvature is taken
#: (the window is a twentieth of the sine's period, but not shorter: sensor noise in the
#: drive would dominate).
CURVATURE_WINDOW_S = 0.01


def score_start(rname: str, n_samples: int, ts: float) -> int:
    """First scored sample of a reference (as :func:`run_validation` scores it)."""
    period = round(PERIODS[rname] / ts) if rname in PERIODS else None
    if period is not None and n_samples >= 4 * period:
        return n_samples - 2 * period
    return max(1, n_samples // 10) if not rname.startswith("step") else 0


def disturbance_curvature(d: np.ndarray, ts: float, window_s: float = CURVATURE_WINDOW_S) -> float:
    """RMS second derivative [V/s²] of a drive-referred disturbance d [V] sampled at ts [s].

    d is smoothed by a cubic Savitzky-Golay fit over window_s [s] (sensor noise in the
    drive would otherwise dominate); nan if d is shorter than that window.
    """
    from scipy.signal import savgol_filter

    n = max(5, round(window_s / ts) | 1)
    d = np.asarray(d, dtype=float)
    if d.size < n or not np.all(np.isfinite(d)):
        return float("nan")
    return float(np.sqrt(np.mean(savgol_filter(d, n, 3, deriv=2, delta=ts) ** 2)))


def smc_inverse_diagnosis(
    traces: dict[str, dict[str, LoopResult]], ts: float, dc: float, smc_doc: dict[str, Any]
) -> dict[str, Any]:
    """What the SMC law's disturbance observer has to remove, with and without the inverse.

    Without the inverse the observer sees the hysteresis (and creep) against the linear
    model, referred to the drive: ``r / K - u`` [V] (K the plant's DC gain [µm/V]); with it,
    the inverse's own error ``u_ff - u``. An observer of bandwidth omega_o leaves an error
    that grows with how fast the disturbance bends, so the figure per sine is the RMS
    second derivative of each over the scored window (:func:`disturbance_curvature`,
    smoothed over a twentieth of the period, at least :data:`CURVATURE_WINDOW_S`) and
    their ratio (with / without). Also the observer's bandwidth [Hz].
    """
    out: dict[str, Any] = {
        "omega_o_hz": float(smc_doc["gains"].get("omega_o", 0.0) or 0.0) / (2 * np.pi),
        "sines": {},
    }
    for f in SMC_TABLE_FREQS:
        rname = f"sine_{f}hz"
        tr = traces.get(rname, {})
        a, b = tr.get("smc"), tr.get("smc + feedforward")
        if a is None or b is None or not (a.bounded and b.bounded):
            continue
        k0 = score_start(rname, a.r.size, ts)
        w = max(CURVATURE_WINDOW_S, 0.05 / f)
        c0 = disturbance_curvature(a.r[k0:] / dc - a.u[k0:], ts, w)
        c1 = disturbance_curvature(b.u_ff[k0:] - b.u[k0:], ts, w)
        ratio = c1 / c0 if np.isfinite(c0) and c0 > 0 else float("nan")
        out["sines"][rname] = {"without": c0, "with": c1, "ratio": ratio}
    return out


def _multirate_comparison(
    plant,
    ts,
    mctl,
    hysteresis,
    feedforward,
    r,
    stage,
    noise_rms,
    seed,
    channel,
    feedback_ts,
    delay_s=0.0,
) -> dict[str, Any]:
    """PID + feedforward at a slower feedback period, single-rate against multirate.

    Single rate: feedback and feedforward both sampled at T_fb. Multirate: the feedback at
    T_fb, the feedforward at T_fb / N with N = T_fb / Ts (the plant always at Ts), the
    benefit Zareinejad et al. 2009 show in their Fig. 5. Scored over the last two periods of
    the triangle.
    """
    t_fb = feedback_ts if feedback_ts else 5 * ts
    n = max(round(t_fb / ts), 1)
    t_fb = n * ts
    r_slow = r[::n]
    skip = r_slow.size - 2 * max(round(PERIODS["triangle_5hz"] / t_fb), 1)
    rows = {}
    for name, ctl in (
        ("pid + feedforward (single rate)", {**mctl, "method": "pid"}),
        ("multirate + feedforward", {**mctl, "gains": {**mctl["gains"], "N": n}}),
    ):
        res = simulate_loop(
            r_slow,
            t_fb,
            plant,
            hysteresis=hysteresis,
            feedforward=feedforward,
            controller=ctl,
            noise_rms=noise_rms,
            seed=seed,
            stage=stage,
            channel=channel,
            delay_s=delay_s,
        )
        m: dict[str, Any] = {"bounded": res.bounded}
        if res.bounded:
            m.update(tracking_metrics(r_slow[skip:], res.y[skip:], res.u[skip:]))
        rows[name] = m
    return {"feedback_ts": t_fb, "N": n, "reference": "triangle_5hz", "runs": rows}


@dataclass(frozen=True)
class _StaticInverse:
    """The uncompensated drive: the reference divided by the plant's DC gain [V/µm]."""

    gain: float

    def predict(self, x: np.ndarray, dt: float | None = None) -> np.ndarray:
        return np.asarray(x) / self.gain


def _open_loop_width(plant, ts, r, hysteresis, stage, seed, channel, skip) -> float | None:
    """Loop width [% of the output span] of the uncompensated open loop from sample ``skip``."""
    dc = float(plant[0][-1]) / float(plant[1][-1])
    if not np.isfinite(dc) or dc <= 0:
        return None
    r_run, n_pre = with_approach(r, ts)
    res = simulate_loop(
        r_run,
        ts,
        plant,
        hysteresis=hysteresis,
        feedforward=_StaticInverse(dc),
        stage=stage,
        seed=seed,
        channel=channel,
    )
    res = after_approach(res, n_pre)
    if not res.bounded:
        return None
    u = res.u[skip:]
    return 100.0 * loop_width(u, res.y[skip:]) / max(float(np.ptp(res.y[skip:])), 1e-300)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float) and not np.isfinite(v):
        return "n/a"
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def headline(val: Validation, reference: str = "triangle_5hz") -> tuple[str, dict[str, Any]]:
    """The best configuration (lowest RMSE) on the headline reference."""
    runs = val.runs.get(reference) or next(iter(val.runs.values()))
    ok = {k: v for k, v in runs.items() if v.get("bounded")}
    if not ok:
        return "", {}
    best = min(ok, key=lambda k: ok[k]["rmse"])
    return best, ok[best]


#: Acceptance criterion -> the headline metric it bounds, single-axis reports [µm].
SINGLE_AXIS_METRICS = {"max_rmse": "rmse", "max_error": "e_ma", "max_mean_error": "IAE"}
#: The same criteria on a pose report: the piston (dz) errors of the best configuration [µm].
POSE_METRICS = {
    "max_rmse": "dz_rmse_um",
    "max_error": "dz_max_um",
    "max_mean_error": "dz_mean_abs_um",
}


def acceptance(
    criteria: dict[str, float],
    values: dict[str, Any],
    metric_of: dict[str, str],
    subject: str,
) -> tuple[list[str], bool]:
    """Check acceptance limits; one line per criterion and whether all of them hold.

    Shared by the single-axis and the pose reports, so both accept the same criteria.

    Parameters
    ----------
    criteria : dict
        ``max_rmse``, ``max_error``, ``max_mean_error`` -> limit [µm].
    values : dict
        The headline metrics [µm].
    metric_of : dict
        Criterion -> metric key in ``values`` (:data:`SINGLE_AXIS_METRICS`,
        :data:`POSE_METRICS`).
    subject : str
        What was measured, for the message (configuration and reference).
    """
    from piezoid.errors import ParameterError

    checks: list[str] = []
    passed = True
    for key, limit in criteria.items():
        if key not in metric_of:
            raise ParameterError(
                f"unknown acceptance criterion {key!r}; criteria are {', '.join(metric_of)}"
            )
        metric = metric_of[key]
        value = values.get(metric)
        ok = value is not None and value <= limit
        passed &= ok
        checks.append(
            f"{metric} of {subject} = {_fmt(value)} um <= {limit:g} um: {'pass' if ok else 'FAIL'}"
        )
    if not checks:
        checks.append("no acceptance criteria given")
    return checks, bool(passed)


#: Zhu et al. 2024 (Zhu et al., Actuators 2024) Table 6, PEA1 on the 5 Hz triangle, RMSE [µm].
ZHU2024_TABLE6 = {"feedforward only": 0.88, "pavpf": 0.57, "pavpf + feedforward": 0.16}


def _smc_inverse_note(
    runs: dict[str, dict[str, dict[str, Any]]],
    freqs: list[int],
    smc_inverse: dict[str, Any] | None,
) -> str:
    """The sliding-mode table's explanation, its numbers taken from the runs ("" if none)."""
    sines = (smc_inverse or {}).get("sines", {})

    def emax(f: int, name: str) -> float | None:
        m = runs[f"sine_{f}hz"].get(name, {})
        return m.get("e_ma_pct_amplitude") if m.get("bounded") else None

    worse = [
        f
        for f in freqs
        if f"sine_{f}hz" in sines
        and None not in (emax(f, "smc"), emax(f, "smc + feedforward"))
        and emax(f, "smc + feedforward") > emax(f, "smc")
    ]
    if not worse:
        return ""
    ratios = ", ".join(
        f"{sines[f'sine_{f}hz']['ratio']:.2g} at {f} Hz" for f in freqs if f"sine_{f}hz" in sines
    )
    return (
        f"The inverse makes the sliding-mode loop's max error larger at "
        f"{', '.join(f'{f} Hz' for f in worse)} on this stage, the opposite of the paper's "
        "ordering. Measured reason: the law's disturbance observer (bandwidth "
        f"{smc_inverse['omega_o_hz']:.3g} Hz) already removes the hysteresis as an input "
        "disturbance; with the inverse it has to remove the inverse's own error instead, which "
        "bends faster (a play-operator inverse, as the PI-type models have, is piecewise "
        "linear: each "
        "operator that starts to move after a reversal kinks the drive, while the stage's own "
        "inverse is smooth), and the error the observer leaves grows with that bending. The "
        "RMS second derivative of the drive-referred disturbance, with / without the inverse, "
        f"is {ratios}; where it is about 1 or below the inverse helps. The feedforward-only "
        "row is the inverse's own open-loop error on each sine."
    )


def paper_tables(
    runs: dict[str, dict[str, dict[str, Any]]], smc_inverse: dict[str, Any] | None = None
) -> list[dict[str, Any]]:
    """The papers' own tables, computed on this stage.

    * Integral sliding mode with and without the inverse model: max error as % of the
      amplitude at 1, 5, 10, 15 Hz (the inverse-PI + ISMC paper, Table 1), with the RMSE
      beside it, the inverse's own open-loop figures, and (given ``smc_inverse``, from
      :func:`smc_inverse_diagnosis`) the curvature of the disturbance the SMC law's observer
      has to remove with / without the inverse, and a note saying what it shows.
    * Del Rio et al., Micromachines 2025, Table 6: IAE, RMSE, RRMSE, IAU of PID and
      backstepping on the 1 and 5 Hz triangles and sines.
    * Zhu et al., Actuators 2024, Table 6: RMSE of feedforward, PAVPF and both on the
      5 Hz triangle, beside the paper's values (their bench, not this stage).
    """
    out = []
    freqs = [f for f in SMC_TABLE_FREQS if f"sine_{f}hz" in runs]
    rows = []
    for name in ("feedforward only", "smc", "smc + feedforward"):
        if not any(name in runs[f"sine_{f}hz"] for f in freqs):
            continue
        row: list[Any] = [name]
        for f in freqs:
            m = runs[f"sine_{f}hz"].get(name, {})
            ok = m.get("bounded")
            row += [m.get("e_ma_pct_amplitude") if ok else None, m.get("rmse") if ok else None]
        rows.append(row)
    sines = (smc_inverse or {}).get("sines", {})
    if sines:
        row = ["observer's disturbance curvature, with / without the inverse"]
        for f in freqs:
            row += [sines.get(f"sine_{f}hz", {}).get("ratio"), None]
        rows.append(row)
    if freqs:
        table = {
            "title": "integral sliding mode, max error [% of amplitude] and RMSE [um] (as the "
            "inverse-PI + ISMC paper's Table 1)",
            "headers": [
                "configuration",
                *[h for f in freqs for h in (f"{f} Hz max [%]", f"{f} Hz RMSE [um]")],
            ],
            "rows": rows,
        }
        note = _smc_inverse_note(runs, freqs, smc_inverse)
        if note:
            table["note"] = note
        out.append(table)
    refs = [r for r in ("triangle_1hz", "triangle_5hz", "sine_1hz", "sine_5hz") if r in runs]
    rows = []
    for ref in refs:
        for name in ("pid", "pid + feedforward", "backstepping", "backstepping + feedforward"):
            m = runs[ref].get(name)
            if m is None:
                continue
            ok = m.get("bounded")
            rows.append(
                [ref, name, *[m.get(k) if ok else None for k in ("IAE", "rmse", "RRMSE", "IAU")]]
            )
    if rows:
        out.append(
            {
                "title": "PID and backstepping (as del Rio et al., Micromachines 2025, Table 6)",
                "headers": ["reference", "configuration", "IAE", "RMSE [um]", "RRMSE", "IAU"],
                "rows": rows,
            }
        )
    tri = runs.get("triangle_5hz", {})
    rows = [
        [name, tri[name].get("rmse") if tri[name].get("bounded") else None, paper]
        for name, paper in ZHU2024_TABLE6.items()
        if name in tri
    ]
    if rows:
        out.append(
            {
                "title": "feedforward, PAVPF and both on the 5 Hz triangle (as Zhu et al., "
                "Actuators 2024, Table 6)",
                "headers": ["configuration", "RMSE [um] here", "RMSE [um] paper (PEA1)"],
                "rows": rows,
            }
        )
    return out


def report_document(
    val: Validation,
    *,
    plant_doc: dict[str, Any],
    controllers: list[dict[str, Any]],
    hysteresis_docs: list[dict[str, Any]],
    criteria: dict[str, float],
    inputs: dict[str, str],
) -> dict[str, Any]:
    """The ``report`` artifact body: summary (with pass/fail) and four sections."""
    best, hm = headline(val)
    checks, passed = acceptance(criteria, hm, SINGLE_AXIS_METRICS, f"'{best}' on triangle_5hz")
    loops = [m for runs in val.runs.values() for m in runs.values()]
    bounded = bool(loops) and all(m.get("bounded") for m in loops)
    feedback = sum(c["method"] != "fhan" for c in controllers)
    passed, checks = loop_verdict(
        passed, checks, val.runs, val.reference_rms, n_controllers=feedback
    )
    from piezoid.validate import report_tables as rt

    sentence, figures = rt.headline_sentence(
        val.runs.get("triangle_5hz") or next(iter(val.runs.values()), {}),
        "triangle_5hz",
        bool(passed),
        len(criteria),
    )
    items = {
        "plant": inputs.get("plant", ""),
        "hysteresis models": ", ".join(f"{d['model']} ({d['direction']})" for d in hysteresis_docs)
        or "none",
        "controllers": ", ".join(c["method"] for c in controllers) or "none",
        "best configuration (triangle 5 Hz)": best
        or ("none (no loop was bounded)" if loops else "none (no loop was run)"),
        "its RMSE [µm]": hm.get("rmse"),
        "its max error e_ma [µm]": hm.get("e_ma"),
        "its e_mr = e_ma / max ref [-]": hm.get("e_mr"),
        "RMSE margin over feedforward only [µm]": figures.get("margin_over_feedforward_um"),
        "runner-up": figures.get("runner_up"),
        "RMSE margin over the runner-up [µm]": figures.get("margin_over_runner_up_um"),
        "every loop bounded": bounded,
    }
    diag = plant_doc["diagnostics"]
    plant_rows = [
        [p["re"], p["im"], p["omega_n"], p["zeta"], p["freq_hz"]] for p in plant_doc["poles"]
    ]
    ctl_rows, gain_rows = [], []
    for c in controllers:
        full = Prediction.of(c).full
        gains = ", ".join(
            f"{k} {v:.4g}" for k, v in c["gains"].items() if isinstance(v, (int, float))
        )
        ctl_rows.append(
            [
                c["method"],
                full.get("bandwidth_hz"),
                full.get("gain_margin_db"),
                full.get("phase_margin_deg"),
                c.get("stable_on_full_plant"),
            ]
        )
        gain_rows.append([c["method"], gains])
    subsets = {
        k: f"{k} runs only {', '.join(v)} (the configurations of the paper table it serves; "
        "the others are left out to save time)"
        for k, v in REF_CONFIGS.items()
    }
    for k in val.runs:
        if k.startswith("step"):
            subsets[k] = (
                f"{k} is scored from the instant the reference starts to move (the loop "
                "first settles from rest onto the reference's start value)"
                + ("; multirate + feedforward runs here" if k in MULTIRATE_REFS else "")
            )
    loop_tables = rt.loop_tables(val.runs, subsets)
    if val.multirate is not None:
        mr = val.multirate
        loop_tables.append(
            {
                "title": (
                    "multirate (Zareinejad et al. 2009): "
                    f"feedback at {1e3 * mr['feedback_ts']:.3g} ms, "
                    f"feedforward at {1e3 * mr['feedback_ts'] / mr['N']:.3g} ms (N = {mr['N']}), "
                    "triangle 5 Hz, last two periods"
                ),
                "headers": [
                    "configuration",
                    "bounded",
                    rt.METRIC_HEADERS["rmse"],
                    rt.METRIC_HEADERS["e_ma"],
                    rt.METRIC_HEADERS["IAE"],
                ],
                "rows": [
                    [k, m.get("bounded"), m.get("rmse"), m.get("e_ma"), m.get("IAE")]
                    for k, m in mr["runs"].items()
                ],
            }
        )
    loop_tables.extend(paper_tables(val.runs, val.smc_inverse))
    bw_rows = [[c["method"], Prediction.of(c).bandwidth_hz] for c in controllers]
    out = {
        "summary": {
            "items": items,
            "pass": bool(passed),
            "criteria": checks,
            "headline_reference": "triangle_5hz",
            "headline": sentence,
        },
        "sections": {
            "hysteresis": {
                "tables": rt.hysteresis_tables(hysteresis_docs),
                "images": ["hysteresis_loops.png"],
                "captions": {"hysteresis_loops.png": rt.CAPTIONS["hysteresis_loops.png"]},
            },
            "plant": {
                "tables": [
                    {
                        "title": "poles",
                        "headers": [
                            "re [rad/s]",
                            "im [rad/s]",
                            "omega_n [rad/s]",
                            "zeta [-]",
                            "f [Hz]",
                        ],
                        "rows": plant_rows,
                    },
                    {
                        "title": "fit",
                        "headers": [
                            "relative error [-]",
                            "magnitude RMS error [dB]",
                            "phase RMS error [deg]",
                            "DC gain [µm/V]",
                            "gain limit [V/µm]",
                        ],
                        "rows": [
                            [
                                diag["rel_error"],
                                diag["mag_db_rms"],
                                diag["phase_deg_rms"],
                                plant_doc.get("dc_gain"),
                                plant_doc.get("gain_limit"),
                            ]
                        ],
                    },
                    rt.plant_departure_table(plant_doc),
                ],
                "images": ["bode.png"],
                "captions": {"bode.png": rt.CAPTIONS["bode.png"]},
            },
            "controllers": {
                "tables": [
                    {
                        "title": "designs on the full plant (linear prediction)",
                        "headers": [
                            "method",
                            "bandwidth [Hz]",
                            "gain margin [dB]",
                            "phase margin [deg]",
                            "stable",
                        ],
                        "rows": ctl_rows,
                    },
                    {
                        "title": "gains (SI units of each law: V, µm, s)",
                        "headers": ["method", "gains"],
                        "rows": gain_rows,
                    },
                ],
                "images": ["pole_map.png"],
                "captions": {"pole_map.png": rt.CAPTIONS["pole_map.png"]},
            },
            "closed_loop": {
                "tables": [
                    *loop_tables,
                    {
                        "title": "-3 dB closed-loop bandwidth (linear, full plant)",
                        "headers": ["method", "bandwidth [Hz]"],
                        "rows": bw_rows,
                    },
                ],
                "notes": val.notes,
                "images": ["rmse_bars.png", "step_responses.png", "tracking.png"],
                "captions": {
                    k: rt.CAPTIONS[k]
                    for k in ("rmse_bars.png", "step_responses.png", "tracking.png")
                },
            },
        },
        "runs": val.runs,
        "multirate": val.multirate,
    }
    _add_interval_tables(out["sections"], plant_doc, controllers, hysteresis_docs)
    return out


def _interval_rows(unc: dict[str, Any], label: str) -> list[list[Any]]:
    rows = []
    for name, iv in unc.get("params", {}).items():
        lo, hi = iv["low"], iv["high"]
        if isinstance(lo, list):
            pairs = enumerate(zip(lo, hi, strict=True))
            rows += [[label, f"{name}[{i}]", a, b] for i, (a, b) in pairs]
        else:
            rows.append([label, name, lo, hi])
    return rows


def _add_interval_tables(
    sections: dict[str, Any],
    plant_doc: dict[str, Any],
    controllers: list[dict[str, Any]],
    hysteresis_docs: list[dict[str, Any]],
) -> None:
    """A bootstrap-interval table in each section whose artifacts carry ``uncertainty``."""
    for key, docs in (
        ("hysteresis", [(f"{d['model']} {d['direction']}", d) for d in hysteresis_docs]),
        ("plant", [("plant", plant_doc)]),
        ("controllers", [(c["method"], c) for c in controllers]),
    ):
        rows, levels = [], set()
        for label, d in docs:
            unc = d.get("uncertainty")
            if unc and unc.get("params"):
                rows += _interval_rows(unc, label)
                levels.add(f"{100 * unc['level']:.0f} % ({unc['method']}, n = {unc['n']})")
        if rows:
            sections[key]["tables"].append(
                {
                    "title": "bootstrap intervals " + "; ".join(sorted(levels)),
                    "headers": ["artifact", "parameter", "low", "high"],
                    "rows": rows,
                }
            )
