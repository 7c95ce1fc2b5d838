"""A lab's flow on the three-date stage: record fits, read the history, check the controllers."""

from __future__ import annotations

import json
import math
import shutil

import pytest
from click.testing import CliRunner
from conftest import DATASETS

pytest.importorskip("sqlalchemy")

from piezoid.cli.main import cli

HISTORY = DATASETS / "history"
DATES = ("2026-03-02", "2026-12-20")


def run(*args: str, code: int = 0) -> str:
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert r.exit_code == code, (r.output, r.exception)
    return r.stdout if "--json" in args else r.output


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """Identify the stage on its first and last date; design pavpf on the first."""
    root = tmp_path_factory.mktemp("lab")
    db = root / "calib.db"
    for d in DATES:
        out = root / d
        out.mkdir()
        src = HISTORY / d
        run(
            "fit-hysteresis",
            src / "ident_multirate.csv",
            "--model",
            "rdpi",
            "--direction",
            "both",
            "-o",
            out / "hyst.json",
            "--db",
            db,
        )
        run(
            "fit-plant",
            src / "noise.csv",
            "--bootstrap",
            "30",
            "-o",
            out / "plant.json",
            "--db",
            db,
        )
    first = root / DATES[0]
    run(
        "design-controller",
        first / "plant.json",
        "--method",
        "pavpf",
        "--hysteresis",
        first / "hyst.inverse.json",
        "-o",
        first / "pavpf.json",
        "--db",
        db,
    )
    return root, db


@pytest.mark.slow
def test_runs_are_recorded_with_the_header_time_and_stage(lab):
    root, db = lab
    doc = json.loads(run("history", "--db", db, "--stage", "lab-stage", "--json"))
    cmds = [(r["command"], r["data_time"][:10], r["data_time_source"]) for r in doc["runs"]]
    assert cmds == [
        ("fit-hysteresis", "2026-03-02", "header"),
        ("fit-plant", "2026-03-02", "header"),
        ("design-controller", "2026-03-02", "lineage"),  # its plant's run gave the time
        ("fit-hysteresis", "2026-12-20", "header"),
        ("fit-plant", "2026-12-20", "header"),
    ]
    # every artifact is stored byte for byte and comes back with --get
    plant_run = doc["runs"][4]
    (art,) = [a for a in plant_run["artifacts"] if a["name"] == "plant.json"]
    out = root / "back.json"
    run("history", "--db", db, "--stage", "lab-stage", "--get", art["id"], "-o", out)
    assert out.read_bytes() == (root / DATES[1] / "plant.json").read_bytes()
    # the bootstrap interval is stored with the resonance
    res = plant_run["figures"]["plant.resonance_1_hz"]
    assert res["lo"] < res["value"] < res["hi"] and res["level"] == 0.9


