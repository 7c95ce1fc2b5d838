"""The command line, run through click's CliRunner."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from piezoid import __version__
from piezoid.cli.main import COMMANDS, cli
from piezoid.data import read_log


@pytest.fixture
def runner():
    return CliRunner()


def test_version(runner):
    r = runner.invoke(cli, ["--version"])
    assert r.exit_code == 0 and __version__ in r.output


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_command_has_help(runner, name):
    r = runner.invoke(cli, [name, "--help"])
    assert r.exit_code == 0, r.output
    assert "Usage:" in r.output


def test_simulate_done_when_example(runner, tmp_path):
    out = tmp_path / "x.csv"
    args = ["simulate", "--stage", "stack-a", "--signal", "sine", "--freq", "10"]
    r = runner.invoke(cli, [*args, "--duration", "2", "-o", str(out)])
    assert r.exit_code == 0, r.output
    log = read_log(out)
    assert log.n == 10000 and log.fs == pytest.approx(5000, rel=1e-12, abs=0)
    # a 10 Hz sine over the full amplifier range
    assert log.u.min() == pytest.approx(0, abs=1e-3) and log.u.max() == pytest.approx(150, abs=1e-3)


def test_simulate_refuses_existing_output(runner, tmp_path):
    out = tmp_path / "x.csv"
    out.write_text("keep me")
    r = runner.invoke(cli, ["simulate", "-o", str(out)])
    assert r.exit_code == 1
    assert "exists; pass --overwrite" in r.output
    assert out.read_text() == "keep me"
    r = runner.invoke(cli, ["simulate", "--duration", "0.1", "-o", str(out), "--overwrite"])
    assert r.exit_code == 0 and out.read_text().startswith("# piezoid simulate")


def test_simulate_json_and_multichannel(runner, tmp_path):
    out = tmp_path / "t.csv"
    r = runner.invoke(
        cli,
        [
            "simulate",
            "--stage",
            "ttp",
            "--signal",
            "steps",
            "--duration",
            "0.5",
            "-o",
            str(out),
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["channels"] == ["PEA1", "PEA2", "PEA3"] and doc["n"] == 2500
    assert read_log(out).y.shape == (2500, 3)


def test_simulate_describe_and_bad_stage(runner, tmp_path):
    r = runner.invoke(cli, ["simulate", "--stage", "ttp", "--describe"])
    assert r.exit_code == 0 and len(json.loads(r.stdout)["actuators"]) == 3
    bad = tmp_path / "bad.json"
    bad.write_text('{"v_max": -1}')
    r = runner.invoke(cli, ["simulate", "--stage", str(bad), "-o", str(tmp_path / "o.csv")])
    assert r.exit_code == 1
    assert "v_max must exceed v_min" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "o.csv").exists()


def test_usage_error_is_exit_2(runner):
    r = runner.invoke(cli, ["simulate", "--signal", "chirp", "-o", "x.csv"])
    assert r.exit_code == 2


def test_verbose_shows_traceback(runner, tmp_path):
    missing = str(tmp_path / "missing.csv")
    quiet = runner.invoke(cli, ["info", missing])
    assert quiet.exit_code == 1 and "Traceback" not in quiet.output
    assert quiet.output.count("\n") == 1  # one line
    loud = runner.invoke(cli, ["-v", "info", missing])
    assert loud.exit_code == 1 and "Traceback" in loud.output


def test_info_and_convert(runner, tmp_path):
    src = tmp_path / "semi.csv"
    src.write_text(
        "time;voltage;disp\n" + "".join(f"{k * 0.001:.3f};{k % 7},5;{k}\n" for k in range(30))
    )
    r = runner.invoke(cli, ["info", str(src), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["signals"]["voltage"]["max"] == 6.5
    out = tmp_path / "canon.csv"
    r = runner.invoke(cli, ["convert", str(src), "-o", str(out)])
    assert r.exit_code == 0, r.output
    log = read_log(out)
    assert log.columns["input"] == "u_V" and log.u.max() == 6.5


def test_results_on_stdout_messages_on_stderr(runner, tmp_path):
    out = tmp_path / "c.csv"
    r = runner.invoke(
        cli, ["simulate", "--low", "-20", "--duration", "0.2", "-o", str(out), "--json"]
    )
    assert r.exit_code == 0, r.output
    json.loads(r.stdout)  # stdout is one JSON document, the warning went to stderr
    assert "clipped to the amplifier range" in r.stderr
