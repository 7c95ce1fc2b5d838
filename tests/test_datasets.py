"""The committed sample datasets."""

from __future__ import annotations

import shlex

import pytest
from click.testing import CliRunner
from conftest import DATASETS

from piezoid.cli.main import cli
from piezoid.data import read_log

FILES = sorted(DATASETS.glob("*/*.csv"))


def test_datasets_present_and_small():
    names = {f"{p.parent.name}/{p.name}" for p in FILES}
    expected = {
        "stack-a/ident_two_tone.csv",
        "stack-a/ident_multirate.csv",
        "stack-a/minor_loops.csv",
        "stack-a/stepped_sine.csv",
        "stack-a/noise.csv",
        "stack-a/steps.csv",
        "ttp/ident_two_tone.csv",
        "ttp/steps.csv",
        "ttp/ident_multirate.csv",
        "ttp/noise.csv",
        "walking/stepped_sine.csv",
        "walking/steps.csv",
    } | {f"stack-a/sine_{f}hz.csv" for f in (1, 5, 10, 20, 50, 100)}
    assert expected <= names
    assert sum(p.stat().st_size for p in FILES) < 25e6


@pytest.mark.parametrize("path", FILES, ids=[f"{p.parent.name}/{p.name}" for p in FILES])
def test_dataset_reads(path):
    log = read_log(path)
    fs = 10000 if path.parent.name == "walking" else 5000
    assert log.fs == pytest.approx(fs, rel=1e-9, abs=0)
    assert log.n_channels == (3 if path.parent.name == "ttp" else 1)


@pytest.mark.parametrize("name", ["stack-a/steps.csv", "ttp/steps.csv", "walking/steps.csv"])
def test_regenerating_is_byte_identical(name, tmp_path):
    path = DATASETS / name
    first = path.read_text().splitlines()[0]
    assert first.startswith("# piezoid simulate ")
    args = shlex.split(first[len("# piezoid ") :])
    out = tmp_path / path.name
    r = CliRunner().invoke(cli, [*args, "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert out.read_bytes() == path.read_bytes()
