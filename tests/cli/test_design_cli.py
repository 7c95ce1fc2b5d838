"""design-controller through the command line."""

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
def plant(tmp_path_factory):
    out = tmp_path_factory.mktemp("p") / "plant.json"
    r = run("fit-plant", DATASETS / "stack-a" / "stepped_sine.csv", "-o", out)
    assert r.exit_code == 0, r.output
    return out


def test_all_methods_table_and_artifacts(plant, tmp_path):
    out = tmp_path / "ctl.json"
    r = run("design-controller", plant, "--method", "all", "-o", out)
    assert r.exit_code == 0, r.output
    for m in ("pavpf", "pvpf", "pid", "smc", "backstepping", "rc", "fhan", "multirate"):
        doc = load_artifact(tmp_path / f"ctl.{m}.json", "controller")
        assert doc["method"] == m and doc["discrete"]["ts"] == pytest.approx(2e-4, rel=1e-9)
        assert m in r.stdout
    pav = load_artifact(tmp_path / "ctl.pavpf.json")
    assert set(pav["gains"]) >= {"lambda2", "lambda1", "lambda0", "xi_d", "omega_d", "kt"}
    assert set(pav["continuous"]) == {"Cd", "Ct"}
    assert pav["discrete"]["blocks"]["Ct"]["a"] == [1.0, -1.0]  # Tustin integrator


def test_wb_option_and_json(plant, tmp_path):
    r = run(
        "design-controller",
        plant,
        "--method",
        "pavpf",
        "--wb",
        "1100",
        "-o",
        tmp_path / "c.json",
        "--json",
    )
    assert r.exit_code == 0, r.output
    (row,) = json.loads(r.stdout)["designs"]
    assert row["gains"]["omega_b"] == 1100 and row["stable_on_full_plant"] is True


def test_refusals(plant, tmp_path):
    out = tmp_path / "c.json"
    r = run("design-controller", plant, "--method", "pavpf", "--wb", "5000", "-o", out)
    assert r.exit_code == 1 and "unstable on the full identified plant" in r.output
    assert not out.exists()
    r = run(
        "design-controller",
        plant,
        "--method",
        "pavpf",
        "--wb",
        "5000",
        "-o",
        out,
        "--allow-unstable",
    )
    assert r.exit_code == 0 and out.exists()
    r = run(
        "design-controller", plant, "--method", "pavpf", "--wb", "100", "-o", tmp_path / "d.json"
    )
    assert r.exit_code == 1 and "feasible for omega_b from about" in r.output
    r = run(
        "design-controller",
        plant,
        "--method",
        "pavpf",
        "--ts",
        "0.005",
        "-o",
        tmp_path / "e.json",
        "--allow-unstable",
    )
    assert "the sample period is too slow" in r.stderr


def test_a_failed_design_is_named_once(plant, tmp_path, monkeypatch):
    # "warning: backstepping: backstepping: no candidate ...": the designers named
    # themselves and every caller named them again
    from piezoid.design import tracking

    monkeypatch.setattr(tracking, "tune_with_observer", lambda *a, **k: (None, float("inf"), 0))
    r = run("design-controller", plant, "--method", "all", "-o", tmp_path / "c.json")
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.stderr.splitlines() if "no candidate gains" in ln]
    assert lines, r.stderr
    for ln in lines:
        method = ln.removeprefix("warning: ").split(":")[0]
        assert method in ("smc", "backstepping"), ln
        assert f"{method}: {method}" not in ln and "sliding mode:" not in ln, ln
