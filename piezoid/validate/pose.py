"""Multi-axis validation: three actuators driven from one tip-tilt-piston pose trajectory.

The pose (Δz, θx, θy) is turned into the three actuator references with Zhu et al. 2024's
kinematics; each actuator is validated on its own (its plant, hysteresis models and
controllers); the pose errors are the kinematic transform of the actuator errors,
``(e_z, e_θx, e_θy) = M (e_1, e_2, e_3)`` with M the small-angle matrix.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.checks import loop_verdict
from piezoid.design.prediction import Prediction
from piezoid.kinematics import H_MM, L_MM, pose_matrix, pose_to_strokes
from piezoid.validate.report import POSE_METRICS, Validation, acceptance, run_validation
from piezoid.validate.report_tables import headline_sentence

__all__ = ["default_pose", "pose_errors", "run_pose_validation"]


def default_pose(ts: float, dz_um: float = 25.0, duration_s: float = 0.8) -> np.ndarray:
    """A pose trajectory [µm, rad, rad]: Δz a 2 Hz sweep, θx and θy 5 Hz tilts of 0.1 mrad."""
    t = np.arange(round(duration_s / ts)) * ts
    dz = dz_um * (0.6 + 0.4 * (1 - np.cos(2 * np.pi * 2 * t)))
    tx = 1e-4 * np.sin(2 * np.pi * 5 * t)
    ty = 1e-4 * (1 - np.cos(2 * np.pi * 5 * t)) - 1e-4
    return np.column_stack([dz, tx, ty])


def pose_errors(e_strokes: np.ndarray, *, l_mm: float = L_MM, h_mm: float = H_MM) -> np.ndarray:
    """Pose errors (Δz [µm], θx [mrad], θy [mrad]) from actuator errors (n, 3) [µm]."""
    e = np.asarray(e_strokes, dtype=np.float64) @ pose_matrix(l_mm, h_mm).T
    e[:, 1:] *= 1e3
    return e


def run_pose_validation(
    channels: list[dict[str, Any]],
    pose: np.ndarray,
    ts: float,
    *,
    stage: Any = None,
    noise_rms: float = 0.015,
    seed: int = 0,
    l_mm: float = L_MM,
    h_mm: float = H_MM,
) -> tuple[list[Validation], dict[str, dict[str, float]], dict[str, np.ndarray]]:
    """Validate each actuator on its stroke of the pose; return the pose-error metrics.

    Parameters
    ----------
    channels : list of dict
        Per actuator (PEA1, PEA2, PEA3 order): ``plant`` (num, den), ``controllers``
        (artifacts), ``hysteresis`` and ``feedforward`` (models or None), and optionally
        ``delay_s``, the plant's dead time [s] (simulated in every loop).
    pose : ndarray, shape (n, 3)
        Δz [µm], θx [rad], θy [rad].

    Returns
    -------
    validations : list of Validation
        One per actuator, reference name ``pose``.
    pose_metrics : dict
        Configuration -> ``dz_rmse_um``, ``dz_max_um``, ``theta_x_rmse_mrad``, ... for the
        configurations every actuator ran.
    pose_error_traces : dict
        Configuration -> (n, 3) pose errors.
    """
    strokes = pose_to_strokes(pose, l_mm=l_mm, h_mm=h_mm)
    vals = []
    for i, ch in enumerate(channels):
        vals.append(
            run_validation(
                ch["plant"],
                ts,
                controllers=ch["controllers"],
                hysteresis=ch.get("hysteresis"),
                feedforward=ch.get("feedforward"),
                refs={"pose": strokes[:, i]},
                stage=stage,
                noise_rms=noise_rms,
                seed=seed + i,
                channel=i,
                delay_s=float(ch.get("delay_s", 0.0)),
            )
        )
    common = [c for c in vals[0].config_names if all(c in v.traces["pose"] for v in vals)]
    skip = max(1, pose.shape[0] // 10)
    metrics: dict[str, dict[str, float]] = {}
    traces: dict[str, np.ndarray] = {}
    for name in common:
        runs = [v.traces["pose"][name] for v in vals]
        if not all(r.bounded for r in runs):
            continue
        e = np.column_stack([r.r - r.y for r in runs])
        ep = pose_errors(e, l_mm=l_mm, h_mm=h_mm)
        traces[name] = ep
        m = {}
        for k, (label, unit) in enumerate((("dz", "um"), ("theta_x", "mrad"), ("theta_y", "mrad"))):
            x = ep[skip:, k]
            m[f"{label}_rmse_{unit}"] = float(np.sqrt(np.mean(x**2)))
            m[f"{label}_max_{unit}"] = float(np.max(np.abs(x)))
            m[f"{label}_mean_abs_{unit}"] = float(np.mean(np.abs(x)))
        metrics[name] = m
    return vals, metrics, traces


def pose_report_document(
    names: list[str],
    vals: list[Validation],
    pose_metrics: dict[str, dict[str, float]],
    *,
    plant_docs: list[dict[str, Any]],
    controllers: list[list[dict[str, Any]]],
    hysteresis_docs: list[list[dict[str, Any]]],
    criteria: dict[str, float],
) -> dict[str, Any]:
    """The ``report`` body for a multi-axis validation (per actuator and per pose coordinate)."""
    best = min(pose_metrics, key=lambda k: pose_metrics[k]["dz_rmse_um"]) if pose_metrics else ""
    bm = pose_metrics.get(best, {})
    checks, passed = acceptance(criteria, bm, POSE_METRICS, f"'{best}' on the pose trajectory")
    loops = [m for v in vals for runs in v.runs.values() for m in runs.values()]
    bounded = bool(loops) and all(m.get("bounded") for m in loops)
    # one verdict over every actuator's runs (one FAIL line per condition, not per actuator)
    runs = {
        f"{n} {ref}": cfgs for n, v in zip(names, vals, strict=True) for ref, cfgs in v.runs.items()
    }
    sizes = {
        f"{n} {ref}": rms
        for n, v in zip(names, vals, strict=True)
        for ref, rms in v.reference_rms.items()
    }
    passed, checks = loop_verdict(
        passed,
        checks,
        runs,
        sizes,
        n_controllers=sum(c["method"] != "fhan" for cs in controllers for c in cs),
    )
    items = {
        "actuators": ", ".join(names),
        "controllers": ", ".join(sorted({c["method"] for cs in controllers for c in cs})),
        "best configuration (pose, dz RMSE)": best
        or ("none (no loop was bounded)" if loops else "none (no loop was run)"),
        "its dz RMSE [um]": bm.get("dz_rmse_um"),
        "its theta_x RMSE [mrad]": bm.get("theta_x_rmse_mrad"),
        "its theta_y RMSE [mrad]": bm.get("theta_y_rmse_mrad"),
        "every loop bounded": bounded,
    }
    hyst_rows = {
        direction: [
            [
                ch,
                d["model"],
                d["metrics"]["train"].get("rmse"),
                d["metrics"]["train"].get("rmse_pct"),
            ]
            for ch, docs in zip(names, hysteresis_docs, strict=True)
            for d in docs
            if d["direction"] == direction
        ]
        for direction in ("forward", "inverse")
    }
    plant_rows = []
    for ch, d in zip(names, plant_docs, strict=True):
        r2 = d["reduced"]["second_order"]
        plant_rows.append(
            [ch, r2.get("freq_hz"), r2.get("xi_m"), d.get("dc_gain"), d["diagnostics"]["rel_error"]]
        )
    ctl_rows = []
    for ch, cs in zip(names, controllers, strict=True):
        for c in cs:
            ctl_rows.append(
                [ch, c["method"], Prediction.of(c).bandwidth_hz, c.get("stable_on_full_plant")]
            )
    configs = list(pose_metrics)
    act_rows = []
    for name in configs:
        row = [name]
        for v in vals:
            m = v.runs["pose"].get(name, {})
            row += [m.get("rmse"), m.get("e_ma")]
        act_rows.append(row)
    act_headers = ["configuration"] + [f"{ch} {k} [um]" for ch in names for k in ("RMSE", "max")]
    pose_cols = [
        "dz_rmse_um",
        "dz_max_um",
        "theta_x_rmse_mrad",
        "theta_x_max_mrad",
        "theta_y_rmse_mrad",
        "theta_y_max_mrad",
    ]
    pose_rows = [[name] + [pose_metrics[name][k] for k in pose_cols] for name in configs]
    # only bounded configurations have pose metrics; the piston RMSE ranks them
    sentence, _ = headline_sentence(
        {k: {"bounded": True, "rmse": m["dz_rmse_um"]} for k, m in pose_metrics.items()},
        "the pose trajectory (piston dz)",
        bool(passed),
        len(criteria),
    )
    return {
        "summary": {
            "items": items,
            "pass": bool(passed),
            "criteria": checks,
            "headline_reference": "pose",
            "headline": sentence,
        },
        "sections": {
            "hysteresis": {
                "tables": [
                    {
                        "title": f"{direction} models per actuator, training log ({unit})",
                        "headers": ["actuator", "model", f"RMSE [{unit}]", "RMSE [% of span]"],
                        "rows": hyst_rows[direction],
                    }
                    for direction, unit in (("forward", "µm"), ("inverse", "V"))
                    if hyst_rows[direction]
                ],
                "images": [],
            },
            "plant": {
                "tables": [
                    {
                        "title": "plants per actuator",
                        "headers": [
                            "actuator",
                            "resonance [Hz]",
                            "xi_m [-]",
                            "DC gain [µm/V]",
                            "relative fit error [-]",
                        ],
                        "rows": plant_rows,
                    }
                ],
                "images": [f"bode_{ch}.png" for ch in names],
                "captions": {
                    f"bode_{ch}.png": f"Actuator {ch}: measured frequency response (grey points) "
                    "and the fitted transfer function (blue), magnitude [dB] and phase [deg] "
                    "against frequency [Hz]."
                    for ch in names
                },
            },
            "controllers": {
                "tables": [
                    {
                        "title": "designs per actuator",
                        "headers": ["actuator", "method", "bandwidth [Hz]", "stable"],
                        "rows": ctl_rows,
                    }
                ],
                "images": [],
            },
            "closed_loop": {
                "tables": [
                    {
                        "title": "per actuator (pose trajectory)",
                        "headers": act_headers,
                        "rows": act_rows,
                    },
                    {
                        "title": "per pose coordinate (dz in um, angles in mrad)",
                        "headers": ["configuration", *pose_cols],
                        "rows": pose_rows,
                    },
                ],
                "notes": vals[0].notes if vals else [],
                "images": ["pose_tracking.png"],
                "captions": {
                    "pose_tracking.png": "Piston dz [µm] of the pose reference and of each "
                    "configuration against time [s] (top), and the dz tracking error [µm] "
                    "(bottom)."
                },
            },
        },
        "runs": {ch: v.runs for ch, v in zip(names, vals, strict=True)},
        "pose": pose_metrics,
    }


def pose_images(names, vals, pose, traces, plant_docs, ts) -> dict[str, bytes]:
    """Bode plot per actuator and the pose-error traces."""
    from piezoid.plant.frf import FRF
    from piezoid.validate.plots import figure_png, plot_bode, plot_traces

    images = {}
    for ch, d in zip(names, plant_docs, strict=True):
        f = d["frf"]
        coh = np.asarray(f["coherence"]) if "coherence" in f else None
        frf = FRF(
            np.asarray(f["freq_hz"]),
            np.asarray(f["re"]) + 1j * np.asarray(f["im"]),
            coh,
            f.get("method", ""),
        )
        images[f"bode_{ch}.png"] = figure_png(
            plot_bode(
                frf,
                d["tf"]["num"],
                d["tf"]["den"],
                title=ch,
                delay_s=float(d["tf"].get("delay_s", 0.0) or 0.0),
            )
        )
    t = np.arange(pose.shape[0]) * ts
    outs = {name: pose[:, 0] - ep[:, 0] for name, ep in traces.items()}
    images["pose_tracking.png"] = figure_png(
        plot_traces(t, pose[:, 0], outs, title="pose: dz [um]")
    )
    return images
