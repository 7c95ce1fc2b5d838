"""Walking stage end to end through the command line: fit-plant, design-controller, validate."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner
from conftest import DATASETS

from piezoid.artifacts import load_artifact
from piezoid.cli.main import cli


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture(scope="module")
def walking(tmp_path_factory):
    d = tmp_path_factory.mktemp("w")
    plant = d / "plant.json"
    r = run(
        "fit-plant",
        DATASETS / "walking" / "stepped_sine.csv",
        "--nb", 1, "--na", 6, "--weights", "inv-mag2",
        "-o", plant,
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    rc = d / "rc.json"
    r = run(
        "design-controller", plant, "--method", "rc", "--period", 0.4,
        "--vmin", -10, "--vmax", 10, "--sensor-lowpass", 100, "-o", rc,
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    return plant, rc


def test_fitted_walking_plant_is_type1(walking):
    plant, _ = walking
    doc = load_artifact(plant, "plant-model")
    assert doc["integrator"] is True


def test_rc_design_on_walking_plant(walking):
    _, rc = walking
    doc = load_artifact(rc, "controller")
    assert doc["method"] == "rc" and doc["stable_on_full_plant"] is True
    assert doc["extra"]["plant_type"] == 1 and doc["extra"]["sensor_lowpass_hz"] == 100
    assert set(doc["discrete"]["blocks"]) == {"C", "H"}
    pid = doc["extra"]["pid_gains"]
    # kf = 1/Kv with Kv = 1810 um/s per V (Eq. 11); the fit from the log is within a few %
    assert pid["kf"] == pytest.approx(1 / 1809.6, rel=0.05)


def test_fhan_limits_from_options(walking, tmp_path):
    plant, _ = walking
    out = tmp_path / "fhan.json"
    r = run(
        "design-controller", plant, "--method", "fhan", "--vmin", -10, "--vmax", 10,
        "--max-accel", 4e6, "--max-velocity", 8000, "-o", out,
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    g = load_artifact(out, "controller")["gains"]
    assert g["a"] == 4e6 and g["v_max"] == 8000


def test_validate_on_walking_stage_with_paper_gains(walking, tmp_path):
    plant, rc = walking
    out = tmp_path / "rep.html"
    r = run(
        "validate", "--plant", plant, "--controller", rc, "--stage", "walking",
        "--ptp", 300, "--gains", "kp=0.046,ki=0.005,kf=4.95e-5,a=4e6", "--noise", 0.006,
        "-o", out, "--json",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)["summary"]
    assert summary["items"]["plant type"].startswith("1")
    assert summary["items"]["best configuration (sine)"] == "rc: feedback + velocity ff + RC"
    assert summary["items"]["its e_mr [%]"] <= 1.99
    assert summary["items"]["rc: feedback + velocity ff: 300 um settles in [s]"] <= 0.15
    rep = load_artifact(tmp_path / "rep.json", "report")
    tables = rep["sections"]["closed_loop"]["tables"]
    assert [t["title"].split(" ")[0] for t in tables] == ["Sine", "Point-to-point"]
    assert any(row[0] == "given gains: feedback + velocity ff" for row in tables[0]["rows"])
    units = " ".join(rep["sections"]["controllers"]["notes"])
    assert "kp = 0.046 V/um" in units and "a = 4e+06 um/s^2" in units
    html = out.read_text()
    assert "Li et al. 2019 (bench, with RC)" in html


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--method", "pavpf"), "pavpf needs a plant with a finite DC gain"),
        (("--method", "smc", "--vmin", -10), "smc needs a plant with a finite DC gain"),
        (("--method", "pid"), "drive range around 0 V"),
    ],
)
def test_design_bad_input(walking, tmp_path, args, message):
    plant, _ = walking
    out = tmp_path / "x.json"
    r = run("design-controller", plant, *args, "-o", out)
    assert r.exit_code == 1
    assert message in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_validate_bad_input(walking, tmp_path):
    plant, rc = walking
    out = tmp_path / "rep.html"
    r = run("validate", "--plant", plant, "--controller", rc, "--gains", "kp=x", "-o", out)
    assert r.exit_code == 1 and "--gains: kp must be a number" in r.output
    assert not out.exists() and not (tmp_path / "rep.json").exists()
    # a type-0 plant with --ptp: named refusal
    p0 = tmp_path / "p0.json"
    assert run("fit-plant", DATASETS / "stack-a" / "stepped_sine.csv", "-o", p0).exit_code == 0
    r = run("validate", "--plant", p0, "--ptp", 300, "-o", out)
    assert r.exit_code == 1 and "--ptp is for type-1" in r.output
    assert not out.exists()


def test_stage_file_with_rhp_integrator_refused(tmp_path):
    stage = {
        "kind": "walking",
        "v_min": -10,
        "v_max": 10,
        "actuators": [{"name": "WPA", "num": [1e4], "den": [1.0, -50.0, 0.0]}],
    }
    path = tmp_path / "bad_walking.json"
    path.write_text(json.dumps(stage))
    out = tmp_path / "log.csv"
    r = run("simulate", "--stage", path, "--signal", "sine", "--duration", 0.1, "-o", out)
    assert r.exit_code == 1
    assert "right-half-plane pole at 50" in r.output and "refused" in r.output
    assert not out.exists()


def test_pipeline_on_walking_dataset(tmp_path):
    r = run("pipeline", DATASETS / "walking", "-o", tmp_path, "--json")
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert {"plant", "controller_pid", "controller_rc", "controller_fhan", "report"} <= set(
        res["outputs"]
    )
    assert "controller_pavpf" not in res["outputs"] and "hysteresis" not in res["outputs"]
    items = res["summary"]["items"]
    assert items["plant type"].startswith("1") and items["every loop bounded"] is True
    assert items["its e_mr [%]"] <= 1.99
