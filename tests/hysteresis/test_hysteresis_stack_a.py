"""Held-out accuracy on the stack-a sample data, pinned in tests/regression/.

Each model is fitted on the two-tone and on the multi-rate identification log and
validated on the 1-100 Hz sines and the minor-loop log. The fits are deterministic, so
the golden numbers move only when the code does; set PIEZOID_UPDATE_GOLDEN=1 to
rewrite them after an intended change.
"""

from __future__ import annotations

import json

import pytest
from conftest import DATASETS, REPO, update_golden

from piezoid.data import read_log
from piezoid.hysteresis.fitting import evaluate, fit_log

GOLDEN = REPO / "tests" / "regression" / "hysteresis_stack_a.json"
#: Relative tolerance on pinned RMSE / max error: the fits are deterministic, but BLAS
#: builds round differently and the (c3, c4) search can land a grid cell apart.
PIN_RTOL = 0.02
TRAIN = ("ident_two_tone", "ident_multirate")
HELD_OUT = (
    "sine_1hz",
    "sine_5hz",
    "sine_10hz",
    "sine_20hz",
    "sine_50hz",
    "sine_100hz",
    "minor_loops",
)


@pytest.fixture(scope="module")
def table():
    logs = {name: read_log(DATASETS / "stack-a" / f"{name}.csv") for name in TRAIN + HELD_OUT}
    out = {}
    for train in TRAIN:
        for model in ("pi", "mpi", "rdpi", "tdnn"):
            fit = fit_log(logs[train], model)
            row = {"train": {k: fit.train[k] for k in ("rmse", "max_error")}}
            for name in HELD_OUT:
                # every sample, as when the golden was made (default: the wipe-out start)
                m = evaluate(fit, logs[name], score_all=True)["metrics"]
                row[name] = {"rmse": m["rmse"], "max_error": m["max_error"]}
            out[f"{model}@{train}"] = row
    return out


@pytest.mark.slow
def test_pinned_against_golden(table):
    if update_golden():
        GOLDEN.write_text(json.dumps(table, indent=2, sort_keys=True) + "\n")
    golden = json.loads(GOLDEN.read_text())
    assert sorted(golden) == sorted(table)
    for key, row in golden.items():
        for data, metrics in row.items():
            for name, value in metrics.items():
                got = table[key][data][name]
                assert got == pytest.approx(value, rel=PIN_RTOL), f"{key} {data} {name}"


def test_rdpi_beats_pi_at_high_rates(table):
    # both fitted on the multi-rate log, which holds the rates they are asked about
    for sine in ("sine_50hz", "sine_100hz"):
        rd, pi = table["rdpi@ident_multirate"][sine], table["pi@ident_multirate"][sine]
        assert rd["rmse"] < 0.6 * pi["rmse"], sine


def test_mpi_beats_pi_on_asymmetric_loop(table):
    # the stage's loop is asymmetric (wider at high voltage); quasi-static data
    for data in ("train", "sine_1hz"):
        assert table["mpi@ident_two_tone"][data]["rmse"] < table["pi@ident_two_tone"][data]["rmse"]


def test_rate_warning_when_extrapolating():
    slow = read_log(DATASETS / "stack-a" / "ident_two_tone.csv")
    fast = read_log(DATASETS / "stack-a" / "sine_100hz.csv")
    fit = fit_log(slow, "rdpi")
    assert fit.params["c3"] * fit.info["max_input_rate"] < 0.5  # rate terms near zero
    assert "extrapolates in rate" in evaluate(fit, fast)["warning"]
    assert "warning" not in evaluate(fit, slow)


@pytest.mark.slow
def test_tdnn_memory_beyond_its_window():
    # a plain TDNN sees only its 25-sample (5 ms) delay line, so the nested minor loops'
    # branches, which depend on older reversals, look alike to it; play-operator
    # outputs as extra inputs carry that memory (fitted on the two-tone log)
    ident = read_log(DATASETS / "stack-a" / "ident_two_tone.csv")
    minor = read_log(DATASETS / "stack-a" / "minor_loops.csv")
    plain = fit_log(ident, "tdnn")
    memory = fit_log(ident, "tdnn", tdnn={"memory_operators": 6})
    e_plain = evaluate(plain, minor)["metrics"]["rmse"]
    e_memory = evaluate(memory, minor)["metrics"]["rmse"]
    assert e_memory < 0.75 * e_plain
