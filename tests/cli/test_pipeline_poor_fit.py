"""The pipeline stops on a fit that explains nothing, as fit-hysteresis and fit-plant do."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from piezoid.cli.main import cli

STACK_A = Path(__file__).resolve().parents[2] / "datasets" / "stack-a"


def _shuffle_displacement(path: Path) -> None:
    lines = path.read_text().splitlines()
    head = [ln for ln in lines if ln.startswith("#")]
    body = [ln for ln in lines if not ln.startswith("#")]
    cols = body[0].split(",")
    rows = np.array([[float(v) for v in ln.split(",")] for ln in body[1:]])
    k = next(i for i, c in enumerate(cols) if c.startswith("y"))
    rows[:, k] = np.random.default_rng(0).permutation(rows[:, k])
    text = "\n".join([*head, body[0], *(",".join(f"{v:.10g}" for v in r) for r in rows)])
    path.write_text(text + "\n")


def test_pipeline_refuses_a_hysteresis_fit_of_garbage(tmp_path):
    d = tmp_path / "garbage"
    d.mkdir()
    for name in ("ident_two_tone.csv", "stepped_sine.csv", "sine_5hz.csv"):
        shutil.copy(STACK_A / name, d / name)
    _shuffle_displacement(d / "ident_two_tone.csv")
    out = tmp_path / "out"
    r = CliRunner().invoke(cli, ["pipeline", str(d), "-o", str(out)])
    assert r.exit_code == 1, r.output
    assert "explains too little" in r.stderr and "nothing written" in r.stderr
    assert not (out / "hysteresis.json").exists() and not (out / "report.html").exists()


def test_compare_hysteresis_flags_fits_of_garbage(tmp_path):
    import json

    log = tmp_path / "g.csv"
    shutil.copy(STACK_A / "ident_two_tone.csv", log)
    _shuffle_displacement(log)
    out = tmp_path / "c.json"
    r = CliRunner().invoke(cli, ["compare-hysteresis", str(log), "--models", "pi", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "explains too little" in r.stderr
    assert json.loads(out.read_text())["models"][0]["warnings"]


def _butterfly_branch(path: Path) -> None:
    """A 1 Hz, ±100 V log whose displacement has a butterfly part (strain ~ |polarisation|,
    switching with the sweep direction): one branch a PI-type model cannot represent."""
    fs = 1000.0
    t = np.arange(4000) / fs
    u = 100.0 * np.sin(2 * np.pi * t)
    p = np.tanh((u + 30.0 * np.sign(np.gradient(u))) / 25.0)
    y = 0.05 * np.abs(u) + 0.02 * p * u + 0.02 * u
    np.savetxt(path, np.c_[t, u, y], delimiter=",", header="t_s,u_V,y_um", comments="")


def test_a_weak_fit_is_written_with_a_warning(tmp_path):
    # R² 0.70 (RMSE 16 % of the span): above the 0.5 that refuses a fit, written; it was
    # written without a word
    log = tmp_path / "butterfly.csv"
    _butterfly_branch(log)
    out = tmp_path / "m.json"
    r = CliRunner().invoke(cli, ["fit-hysteresis", str(log), "--model", "mpi", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "warning: butterfly.csv: forward mpi: a weak fit: training R² 0.6" in r.stderr
    doc = json.loads(out.read_text())
    assert any(w.startswith("a weak fit") for w in doc["warnings"])
    assert doc["metrics"]["train"]["r2"] < 0.9


def test_a_good_fit_has_no_weak_fit_warning(tmp_path):
    out = tmp_path / "m.json"
    args = ["fit-hysteresis", str(STACK_A / "ident_two_tone.csv"), "--model", "pi", "-o", str(out)]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    assert "weak fit" not in r.stderr
