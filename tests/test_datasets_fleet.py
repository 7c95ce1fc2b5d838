"""The sample fleet and the three-date stage: small, and regenerable byte for byte."""

from __future__ import annotations

import importlib.util
import shlex

import pytest
from click.testing import CliRunner
from conftest import DATASETS

from piezoid.cli.main import cli

UNITS = sorted(p for p in (DATASETS / "fleet").glob("unit-*") if p.is_dir())
DATES = sorted(p for p in (DATASETS / "history").iterdir() if p.is_dir())


def test_fleet_and_history_are_small_and_complete():
    assert [p.name for p in UNITS] == [f"unit-0{i}" for i in range(1, 9)]
    assert [p.name for p in DATES] == ["2026-03-02", "2026-06-15", "2026-12-20"]
    logs = [f for d in (*UNITS, *DATES) for f in d.iterdir()]
    assert sorted({f.name for f in logs}) == ["ident_multirate.csv", "noise.csv"]
    assert sum(f.stat().st_size for f in logs) < 5e6


def test_unit_stage_files_regenerate(tmp_path):
    spec = importlib.util.spec_from_file_location("make_units", DATASETS / "fleet/make_units.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(str(tmp_path))
    for f in sorted((DATASETS / "fleet/stages").glob("*.json")):
        assert (tmp_path / f.name).read_bytes() == f.read_bytes()


@pytest.mark.parametrize("name", ["history/2026-12-20/noise.csv", "fleet/unit-06/noise.csv"])
def test_regenerating_is_byte_identical(name, tmp_path, monkeypatch):
    path = DATASETS / name
    args = shlex.split(path.read_text().splitlines()[0][len("# piezoid ") :])
    monkeypatch.chdir(DATASETS)  # the stage files are named relative to datasets/
    r = CliRunner().invoke(cli, [*args, "-o", str(tmp_path / "x.csv")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "x.csv").read_bytes() == path.read_bytes()
