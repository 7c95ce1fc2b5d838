"""The pipeline reads each log of a dataset once, and checks them all before it writes.

Planning the outputs needs the actuator channels, which only the identification log
knows; the logs read for that are handed to the run instead of being read again.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest
from click.testing import CliRunner

import piezoid.data
import piezoid.pipeline as pl
from piezoid import api
from piezoid.cli.main import cli

STAGE_B = Path(__file__).parents[1] / "data" / "stage_b.json"


class _Stop(Exception):
    """Raised where the identification would start: the test only watches the reading."""


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """A small dataset of a made-up stage: identification, one held-out sine, a noise log."""
    d = tmp_path_factory.mktemp("ds")
    st = str(STAGE_B)
    for args in (
        ["--signal", "two-tone", "--duration", "0.5", "-o", d / "ident_two_tone.csv"],
        ["--signal", "sine", "--freq", "5", "--duration", "0.4", "-o", d / "sine_5hz.csv"],
        ["--signal", "noise", "--duration", "0.5", "-o", d / "noise.csv"],
    ):
        r = CliRunner().invoke(cli, ["simulate", "--stage", st, *map(str, args)])
        assert r.exit_code == 0, r.output
    return d


@pytest.fixture
def reads(monkeypatch) -> Counter:
    """Counts piezoid.data.read_log calls by file name; stops the run at the first fit."""
    real = piezoid.data.read_log
    seen: Counter = Counter()

    def counting(path, *args, **kwargs):
        seen[Path(path).name] += 1
        return real(path, *args, **kwargs)

    def stop(*args, **kwargs):
        raise _Stop

    monkeypatch.setattr(piezoid.data, "read_log", counting)
    monkeypatch.setattr(pl, "_identify_and_design", stop)
    return seen


def test_cli_pipeline_reads_each_log_once(dataset, reads, tmp_path):
    r = CliRunner().invoke(cli, ["pipeline", str(dataset), "-o", str(tmp_path / "out")])
    assert "internal error: _Stop" in r.output, r.output  # reached the identification
    assert reads == {"ident_two_tone.csv": 1, "sine_5hz.csv": 1, "noise.csv": 1}


def test_api_pipeline_reads_each_log_once(dataset, reads, tmp_path):
    with pytest.raises(_Stop):
        api.pipeline(dataset, tmp_path / "out")
    assert reads == {"ident_two_tone.csv": 1, "sine_5hz.csv": 1, "noise.csv": 1}


def test_run_pipeline_alone_still_reads_the_dataset(dataset, reads, tmp_path):
    with pytest.raises(_Stop):
        pl.run_pipeline(dataset, tmp_path)
    assert reads == {"ident_two_tone.csv": 1, "sine_5hz.csv": 1, "noise.csv": 1}


def test_a_bad_held_out_log_is_refused_before_the_output_directory_exists(dataset, tmp_path):
    d = tmp_path / "ds"
    d.mkdir()
    for p in dataset.iterdir():
        (d / p.name).write_bytes(p.read_bytes())
    (d / "sine_5hz.csv").write_text("t_s,u_V,y_um\n0,1,2\n0.001,abc,3\n")
    out = tmp_path / "out"
    r = CliRunner().invoke(cli, ["pipeline", str(d), "-o", str(out)])
    assert r.exit_code == 1, r.output
    assert r.stderr.startswith("piezoid: error: ") and "sine_5hz.csv" in r.stderr
    assert not out.exists()


def test_dataset_channels_of_a_multi_actuator_log(tmp_path):
    r = CliRunner().invoke(
        cli,
        ["simulate", "--stage", "ttp", "--signal", "two-tone", "--duration", "0.3",
         "-o", str(tmp_path / "ident_two_tone.csv")],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    (tmp_path / "noise.csv").write_bytes((tmp_path / "ident_two_tone.csv").read_bytes())
    ds = pl.read_dataset(tmp_path)
    assert ds.channels == ["PEA1", "PEA2", "PEA3"] and ds.held == []
    assert pl.dataset_channels(tmp_path) == ["PEA1", "PEA2", "PEA3"]
