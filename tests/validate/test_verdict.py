"""Verdicts that mean something: no controller, no loop, or no tracking is a failure."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from piezoid.checks import NO_CONTROLLER_LINE, NO_LOOP_LINE, loop_verdict
from piezoid.cli.main import cli

GOOD = {"bounded": True, "rmse": 0.1}


def test_tracking_runs_pass():
    runs = {"sine": {"pid": GOOD}, "step": {"pid": {"bounded": True, "rmse": 0.5}}}
    assert loop_verdict(True, ["no acceptance criteria given"], runs, {"sine": 7.0, "step": 2.4},
                        n_controllers=1) == (True, ["no acceptance criteria given"])  # fmt: skip


def test_no_controller_fails_even_with_feedforward_runs():
    runs = {"sine": {"feedforward only": GOOD}}
    ok, lines = loop_verdict(True, ["no acceptance criteria given"], runs, n_controllers=0)
    assert not ok and lines == [NO_CONTROLLER_LINE]


def test_no_loop_fails():
    ok, lines = loop_verdict(True, ["rmse: pass"], {"sine": {}, "step": {}})
    assert not ok and lines == ["rmse: pass", NO_LOOP_LINE]


def test_best_configuration_worse_than_the_reference_size_fails():
    # kp = 1e300 or noise 1e9: the loop stays bounded but tracks no better than a constant
    runs = {"triangle_5hz": {"pid": {"bounded": True, "rmse": 14.8}, "ff": GOOD},
            "sine_1hz": {"pid": {"bounded": True, "rmse": 15.7}}}  # fmt: skip
    ok, lines = loop_verdict(True, [], runs, {"triangle_5hz": 6.0, "sine_1hz": 7.2})
    assert not ok
    # the triangle is tracked by its best configuration (ff); the sine is not
    assert lines == [
        "tracking error below the reference's RMS about its mean: FAIL (sine_1hz: best 'pid' "
        "RMSE 15.7 um >= 7.2 um; holding the reference's mean would track as well)"
    ]


def test_equal_to_the_reference_size_fails_and_nan_fails():
    for rmse in (7.2, float("nan")):
        ok, _ = loop_verdict(True, [], {"s": {"pid": {"bounded": True, "rmse": rmse}}}, {"s": 7.2})
        assert not ok


def test_many_failing_references_are_summarised():
    runs = {f"r{i}": {"pid": {"bounded": True, "rmse": 9.0}} for i in range(6)}
    _, lines = loop_verdict(True, [], runs, {k: 1.0 for k in runs})
    assert "; and 3 more references;" in lines[0] and lines[0].count("best 'pid'") == 3


def test_unbounded_still_fails_and_is_not_judged_for_tracking():
    runs = {"sine": {"pid": {"bounded": False}}}
    ok, lines = loop_verdict(True, [], runs, {"sine": 1.0}, n_controllers=1)
    assert not ok and lines == ["every loop bounded: FAIL (unbounded: pid)"]


class _Result:
    def __init__(self, passed: bool) -> None:
        self.outputs = {"report": "out/report.html"}
        self.timings = [("total", 1.0)]
        self.warnings = ["pid: no design"] if not passed else []
        self.summary = {"pass": passed, "criteria": [NO_CONTROLLER_LINE] if not passed else []}


@pytest.mark.parametrize("passed", [True, False])
def test_pipeline_exits_3_when_its_report_fails(tmp_path, monkeypatch, passed):
    import piezoid.pipeline as pipeline

    class _Dataset:
        channels = ()

    monkeypatch.setattr(pipeline, "read_dataset", lambda d: _Dataset())
    monkeypatch.setattr(pipeline, "pipeline_outputs", lambda out, ch, *controllers: {})
    monkeypatch.setattr(pipeline, "run_pipeline", lambda *a, **k: _Result(passed))
    (tmp_path / "data").mkdir()
    r = CliRunner().invoke(cli, ["pipeline", str(tmp_path / "data"), "-o", str(tmp_path / "o"),
                                 "--json"])  # fmt: skip
    if passed:
        assert r.exit_code == 0, r.output
        return
    assert r.exit_code == 3, r.output
    assert json.loads(r.stdout)["summary"]["pass"] is False  # the result is still printed
    assert r.stderr.splitlines()[-1] == (
        "piezoid: error: the report fails (out/report.html): " + NO_CONTROLLER_LINE
    )
