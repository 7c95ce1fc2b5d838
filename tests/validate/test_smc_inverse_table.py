"""The sliding-mode table (as the inverse-PI + ISMC paper's Table 1) and its explanation.

On the sample stage the inverse makes SMC's max error larger at 1-10 Hz: the law's
disturbance observer already removes the hysteresis, and the play-operator inverse's own
error bends faster than the hysteresis it replaces (its drive is piecewise linear). The
report says so, with the curvature of both disturbances measured on the runs.
"""

from __future__ import annotations

import numpy as np

from piezoid.validate.loop import LoopResult
from piezoid.validate.report import (
    disturbance_curvature,
    paper_tables,
    render_html,
    score_start,
    smc_inverse_diagnosis,
)

TS = 2e-4


def _kinked(x: np.ndarray, step: float) -> np.ndarray:
    """x put through a staircase of slopes (piecewise linear, kinks every ``step``)."""
    return np.floor(x / step) * step + 0.5 * np.mod(x, step)


def test_curvature_of_a_line_is_zero_and_kinks_raise_it():
    t = np.arange(5000) * TS
    line = 3.0 + 40.0 * t
    # a cubic Savitzky-Golay fit reproduces a line: zero second derivative to rounding
    assert disturbance_curvature(line, TS) < 1e-6
    smooth = 5.0 * np.sin(2 * np.pi * 5 * t)
    kinked = _kinked(smooth, 1.0)
    # same range, but the kinks (every 1 V) bend far faster than the sine does
    assert disturbance_curvature(kinked, TS) > 3 * disturbance_curvature(smooth, TS)
    assert np.isnan(disturbance_curvature(line[:10], TS))


def _trace(r, u, u_ff):
    return LoopResult(np.arange(r.size) * TS, r, r.copy(), u, u_ff, True)


def test_diagnosis_refers_both_disturbances_to_the_drive():
    k_dc = 0.4  # um/V
    t = np.arange(round(10 * 0.2 / TS)) * TS
    r = 6 + 10 * (1 - np.cos(2 * np.pi * 5 * t))
    d0 = 4 * np.sin(2 * np.pi * 5 * t)  # hysteresis against r / K: smooth
    d1 = _kinked(2 * np.sin(2 * np.pi * 5 * t), 0.5)  # the inverse's error: kinked
    u_ff = r / k_dc + 3.0
    traces = {
        "sine_5hz": {
            "smc": _trace(r, r / k_dc - d0, np.zeros_like(r)),
            "smc + feedforward": _trace(r, u_ff - d1, u_ff),
        }
    }
    doc = {"method": "smc", "gains": {"omega_o": 2 * np.pi * 60}}
    diag = smc_inverse_diagnosis(traces, TS, k_dc, doc)
    assert abs(diag["omega_o_hz"] - 60) < 1e-9
    k0 = score_start("sine_5hz", r.size, TS)
    assert k0 == r.size - 2000  # the last two periods, as the validation scores them
    s = diag["sines"]["sine_5hz"]
    w = 0.05 / 5
    # exact: the same numbers as the curvature of d0 and d1 over the scored window
    assert abs(s["without"] - disturbance_curvature(d0[k0:], TS, w)) <= 1e-9 * s["without"]
    assert abs(s["with"] - disturbance_curvature(d1[k0:], TS, w)) <= 1e-9 * s["with"]
    assert s["ratio"] > 1


def _runs(smc_max, ff_max):
    runs = {}
    for f in (1, 5, 10, 15):
        runs[f"sine_{f}hz"] = {
            "feedforward only": {"bounded": True, "e_ma_pct_amplitude": 12.0 + f, "rmse": 0.8},
            "smc": {"bounded": True, "e_ma_pct_amplitude": smc_max[f], "rmse": 0.01 * f},
            "smc + feedforward": {"bounded": True, "e_ma_pct_amplitude": ff_max[f], "rmse": 0.02},
        }
    return runs


DIAG = {
    "omega_o_hz": 62.2,
    "sines": {
        f"sine_{f}hz": {"without": 1.0, "with": v, "ratio": v}
        for f, v in ((1, 5.5), (5, 3.25), (10, 1.75), (15, 0.95))
    },
}


def test_table_shows_rmse_beside_max_and_explains_a_reversed_ordering():
    runs = _runs({1: 0.3, 5: 0.8, 10: 2.8, 15: 16.5}, {1: 0.66, 5: 3.0, 10: 5.0, 15: 6.1})
    table = paper_tables(runs, DIAG)[0]
    assert table["headers"][1:3] == ["1 Hz max [%]", "1 Hz RMSE [um]"]
    rows = {r[0]: r[1:] for r in table["rows"]}
    assert rows["smc + feedforward"][2:4] == [3.0, 0.02]  # 5 Hz: max %, RMSE
    assert rows["feedforward only"][0] == 13.0  # the inverse's own open-loop error
    curv = rows["observer's disturbance curvature, with / without the inverse"]
    assert curv[::2] == [5.5, 3.25, 1.75, 0.95]
    note = table["note"]
    # the frequencies where the inverse loses, and the measured ratios, from the inputs
    assert "larger at 1 Hz, 5 Hz, 10 Hz on this stage" in note
    assert "5.5 at 1 Hz, 3.2 at 5 Hz, 1.8 at 10 Hz, 0.95 at 15 Hz" in note
    assert "62.2 Hz" in note
    html = render_html(
        {
            "summary": {"items": {}, "pass": True, "criteria": []},
            "sections": {
                k: {"tables": [table] if k == "closed_loop" else []}
                for k in ("hysteresis", "plant", "controllers", "closed_loop")
            },
        },
        {},
    )
    assert "piecewise linear" in html and "class='note'" in html


def test_no_explanation_when_the_inverse_helps():
    runs = _runs({1: 0.6, 5: 3.0, 10: 5.0, 15: 16.5}, {1: 0.3, 5: 0.8, 10: 2.8, 15: 6.1})
    table = paper_tables(runs, DIAG)[0]
    assert "note" not in table
    # without a diagnosis (no SMC design) the table has no curvature row either
    assert len(paper_tables(runs)[0]["rows"]) == 3
