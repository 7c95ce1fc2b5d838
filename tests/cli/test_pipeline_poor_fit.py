"""The pipeline stops on a fit that explains nothing, as fit-hysteresis and fit-plant do."""

from __future__ import annotations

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
