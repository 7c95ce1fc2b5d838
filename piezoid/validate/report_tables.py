"""The report's tables, headline and captions: what an engineer reads, with units.

Builds the presentation parts of :func:`piezoid.validate.report.report_document` from
computed results (no numerics beyond picking and differencing them): one unit per
column, the unit in every header, and each table narrow enough to read
(:mod:`piezoid.validate.report_html` splits what is still wider).
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "CAPTIONS",
    "METRIC_HEADERS",
    "headline_sentence",
    "hysteresis_tables",
    "loop_tables",
    "plant_departure_table",
    "ranking",
]

#: Metric key -> column header with its unit (errors e = reference - output [µm]).
METRIC_HEADERS = {
    "rmse": "RMSE [µm]",
    "e_ma": "max |e| e_ma [µm]",
    "e_mr": "e_mr = e_ma / max ref [-]",
    "IAE": "mean |e| IAE [µm]",
    "e_MA": "mean e e_MA [µm]",
    "e_MSD": "std e e_MSD [µm]",
    "RRMSE": "RRMSE [%]",
    "IAU": "mean |u| IAU [V]",
    "overshoot_pct": "overshoot [% of step]",
    "settling_time_s": "settling time [s]",
    "loop_width_pct": "loop width [% of span]",
    "loop_width_reduction_pct": "loop width reduction [%]",
    "rmse_first_two_periods": "RMSE first two periods [µm]",
}

#: The metrics read first (first table) and the rest (second table), per reference kind.
MAIN_STEP = ["rmse", "e_ma", "overshoot_pct", "settling_time_s", "IAU"]
MORE_STEP = ["e_mr", "IAE", "e_MA", "e_MSD", "RRMSE"]
MAIN_PERIODIC = ["rmse", "e_ma", "e_mr", "loop_width_pct", "loop_width_reduction_pct", "IAU"]
MORE_PERIODIC = ["IAE", "e_MA", "e_MSD", "RRMSE", "rmse_first_two_periods"]

#: Figure captions of the single-axis report: what each figure shows.
CAPTIONS = {
    "hysteresis_loops.png": "Left: the forward hysteresis model's loop, displacement [µm] "
    "against a 1 Hz full-range drive [V]. Then: displacement against reference [µm] on the "
    "5 Hz triangle, with the inverse model as feedforward (open loop) and with the first "
    "controller that adds it; a straight line is perfect compensation.",
    "bode.png": "Plant frequency response: measured points (grey) and the fitted transfer "
    "function (blue), magnitude [dB] and phase [deg] against frequency [Hz] (and the "
    "coherence, when the method measures one). The table above names the bands where the "
    "two part.",
    "pole_map.png": "Closed-loop poles of each design on the linear plant (crosses, one "
    "marker shape per method) and, for PAVPF and PVPF, the Butterworth patterns their poles "
    "were placed on (open symbols on the grey circle of radius omega_b), in rad/s.",
    "rmse_bars.png": "RMSE [µm, log scale] of every configuration on five references; "
    "lower is better. A missing bar is a loop that was not run on that reference.",
    "step_responses.png": "Tracking error [µm] against time [s] on the shaped step, one panel "
    "per controller, with and without the feedforward; grey is the feedforward alone.",
    "tracking.png": "Tracking error [µm] against time [s] on the 5 Hz triangle, one panel per "
    "controller, with and without the feedforward; grey is the feedforward alone.",
}


def ranking(runs: dict[str, dict[str, Any]]) -> list[tuple[str, float]]:
    """Bounded configurations of one reference by RMSE [µm], best first."""
    ok = [(k, float(m["rmse"])) for k, m in runs.items() if m.get("bounded") and "rmse" in m]
    return sorted(ok, key=lambda kv: kv[1])


def headline_sentence(
    runs: dict[str, dict[str, Any]], reference: str, passed: bool, n_criteria: int
) -> tuple[str, dict[str, Any]]:
    """The summary's first sentence and the figures in it (RMSE margins [µm]).

    Names the best configuration on ``reference``, by how much it beats the feedforward
    alone and the runner-up (µm and as a ratio), and whether it meets the criteria.
    """
    ranked = ranking(runs)
    if not ranked:
        return f"No loop stayed bounded on {reference}.", {}
    best, rmse = ranked[0]
    figures: dict[str, Any] = {"best": best, "rmse_um": rmse}
    text = f"Best on {reference}: {best}, RMSE {rmse:.4g} µm"
    ff = runs.get("feedforward only", {})
    if best != "feedforward only" and ff.get("bounded") and "rmse" in ff:
        d = float(ff["rmse"]) - rmse
        figures["margin_over_feedforward_um"] = d
        text += (
            f"; {d:.4g} µm below feedforward only ({float(ff['rmse']):.4g} µm, "
            f"{float(ff['rmse']) / rmse:.3g}× the error)"
        )
    if len(ranked) > 1:
        name, value = ranked[1]
        figures["runner_up"] = name
        figures["margin_over_runner_up_um"] = value - rmse
        text += (
            f"; {value - rmse:.2g} µm below the runner-up {name} ({value:.4g} µm, "
            f"{100 * (value - rmse) / value:.2g} % lower)"
        )
    if n_criteria:
        text += ". It meets every criterion." if passed else ". It FAILS the criteria below."
    else:
        text += ". No acceptance criteria were given (pass --max-rmse, --max-error)."
    return text, figures


def hysteresis_tables(hysteresis_docs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One table per model and direction, in that direction's output unit (µm or V)."""
    out = []
    for d in hysteresis_docs:
        unit = (d.get("units") or {}).get("output") or (
            "um" if d["direction"] == "forward" else "V"
        )
        unit = "µm" if unit == "um" else unit
        what = "voltage → displacement" if d["direction"] == "forward" else "displacement → voltage"
        # an analytic inverse made in Python (HysteresisFit.inverse()) was not evaluated on
        # data: its train metrics are empty, shown as "–" rather than failing the report
        tr = d["metrics"]["train"]
        rows = [
            [
                d.get("provenance", {}).get("file", ""),
                "train" if tr else "train (not evaluated)",
                tr.get("rmse"),
                tr.get("max_error"),
                tr.get("rmse_pct"),
            ]
        ]
        for v in d["metrics"]["validation"]:
            m = v["metrics"]
            rows.append([v["file"], "held out", m["rmse"], m["max_error"], m["rmse_pct"]])
        out.append(
            {
                "title": f"{d['model']} {d['direction']} model ({what}), errors in {unit}",
                "headers": [
                    "log",
                    "role",
                    f"RMSE [{unit}]",
                    f"max error [{unit}]",
                    "RMSE [% of span]",
                ],
                "rows": rows,
            }
        )
    return out


