"""``--jobs N`` for ``--channel all``: the same bytes as one job."""

from __future__ import annotations

import pytest
from click.testing import CliRunner
from conftest import DATASETS

from piezoid.cli.channels import run_channels
from piezoid.cli.main import cli
from piezoid.errors import PiezoidError

LOG = DATASETS / "ttp" / "ident_two_tone.csv"


@pytest.mark.parametrize(
    ("command", "extra"),
    [("fit-hysteresis", ["--model", "pi", "--direction", "both"]), ("fit-plant", [])],
)
def test_parallel_channels_write_the_same_bytes(tmp_path, command, extra):
    src = LOG if command == "fit-hysteresis" else DATASETS / "ttp" / "noise.csv"
    outs = {}
    for jobs in (1, 3):
        d = tmp_path / f"j{jobs}"
        d.mkdir()
        args = [command, str(src), "--channel", "all", "--jobs", str(jobs), *extra]
        r = CliRunner().invoke(cli, [*args, "-o", str(d / "m.json")])
        assert r.exit_code == 0, r.output
        outs[jobs] = (r.stdout.replace(str(d), "D"), {p.name: p.read_bytes() for p in d.iterdir()})
    assert len(outs[1][1]) >= 3  # one artifact (or two) per actuator
    assert outs[3][1] == outs[1][1]
    assert outs[3][0] == outs[1][0]


def _work(ch):
    if ch == "B":
        raise PiezoidError("no loop in B")
    return ch * 2


def test_failed_channel_reported_after_the_others(capsys):
    with pytest.raises(PiezoidError, match=r"1 channel\(s\) failed \(channel B: no loop in B\)"):
        run_channels(["A", "B", "C"], _work, jobs=3)
    assert "channel B: no loop in B" in capsys.readouterr().err
    assert run_channels(["A", "C"], _work, jobs=2) == {"A": "AA", "C": "CC"}


@pytest.mark.slow
def test_multi_axis_pipeline_parallel_is_byte_identical(tmp_path):
    runs = {}
    for jobs in (1, 3):
        d = tmp_path / f"j{jobs}"
        r = CliRunner().invoke(
            cli, ["pipeline", str(DATASETS / "ttp"), "-o", str(d), "--jobs", str(jobs)]
        )
        assert r.exit_code == 0, r.output
        runs[jobs] = {p.name: p.read_bytes() for p in sorted(d.iterdir())}
    assert "report.json" in runs[1] and len(runs[1]) > 10
    assert runs[3] == runs[1]  # every artifact, the report and its HTML
