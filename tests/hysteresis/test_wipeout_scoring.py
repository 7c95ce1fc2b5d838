"""Held-out logs that start mid-loop: wipe-out scoring, --history, and rate warnings."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import shared_path

from piezoid.cli.main import cli
from piezoid.data import read_log, write_log
from piezoid.hysteresis.fitting import evaluate, fit_log
from piezoid.hysteresis.scoring import score_start, wipeout_start
from piezoid.metrics import fit_metrics


@pytest.fixture(scope="module")
def measured():
    log = read_log(shared_path("data", "real", "smarthys-piezo-150V-1Hz", "piezo_150V_1Hz.csv"))
    start = int(np.argmax(log.u != 0))  # the 1 Hz sine starts at t = 3.26 s
    return log, start


def test_wipeout_start():
    x = np.array([0.0, 1.0, 3.0, 2.0, -1.0, 0.5, 3.0, -1.0])
    assert wipeout_start(x) == 4  # max at 2, min at 4: both visited by sample 4
    k, notes = score_start("pi", "forward", x, {"thresholds": [0.0, 1.0, 2.5]}, min_scored=2)
    assert k == 4
    # half the range is 2: the 2.5 threshold is never fully driven, and the note says so
    assert "1 of the model's thresholds are larger" in notes[0]
    assert score_start("pi", "forward", x, {}, score_all=True) == (0, [])
    # a step: after both extremes the input holds still, nothing is wiped out
    step = np.concatenate([np.zeros(5), np.ones(30)])
    k, notes = score_start("pi", "forward", step, {})
    assert k == 0 and "scored from the start" in notes[0]
    k, notes = score_start("tdnn", "forward", x, {"delays": 3}, min_scored=2)
    assert k == 3 and "delay line" in notes[0]


@pytest.mark.parametrize("offset_s", [3.0, 3.6])
def test_mid_loop_log_scores_as_with_history(measured, offset_s):
    log, start = measured
    cut = start + round(offset_s / log.dt)
    train = log.between(log.t[start], log.t[cut])
    held = log.between(log.t[cut], None)  # starts mid-loop, state unknown to the model
    fit = fit_log(train, "pi")
    carried = fit.predictor.predict(log.u[start:], log.dt)[cut - start :]
    with_history = fit_metrics(log.y[cut:], carried)["rmse_pct"]
    entry = evaluate(fit, held)
    assert entry["scored_from_s"] > held.t[0]
    # the acceptance: within 5 % of the history-carried score
    assert entry["metrics"]["rmse_pct"] == pytest.approx(with_history, rel=0.05)
    # from the zero state over every sample the same model looks twice as bad or worse
    assert evaluate(fit, held, score_all=True)["metrics"]["rmse_pct"] > 2 * with_history


def _write(path, log, k0, k1):
    cols = {"t_s": log.t[k0:k1], "u_V": log.u[k0:k1], "y_um": log.y[k0:k1]}
    write_log(path, cols, dict.fromkeys(cols, "%.10g"))


def test_predict_history_and_scoring_cli(measured, tmp_path):
    log, start = measured
    cut = start + round(3.0 / log.dt)
    _write(tmp_path / "earlier.csv", log, start, cut)
    _write(tmp_path / "held.csv", log, cut, log.n)
    runner = CliRunner()
    r = runner.invoke(
        cli,
        [
            "fit-hysteresis",
            str(tmp_path / "earlier.csv"),
            "--model",
            "pi",
            "-o",
            str(tmp_path / "pi.json"),
            "--validate",
            str(tmp_path / "held.csv"),
        ],
    )
    assert r.exit_code == 0, r.output
    assert "held.csv: scored from t = " in r.stdout
    doc = json.loads((tmp_path / "pi.json").read_text())
    assert doc["metrics"]["validation"][0]["scored_from_s"] > log.t[cut]

    def predict(*extra):
        out = tmp_path / f"pred{len(extra)}.csv"
        args = ["predict", str(tmp_path / "pi.json"), str(tmp_path / "held.csv"), "-o", str(out)]
        r = runner.invoke(cli, [*args, "--overwrite", "--json", *extra])
        assert r.exit_code == 0, r.output
        return json.loads(r.stdout), read_log(out, output_col="y_model_um")

    carried, pred = predict("--history", str(tmp_path / "earlier.csv"))
    assert carried["scored_from_s"] == pytest.approx(log.t[cut], abs=1e-9)
    assert pred.n == log.n - cut  # LOG only, not the history
    wiped, _ = predict()
    zero, _ = predict("--score-all")
    assert wiped["metrics"]["rmse_pct"] == pytest.approx(carried["metrics"]["rmse_pct"], rel=0.05)
    assert zero["metrics"]["rmse_pct"] > 2 * carried["metrics"]["rmse_pct"]


def test_rate_warning_only_for_rate_dependent_models(measured):
    log, start = measured
    slow = log.between(log.t[start], log.t[start] + 3.0)
    # the same loop ten times faster: PI is rate-independent, so no warning
    fast = type(slow)(**{**slow.__dict__, "t": slow.t / 10, "dt": slow.dt / 10})
    fit = fit_log(slow, "pi")
    assert "warning" not in evaluate(fit, fast)


def test_creep_pi_inverse_not_compared_in_volts():
    # a PI with creep has no analytic inverse: its thresholds are in V, the inverse's
    # input in µm, so counting them against half the µm range would be a unit mix-up
    x = np.array([0.0, 1.0, 3.0, 2.0, -1.0, 0.5, 3.0, -1.0])  # µm, half range 2
    creep_pi = {
        "thresholds": [0.0, 15.0, 30.0],
        "creep": {"time_constants_s": [0.1], "weights": [0.2]},
    }
    k, notes = score_start("pi", "inverse", x, creep_pi, min_scored=2)
    assert k == 4 and "thresholds are larger" not in notes[0]
    # with the analytic inverse its own (µm) thresholds are counted
    plain = {**creep_pi, "inverse": {"thresholds": [0.0, 1.0, 2.5]}}
    _, notes = score_start("pi", "inverse", x, plain, min_scored=2)
    assert "1 of the model's thresholds are larger" in notes[0]


def test_creep_state_is_not_claimed_wiped_out():
    x = np.array([0.0, 1.0, 3.0, 2.0, -1.0, 0.5, 3.0, -1.0])
    creep = {"time_constants_s": [0.01, 3.3], "weights": [0.1, 0.0]}
    for model, params in (
        ("pi", {"thresholds": [0.0, 1.0], "creep": creep}),
        ("mpi", {"play": {"thresholds": [0.0, 1.0], "creep": creep}}),
    ):
        _, notes = score_start(model, "forward", x, params, min_scored=2)
        # the lag with zero weight does not count: the slowest acting one is 10 ms
        assert any("creep lags (slowest 0.01 s)" in n for n in notes), (model, notes)
    _, notes = score_start("pi", "forward", x, {"thresholds": [0.0, 1.0]}, min_scored=2)
    assert not any("creep" in n for n in notes)


def test_wipeout_start_not_at_a_drifting_extreme():
    # a 20 Hz sine that creeps up 1 % of its range over 1 s: its exact maximum is in the
    # last period, but the range is covered (to 2 %) within the first one
    t = np.arange(5000) / 5000.0
    x = 30.0 * np.sin(2 * np.pi * 20 * t) + 0.6 * t
    assert wipeout_start(x) < 250  # first period: 0.05 s
    k, notes = score_start("pi", "inverse", x, {"inverse": {"thresholds": [0.0, 29.5, 31.0]}})
    assert k == wipeout_start(x)
    # the note counts against half the range covered by k (< 30.3), not the whole log's
    assert "1 of the model's thresholds are larger" in notes[0]


def test_held_out_log_the_model_does_not_explain_is_warned(measured):
    log, start = measured
    slow = log.between(log.t[start], log.t[start] + 3.0)
    fit = fit_log(slow, "pi")
    # the same drive with the displacement sign flipped (a sensor wired the other way)
    flipped = type(slow)(**{**slow.__dict__, "y": -slow.y})
    entry = evaluate(fit, flipped)
    assert entry["metrics"]["r2"] < 0
    assert "held-out R²" in entry["warning"]
    assert "warning" not in evaluate(fit, slow)
