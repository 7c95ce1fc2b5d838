"""The typed view of a controller artifact's ``predicted`` section."""

from __future__ import annotations

import pytest

from piezoid.design.prediction import Prediction


def test_sections_and_figures_are_read_as_stored():
    doc = {
        "predicted": {
            "model": {"closed_loop_poles": [{"re": -100.0, "im": 250.0}, {"re": -3.5, "im": 0}]},
            "full": {"bandwidth_hz": 87.5, "phase_margin_deg": 52.0},
        }
    }
    p = Prediction.of(doc)
    assert p.bandwidth_hz == 87.5 and p.full["phase_margin_deg"] == 52.0
    assert p.closed_loop_poles == [complex(-100.0, 250.0), complex(-3.5, 0.0)]


@pytest.mark.parametrize(
    "doc",
    [{}, {"predicted": None}, {"predicted": {"model": None, "full": None}}, {"predicted": {}}],
)
def test_a_method_that_predicts_nothing_gives_empty_sections(doc):
    p = Prediction.of(doc)
    assert p.model == {} and p.full == {}
    assert p.bandwidth_hz is None and p.closed_loop_poles == []


def test_the_view_does_not_alias_the_artifact():
    doc = {"predicted": {"model": {}, "full": {"bandwidth_hz": 10.0}}}
    Prediction.of(doc).full["bandwidth_hz"] = 99.0
    assert doc["predicted"]["full"]["bandwidth_hz"] == 10.0
