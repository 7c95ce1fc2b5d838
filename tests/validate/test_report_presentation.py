"""The report's presentation: split tables, units, headline margins, departures, step start."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.plant.departure import model_departures
from piezoid.validate.report import step_start
from piezoid.validate.report_html import MAX_COLUMNS, format_cell, render_html, split_columns
from piezoid.validate.report_tables import (
    METRIC_HEADERS,
    headline_sentence,
    hysteresis_tables,
    loop_tables,
)


def test_a_wide_table_splits_into_parts_that_repeat_the_key_column():
    headers = ["name", *[f"m{i}" for i in range(15)]]
    rows = [["a", *range(15)], ["b", *range(100, 115)]]
    parts = split_columns(headers, rows, key_columns=1)
    assert all(len(h) <= MAX_COLUMNS for h, _ in parts)
    assert all(h[0] == "name" and [r[0] for r in rs] == ["a", "b"] for h, rs in parts)
    # every column once, in order
    assert [c for h, _ in parts for c in h[1:]] == headers[1:]
    assert split_columns(headers[:4], rows) == [(headers[:4], rows)]


def test_cells_never_show_none_or_nan():
    assert format_cell(None) == "–" and format_cell(float("nan")) == "n/a"
    assert format_cell(0.123456) == "0.1235" and format_cell(True) == "yes"


RUNS = {
    "feedforward only": {"bounded": True, "rmse": 0.9},
    "pid + feedforward": {"bounded": True, "rmse": 0.15},
    "backstepping + feedforward": {"bounded": True, "rmse": 0.03},
    "smc": {"bounded": False},
}


def test_headline_names_the_best_its_margins_and_the_verdict():
    text, fig = headline_sentence(RUNS, "triangle_5hz", passed=True, n_criteria=1)
    assert fig["best"] == "backstepping + feedforward" and fig["runner_up"] == "pid + feedforward"
    # margins [µm] are differences of the runs' RMSE; exact up to float rounding
    assert fig["margin_over_feedforward_um"] == pytest.approx(0.87, rel=0, abs=1e-12)
    assert fig["margin_over_runner_up_um"] == pytest.approx(0.12, rel=0, abs=1e-12)
    assert "0.87 µm below feedforward only" in text and "meets every criterion" in text
    text, _ = headline_sentence(RUNS, "triangle_5hz", passed=False, n_criteria=2)
    assert "FAILS" in text
    text, fig = headline_sentence({"smc": {"bounded": False}}, "step", True, 0)
    assert fig == {} and "No loop stayed bounded" in text


def test_every_loop_table_header_has_a_unit_and_unbounded_rows_say_so():
    runs = {"step": {"pid": {"bounded": False}}, "sine_5hz": RUNS}
    tables = loop_tables(runs, {"sine_5hz": "only some"})
    for t in tables:
        for h in t["headers"][1:]:
            assert "[" in h and "]" in h, h
        assert len(t["headers"]) <= MAX_COLUMNS
    assert tables[0]["rows"][0][0] == "pid (UNBOUNDED)"
    assert tables[2]["note"] == "only some" and "note" not in tables[3]
    assert set(METRIC_HEADERS) >= {"rmse", "e_ma", "e_mr", "IAU"}


def test_forward_and_inverse_errors_are_in_separate_tables_with_their_units():
    def doc(direction, unit):
        m = {"rmse": 1.0, "max_error": 2.0, "rmse_pct": 3.0}
        return {
            "model": "rdpi",
            "direction": direction,
            "units": {"output": unit},
            "provenance": {"file": "ident.csv"},
            "metrics": {"train": m, "validation": [{"file": "sine.csv", "metrics": m}]},
        }

    fwd, inv = hysteresis_tables([doc("forward", "um"), doc("inverse", "V")])
    assert fwd["headers"][2] == "RMSE [µm]" and inv["headers"][2] == "RMSE [V]"
    assert [r[1] for r in fwd["rows"]] == ["train", "held out"]


def test_departures_name_the_band_where_the_phase_is_off():
    # a first-order lag measured with an extra 30 deg of lag above 300 Hz
    f = np.geomspace(10, 1000, 60)
    s = 2j * np.pi * f
    h = 1.0 / (s / (2 * np.pi * 200) + 1)
    h = np.where(f > 300, h * np.exp(-1j * np.radians(30)), h)
    deps = model_departures(f, h, [1.0], [1 / (2 * np.pi * 200), 1.0])
    assert len(deps) == 1
    d = deps[0]
    assert d.f_low_hz == pytest.approx(f[f > 300][0], rel=1e-12)
    assert d.f_high_hz == pytest.approx(1000, rel=1e-12)
    # model leads the measurement by the 30 deg added; magnitudes agree (float rounding)
    assert d.phase_deg == pytest.approx(30, abs=1e-9) and abs(d.mag_db) < 1e-9
    assert (
        model_departures(f, 1.0 / (s / (2 * np.pi * 200) + 1), [1.0], [1 / (2 * np.pi * 200), 1.0])
        == []
    )


def test_step_metrics_start_where_the_reference_moves():
    r = np.r_[np.full(100, 10.0), np.linspace(10, 30, 51)[1:], np.full(50, 30.0)]
    assert step_start(r) == 99  # the last sample at the start value: the move's origin
    assert step_start(np.full(5, 1.0)) == 0


def test_figures_have_captions_and_the_page_has_a_print_stylesheet():
    doc = {
        "summary": {"items": {}, "pass": True, "criteria": [], "headline": "Best on x: y."},
        "sections": {
            k: {"tables": [], "images": []} for k in ("plant", "controllers", "closed_loop")
        },
    }
    doc["sections"]["hysteresis"] = {
        "tables": [],
        "images": ["a.png"],
        "captions": {"a.png": "What a shows."},
    }
    text = render_html(doc, {"a.png": b"png"})
    assert "<figcaption><b>Hysteresis, figure 1.</b> What a shows.</figcaption>" in text
    assert "@media print" in text and "<script" not in text
    assert "<p class='headline'>Best on x: y.</p>" in text


def test_an_analytic_inverse_without_train_metrics_shows_dashes():
    doc = {
        "model": "pi",
        "direction": "inverse",
        "provenance": {},
        "metrics": {"train": {}, "validation": []},
    }
    (table,) = hysteresis_tables([doc])
    assert table["rows"] == [["", "train (not evaluated)", None, None, None]]
    assert table["headers"][2] == "RMSE [V]"
