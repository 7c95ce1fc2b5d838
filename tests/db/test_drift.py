"""What changed between runs; robust fleet limits."""

from __future__ import annotations

import datetime as dt

import pytest

from piezoid.db.drift import MAD_SCALE, changes, figure_label, fleet_figures
from piezoid.db.figures import Figure
from piezoid.db.queries import RunSummary


def run(i: int, stage: str = "s", **figs: Figure) -> RunSummary:
    r = RunSummary(
        i, stage, "pipeline", "", dt.datetime(2026, 1, 1 + i), "header", "pass", None, "0"
    )
    r.figures = {f.name: f for f in figs.values()}
    return r


def test_outside_interval_is_named_with_its_level():
    old = Figure("plant.resonance_1_hz", 205.7, "Hz", 204.9, 206.4, 0.9)
    new = Figure("plant.resonance_1_hz", 198.2, "Hz", 197.5, 199.0, 0.9)
    (c,) = changes([run(0, a=old), run(1, a=new)])
    assert c.significant and c.reason == "interval"
    assert c.describe() == ("first resonance 205.7 → 198.2 Hz (-3.6 %), outside the 90 % interval")


def test_biased_intervals_that_overlap_are_no_change():
    # percentile intervals need not hold their estimate; overlapping ones are no change
    old = Figure("plant.dc_gain", 0.52, "um/V", 0.65, 0.71, 0.9)
    new = Figure("plant.dc_gain", 0.50, "um/V", 0.63, 0.67, 0.9)
    (c,) = changes([run(0, a=old), run(1, a=new)])
    assert not c.significant


def test_one_interval_judges_the_other_value():
    old = Figure("plant.resonance_1_hz", 205.7, "Hz")
    new = Figure("plant.resonance_1_hz", 198.2, "Hz", 197.5, 199.0, 0.9)
    (c,) = changes([run(0, a=old), run(1, a=new)])
    assert c.reason == "interval"
    assert c.describe().endswith("beyond its 90 % interval")


def test_inside_interval_is_not_a_change_even_beyond_threshold():
    old = Figure("plant.dc_gain", 1.0, "um/V", 0.5, 1.5, 0.9)
    new = Figure("plant.dc_gain", 1.2, "um/V", 0.6, 1.7, 0.9)
    (c,) = changes([run(0, a=old), run(1, a=new)], threshold_pct=10)
    assert not c.significant


def test_relative_change_without_interval():
    w0 = Figure("hysteresis.width_pct", 14.0, "%")
    w1 = Figure("hysteresis.width_pct", 16.52, "%")
    g0 = Figure("pavpf.gain_margin_db", 11.8, "dB")
    g1 = Figure("pavpf.gain_margin_db", 11.0, "dB")
    out = {c.name: c for c in changes([run(0, a=w0, b=g0), run(1, a=w1, b=g1)], 10.0)}
    assert out["hysteresis.width_pct"].significant
    assert out["hysteresis.width_pct"].describe() == "hysteresis width +18 % (14 → 16.52 %)"
    assert not out["pavpf.gain_margin_db"].significant  # -6.8 % < 10 %


def test_newest_against_previous_run_that_has_the_figure():
    a = Figure("plant.dc_gain", 1.0)
    b = Figure("plant.dc_gain", 2.0)
    other = Figure("x", 1.0)
    (c, *_rest) = changes([run(0, a=a), run(1, o=other), run(2, a=b)])
    assert (c.old, c.new) == (1.0, 2.0)


def test_against_the_first_run():
    runs = [run(i, a=Figure("plant.dc_gain", v)) for i, v in enumerate((1.0, 1.08, 1.16))]
    (prev,) = changes(runs)  # +7.4 %: below 10 %
    (first,) = changes(runs, against="first")  # +16 %
    assert not prev.significant
    assert first.significant and first.old == 1.0


@pytest.mark.parametrize(
    ("name", "label"),
    [
        ("plant.resonance_1_hz", "first resonance"),
        ("PEA2.plant.resonance_2_hz", "PEA2 second resonance"),
        ("hysteresis.width_pct", "hysteresis width"),
        ("pavpf.gain_margin_db", "pavpf.gain_margin_db"),
    ],
)
def test_labels(name, label):
    assert figure_label(name) == label


def test_fleet_limits_flag_the_outlier():
    values = [10.0, 10.2, 9.9, 10.1, 9.8, 10.0, 10.3, 7.0]
    runs = [run(i, f"u{i}", a=Figure("f", v, "Hz")) for i, v in enumerate(values)]
    (f,) = fleet_figures(runs, k=3.5)
    med = 10.0
    mad = 0.15  # |x - 10| sorted: 0, 0, 0.1, 0.1, 0.2, 0.2, 0.3, 3.0 -> median 0.15
    assert f.median == pytest.approx(med, rel=0, abs=1e-12)
    assert f.mad == pytest.approx(mad, rel=0, abs=1e-12)
    assert f.hi == pytest.approx(med + 3.5 * MAD_SCALE * mad, rel=0, abs=1e-12)
    assert f.outliers == (("u7", 7.0),)
    # a wider k keeps every unit inside
    assert fleet_figures(runs, k=20)[0].outliers == ()


def test_fleet_equal_values_and_too_few_units():
    runs = [run(i, f"u{i}", a=Figure("f", 1.0), b=Figure("g", float(i))) for i in range(3)]
    runs.append(run(3, "u3", a=Figure("f", 1.5)))
    figs = {f.name: f for f in fleet_figures(runs)}
    assert figs["f"].outliers == (("u3", 1.5),)  # MAD 0: any departure is outside
    assert figs["g"].n == 3
    assert "h" not in figs