def plant_departure_table(plant_doc: dict[str, Any]) -> dict[str, Any]:
    """Bands where the fitted model departs from the measured FRF (see plant/departure.py)."""
    import numpy as np

    from piezoid.plant.departure import MAG_TOL_DB, PHASE_TOL_DEG, model_departures

    f = plant_doc["frf"]
    tf = plant_doc["tf"]
    deps = model_departures(
        np.asarray(f["freq_hz"], dtype=float),
        np.asarray(f["re"], dtype=float) + 1j * np.asarray(f["im"], dtype=float),
        tf["num"],
        tf["den"],
        float(tf.get("delay_s", 0.0) or 0.0),
    )
    rows = [
        [
            f"{d.f_low_hz:.4g}–{d.f_high_hz:.4g}" if d.n_points > 1 else f"{d.f_low_hz:.4g}",
            d.n_points,
            d.mag_db,
            d.phase_deg,
        ]
        for d in deps
    ]
    table: dict[str, Any] = {
        "title": f"where the model departs from the measurement (by more than {MAG_TOL_DB:g} dB "
        f"or {PHASE_TOL_DEG:g} deg)",
        "headers": [
            "band [Hz]",
            "points [-]",
            "worst magnitude error, model − measured [dB]",
            "worst phase error, model − measured [deg]",
        ],
        "rows": rows,
    }
    if deps:
        widest = max(deps, key=lambda d: d.n_points)
        table["note"] = (
            f"The largest departure spans {widest.f_low_hz:.4g}–{widest.f_high_hz:.4g} Hz "
            f"(magnitude {widest.mag_db:+.2g} dB, phase {widest.phase_deg:+.2g} deg): a "
            "controller whose crossover lies there is designed on a model that is wrong there; "
            "its margins on the measured response can differ from those predicted."
        )
    else:
        table["note"] = "The model is within both tolerances at every measured frequency."
    return table


def loop_tables(
    runs: dict[str, dict[str, dict[str, Any]]],
    subsets: dict[str, str],
) -> list[dict[str, Any]]:
    """Two tables per reference: the metrics read first, then the rest (units in headers).

    ``subsets`` gives, per reference that runs only some configurations, the reason.
    """
    out = []
    for rname, by in runs.items():
        step = rname.startswith("step")
        for cols, part in (
            (MAIN_STEP if step else MAIN_PERIODIC, "main metrics"),
            (MORE_STEP if step else MORE_PERIODIC, "more metrics"),
        ):
            rows = []
            for name, m in by.items():
                label = name if m.get("bounded") else f"{name} (UNBOUNDED)"
                rows.append([label, *[m.get(k) for k in cols]])
            t: dict[str, Any] = {
                "title": f"{rname}: {part}",
                "headers": ["configuration", *[METRIC_HEADERS[k] for k in cols]],
                "rows": rows,
            }
            if part == "main metrics" and rname in subsets:
                t["note"] = subsets[rname]
            out.append(t)
    return out
