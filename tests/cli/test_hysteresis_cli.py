"""fit-hysteresis, predict and compensate through the real command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATASETS

from piezoid.artifacts import load_artifact
from piezoid.cli.main import cli
from piezoid.data import read_log

STACK = DATASETS / "stack-a"


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture(scope="module")
def pi_model(tmp_path_factory):
    out = tmp_path_factory.mktemp("m") / "pi.json"
    r = run(
        "fit-hysteresis",
        STACK / "ident_two_tone.csv",
        "--model",
        "pi",
        "-o",
        out,
        "--validate",
        STACK / "sine_1hz.csv",
        "--validate",
        STACK / "minor_loops.csv",
    )
    assert r.exit_code == 0, r.output
    return out


def test_fit_writes_documented_artifact(pi_model):
    doc = load_artifact(pi_model, "hysteresis-model")
    assert doc["model"] == "pi" and doc["direction"] == "forward"
    assert [v["file"] for v in doc["metrics"]["validation"]] == ["sine_1hz.csv", "minor_loops.csv"]
    for key in ("rmse", "max_error", "rmse_pct", "max_error_pct", "r2"):
        assert key in doc["metrics"]["train"]
    assert doc["provenance"]["file"] == "ident_two_tone.csv"
    assert len(doc["params"]["weights"]) == 10


def test_fit_is_deterministic(tmp_path):
    paths = [tmp_path / "a.json", tmp_path / "b.json"]
    for p in paths:
        r = run("fit-hysteresis", STACK / "ident_two_tone.csv", "--model", "mpi", "-o", p)
        assert r.exit_code == 0, r.output
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_both_directions_json_and_plot(tmp_path):
    out = tmp_path / "rd.json"
    png = tmp_path / "loops.png"
    r = run(
        "fit-hysteresis",
        STACK / "ident_two_tone.csv",
        "--model",
        "rdpi",
        "--direction",
        "both",
        "-o",
        out,
        "--json",
        "--plot",
        png,
        "--validate",
        STACK / "sine_100hz.csv",
    )
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert [res["direction"] for res in doc["results"]] == ["forward", "inverse"]
    assert load_artifact(tmp_path / "rd.inverse.json")["direction"] == "inverse"
    assert png.read_bytes().startswith(b"\x89PNG")
    assert "extrapolates in rate" in r.stderr  # two-tone rates are far below 100 Hz


def test_train_range_and_errors(tmp_path):
    out = tmp_path / "m.json"
    r = run("fit-hysteresis", STACK / "ident_two_tone.csv", "--train-range", "50:60", "-o", out)
    assert r.exit_code == 1 and "empty time range 50.0:60.0 s" in r.output
    assert not out.exists()
    r = run(
        "fit-hysteresis", STACK / "ident_two_tone.csv", "--train-range", "0:1", "-o", out, "--json"
    )
    assert r.exit_code == 0 and json.loads(r.stdout)["results"][0]["metrics"]["train"]["n"] == 5000
    ramp = tmp_path / "ramp.csv"
    ramp.write_text("t,u,y\n" + "".join(f"{k / 1000},{k * 0.1},{k * 0.05}\n" for k in range(100)))
    r = run("fit-hysteresis", ramp, "-o", tmp_path / "r.json")
    assert r.exit_code == 1 and "never reverses" in r.output
    r = run("fit-hysteresis", DATASETS / "ttp" / "ident_two_tone.csv", "-o", tmp_path / "t.json")
    assert r.exit_code == 1 and "pick one with --channel" in r.output
    r = run(
        "fit-hysteresis",
        DATASETS / "ttp" / "ident_two_tone.csv",
        "--channel",
        "PEA2",
        "-o",
        tmp_path / "t.json",
    )
    assert r.exit_code == 0, r.output


def test_predict_columns_and_metrics(pi_model, tmp_path):
    out = tmp_path / "pred.csv"
    r = run("predict", pi_model, STACK / "sine_1hz.csv", "-o", out, "--json")
    assert r.exit_code == 0, r.output
    header = next(ln for ln in out.read_text().splitlines() if not ln.startswith("#"))
    assert header == "t_s,u_V,y_um,y_model_um"
    doc = load_artifact(pi_model)
    assert json.loads(r.stdout)["metrics"]["rmse"] == pytest.approx(
        doc["metrics"]["validation"][0]["metrics"]["rmse"], rel=1e-9, abs=0
    )
    inv = tmp_path / "inv.csv"
    r = run("predict", pi_model, STACK / "sine_1hz.csv", "--direction", "inverse", "-o", inv)
    assert r.exit_code == 0, r.output
    assert "t_s,y_um,u_V,u_model_V" in inv.read_text()


def test_compensate_reduces_the_loop(pi_model, tmp_path):
    ref = tmp_path / "ref.csv"
    t = np.arange(10000) / 5000
    r_um = 8 + 28 * (1 - np.cos(2 * np.pi * t))
    ref.write_text("t,ref\n" + "".join(f"{a:.6f},{b:.6f}\n" for a, b in zip(t, r_um, strict=True)))
    out = tmp_path / "drive.csv"
    r = run("compensate", pi_model, ref, "-o", out, "--stage", "stack-a", "--json")
    assert r.exit_code == 0, r.output
    ol = json.loads(r.stdout)["open_loop"]
    assert ol["loop_reduction_pct"] > 60  # 1 Hz, open loop, a model of another class
    drive = read_log(out, input_col="u_V", output_col="ref_um")
    assert 0 <= drive.u.min() and drive.u.max() <= 150


def test_compensate_refuses_forward_rdpi_and_warns_on_range(tmp_path):
    fwd = tmp_path / "rd.json"
    r = run("fit-hysteresis", STACK / "ident_two_tone.csv", "--model", "rdpi", "-o", fwd)
    assert r.exit_code == 0, r.output
    ref = tmp_path / "ref.csv"
    ref.write_text("t,ref\n" + "".join(f"{k / 1000},{k % 50}\n" for k in range(100)))
    r = run("compensate", fwd, ref, "-o", tmp_path / "d.csv")
    assert r.exit_code == 1 and "--direction inverse" in r.output
    big = tmp_path / "big.csv"
    big.write_text("t,ref\n" + "".join(f"{k / 1000},{(k % 50) * 4}\n" for k in range(100)))
    pi = tmp_path / "pi.json"
    assert run("fit-hysteresis", STACK / "ident_two_tone.csv", "-o", pi).exit_code == 0
    r = run("compensate", pi, big, "-o", tmp_path / "d.csv")
    assert r.exit_code == 0
    assert "outside the displacement range the model was fitted on" in r.stderr


def test_wrong_artifact_kind(tmp_path):
    bad = tmp_path / "p.json"
    bad.write_text(
        json.dumps(
            {"piezoid": "report", "schema": 1, "version": "0", "summary": {}, "sections": []}
        )
    )
    r = run("predict", bad, STACK / "sine_1hz.csv", "-o", tmp_path / "o.csv")
    assert r.exit_code == 1 and "is a report artifact, expected hysteresis-model" in r.output


def test_non_invertible_model_is_refused(pi_model, tmp_path):
    doc = json.loads(pi_model.read_text())
    doc["params"]["weights"][2] = -5.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    ref = tmp_path / "ref.csv"
    ref.write_text("t,ref\n" + "".join(f"{k / 1000},{k % 50}\n" for k in range(100)))
    out = tmp_path / "d.csv"
    r = run("compensate", bad, ref, "-o", out)
    assert r.exit_code == 1
    assert "weight w2 = -5 makes the loading curve non-increasing" in r.output
    assert not out.exists()


def test_compare_hysteresis_table_and_json(tmp_path):
    out = tmp_path / "cmp.json"
    args = [
        "compare-hysteresis",
        STACK / "ident_two_tone.csv",
        "--validate",
        STACK / "sine_1hz.csv",
        "--models",
        "pi,mpi,tdnn",
        "--epochs",
        "20",
        "-o",
        out,
    ]
    r = run(*args)
    assert r.exit_code == 0, r.output
    for m in ("pi", "mpi", "tdnn"):
        assert f"  {m} " in r.stdout
    doc = json.loads(out.read_text())
    assert [m["model"] for m in doc["models"]] == ["pi", "mpi", "tdnn"]
    assert all(
        m["fit_seconds"] > 0 and m["validation"][0]["file"] == "sine_1hz.csv" for m in doc["models"]
    )
    r = run("compare-hysteresis", STACK / "ident_two_tone.csv", "--models", "pi,bogus")
    assert r.exit_code == 2 and "unknown model 'bogus'" in r.output


def test_compensate_with_an_inverse_tdnn(tmp_path):
    model = tmp_path / "nn.json"
    r = run(
        "fit-hysteresis",
        STACK / "ident_two_tone.csv",
        "--model",
        "tdnn",
        "--direction",
        "inverse",
        "--epochs",
        "30",
        "-o",
        model,
    )
    assert r.exit_code == 0, r.output
    assert load_artifact(model)["fit"]["training"]["epochs"] >= 1
    ref = tmp_path / "ref.csv"
    t = np.arange(5000) / 5000
    ref.write_text(
        "t,ref\n" + "".join(f"{a:.6f},{8 + 25 * (1 - np.cos(2 * np.pi * a)):.6f}\n" for a in t)
    )
    r = run("compensate", model, ref, "-o", tmp_path / "d.csv", "--stage", "stack-a", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["open_loop"]["loop_reduction_pct"] > 30


def test_predict_score_all_of_a_tdnn_skips_and_marks_its_warm_up(tmp_path):
    # the delay line starts filled with the first input: the first D outputs are a warm-up
    # (a network trained on real histories answers anything there; on another stage's log
    # they reached ±2.8e5 um) and --score-all reported an RMSE of them
    model = tmp_path / "nn.json"
    r = run("fit-hysteresis", STACK / "ident_two_tone.csv", "--model", "tdnn", "--delays", "10",
            "--epochs", "15", "-o", model)  # fmt: skip
    assert r.exit_code == 0, r.output
    out = tmp_path / "p.csv"
    r = run("predict", model, STACK / "sine_5hz.csv", "-o", out, "--score-all", "--json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    log = read_log(STACK / "sine_5hz.csv")
    assert doc["scored_from_s"] == pytest.approx(10 * log.dt, rel=1e-9, abs=0)
    assert doc["metrics"]["n"] == log.n - 10
    assert "TDNN delay line filling" in " ".join(doc["scoring_notes"])
    second = out.read_text().splitlines()[1]
    assert second.startswith("# rows 1-10 ") and "not scored" in second
    # with the state carried from a history the delay line is real: every sample counts
    r = run("predict", model, STACK / "sine_5hz.csv", "--history", STACK / "sine_1hz.csv",
            "-o", tmp_path / "h.csv", "--json")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["scored_from_s"] == 0.0