@pytest.mark.slow
def test_history_names_what_moved_beyond_its_interval(lab):
    root, db = lab
    text = run(
        "history",
        "--db",
        db,
        "--stage",
        "lab-stage",
        "--plot",
        root / "h.png",
        "--html",
        root / "h.html",
    )
    # the stage aged 293 days: natural frequencies down 3 % per decade of age
    docs = [json.loads((root / d / "plant.json").read_text()) for d in DATES]
    f0, f1 = (d["resonances"][0]["freq_hz"] for d in docs)
    assert f1 < f0
    assert f"first resonance {f0:.4g} → {f1:.4g} Hz" in text
    assert "outside the 90 % interval" in text
    assert (root / "h.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "outside the 90 % interval" in (root / "h.html").read_text()


@pytest.mark.slow
def test_history_errors(lab):
    root, db = lab
    out = run("history", "--db", db, "--stage", "nope", code=1)
    assert "no run of stage 'nope'" in out and "lab-stage" in out
    run("history", "--db", db, "--stage", "lab-stage", "--get", "1", code=2)  # no -o
    out = run("history", "--db", root / "missing.db", "--stage", "x", code=1)
    assert "no such database" in out
    assert not (root / "missing.db").exists()


@pytest.mark.slow
def test_check_passes_then_fails_on_a_stiffer_gain(lab, tmp_path):
    root, db = lab
    copy = tmp_path / "calib.db"
    shutil.copy(db, copy)
    text = run("check", "--db", copy, "--stage", "lab-stage")
    assert "pavpf" in text and "every criterion holds" in text
    before = json.loads(run("check", "--db", copy, "--stage", "lab-stage", "--json"))
    # a plant with 2.5 times the gain (a new amplifier, say), identified later
    plant = json.loads((root / DATES[1] / "plant.json").read_text())
    plant["tf"]["num"] = [2.5 * c for c in plant["tf"]["num"]]
    newer = tmp_path / "plant.json"
    newer.write_text(json.dumps(plant))
    log = tmp_path / "log.csv"
    log.write_text("# recorded: 2027-01-10T08:00:00Z\n# stage lab-stage\nt,u,y\n0,0,0\n")
    from piezoid.db.engine import open_db
    from piezoid.db.record import describe_run, record_run

    engine = open_db(str(copy))
    record_run(engine, describe_run("fit-plant", [log], {"plant": newer}))
    engine.dispose()
    r = CliRunner().invoke(cli, ["check", "--db", str(copy), "--stage", "lab-stage"])
    assert r.exit_code == 3, r.output
    after = json.loads(
        CliRunner()
        .invoke(cli, ["check", "--db", str(copy), "--stage", "lab-stage", "--json"])
        .stdout
    )
    # 2.5 x the loop gain costs exactly 20 log10(2.5) dB of gain margin (same phase crossover)
    gm0 = before["controllers"][0]["gain_margin_db"]
    gm1 = after["controllers"][0]["gain_margin_db"]
    assert gm1 == pytest.approx(gm0 - 20 * math.log10(2.5), rel=0, abs=1e-6)
    assert gm1 < 6 <= gm0
    assert f"pavpf: gain margin {gm1:.3g} dB < 6 dB on the plant of 2027-01-10: re-tune" in r.output
    assert not after["pass"]


@pytest.mark.slow
def test_check_flags_a_feedforward_that_no_longer_fits(lab, tmp_path):
    root, db = lab
    copy = tmp_path / "calib.db"
    shutil.copy(db, copy)
    # a forward model with 20 % less stroke, identified later
    fwd = json.loads((root / DATES[1] / "hyst.json").read_text())
    for k in ("c0", "c1", "c2"):
        fwd["params"][k] *= 0.8
    fwd["params"]["d"] = [0.8 * v for v in fwd["params"]["d"]]
    newer = tmp_path / "hyst.json"
    newer.write_text(json.dumps(fwd))
    log = tmp_path / "log.csv"
    log.write_text("# recorded: 2027-02-01\n# stage lab-stage\nt,u,y\n0,0,0\n")
    from piezoid.db.engine import open_db
    from piezoid.db.record import describe_run, record_run

    engine = open_db(str(copy))
    record_run(engine, describe_run("fit-hysteresis", [log], {"hyst": newer}))
    engine.dispose()
    r = CliRunner().invoke(cli, ["check", "--db", str(copy), "--stage", "lab-stage"])
    assert r.exit_code == 3, r.output
    assert "feedforward: error" in r.output
    assert "on the hysteresis model of 2027-02-01: re-identify the inverse model" in r.output


def test_db_refused_inside_the_data_folder(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    log = data / "noise.csv"
    log.write_bytes((HISTORY / DATES[0] / "noise.csv").read_bytes())
    out = run("fit-plant", log, "-o", data / "plant.json", "--db", code=2)
    assert "inside the input folder" in out
    assert sorted(p.name for p in data.iterdir()) == ["noise.csv"]  # nothing written
    # PIEZOID_DB names another place
    r = CliRunner(env={"PIEZOID_DB": str(tmp_path / "elsewhere.db")}).invoke(
        cli, ["fit-plant", str(log), "-o", str(tmp_path / "plant.json"), "--db"]
    )
    assert r.exit_code == 0, r.output
    assert (tmp_path / "elsewhere.db").is_file()


def test_without_db_nothing_is_recorded(tmp_path):
    run("fit-plant", HISTORY / DATES[0] / "noise.csv", "-o", tmp_path / "plant.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plant.json"]
    out = run(
        "fit-plant",
        HISTORY / DATES[0] / "noise.csv",
        "-o",
        tmp_path / "p2.json",
        "--stage-name",
        "x",
        code=2,
    )
    assert "--stage-name applies with --db only" in out


@pytest.mark.slow
def test_validate_failing_its_criteria_is_recorded_as_fail(lab, tmp_path):
    root, db = lab
    copy = tmp_path / "calib.db"
    shutil.copy(db, copy)
    first = root / DATES[0]
    r = CliRunner().invoke(
        cli,
        [
            "validate",
            "--plant",
            str(first / "plant.json"),
            "--controller",
            str(first / "pavpf.json"),
            "--hysteresis",
            str(first / "hyst.json"),
            "--hysteresis",
            str(first / "hyst.inverse.json"),
            "--max-rmse",
            "1e-6",
            "-o",
            str(tmp_path / "report.html"),
            "--db",
            str(copy),
        ],
    )
    assert r.exit_code == 3, r.output
    doc = json.loads(run("history", "--db", copy, "--stage", "lab-stage", "--json"))
    (last,) = [x for x in doc["runs"] if x["command"] == "validate"]
    # the data it judged are of the first date (its inputs' runs)
    assert (last["status"], last["data_time_source"], last["data_time"][:10]) == (
        "fail",
        "lineage",
        DATES[0],
    )
    assert {a["name"] for a in last["artifacts"]} == {"report.html", "report.json"}
    assert last["figures"]["validation.pass"]["value"] == 0.0
