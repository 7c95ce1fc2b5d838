"""The catalogue of malformed logs and artifacts in tests/data/bad/.

Every case must give its message fragment and exit code, print one line without a
traceback, and leave the output file alone: not created, and not changed when it
exists and --overwrite is given.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from piezoid.cli.main import cli

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"
CASES = json.loads((BAD / "cases.json").read_text())


def test_catalogue_is_large_enough():
    assert len(CASES) >= 15
    assert {c["file"] for c in CASES} <= {p.name for p in BAD.iterdir()}


@pytest.mark.parametrize("case", CASES, ids=[c["file"] for c in CASES])
def test_bad_input(case, tmp_path):
    runner = CliRunner()
    out = tmp_path / "summary.json"
    r = runner.invoke(cli, ["info", str(BAD / case["file"]), *case["args"], "-o", str(out)])
    assert r.exit_code == case["exit_code"], r.output
    assert case["fragment"] in r.output
    assert "Traceback" not in r.output
    assert r.output.strip().count("\n") == 0
    assert not out.exists()

    out.write_text("previous")
    r = runner.invoke(
        cli, ["info", str(BAD / case["file"]), *case["args"], "-o", str(out), "--overwrite"]
    )
    assert r.exit_code == case["exit_code"]
    assert out.read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]
