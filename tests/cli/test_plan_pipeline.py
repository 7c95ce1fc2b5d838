"""A plan recorded on the virtual stage gives the pipeline the dataset's artifacts."""

from __future__ import annotations

import json
import shlex

import pytest
from click.testing import CliRunner

from piezoid.cli.main import cli

# the plan files a user recorded (the others stay unrecorded), under names of their own
RECORDED = {
    "ident_multirate": "run01_bursts.csv",
    "stepped_sine": "run02_frf.csv",
    "sine_10hz": "run03_sine.csv",
    "steps": "run04_steps.csv",
}


def _ok(r):
    assert r.exit_code == 0, r.output
    return r


def _comparable(node, drop=("provenance", "file", "sha256", "version", "build")):
    """The document without where its inputs came from (file names and hashes differ)."""
    if isinstance(node, dict):
        return {k: _comparable(v, drop) for k, v in node.items() if k not in drop}
    if isinstance(node, list):
        return [_comparable(v, drop) for v in node]
    return node


def test_plan_through_virtual_stage_then_pipeline_equals_dataset_pipeline(tmp_path):
    runner = CliRunner()
    plan = tmp_path / "plan"
    _ok(runner.invoke(cli, ["excitation", "--plan", "identification", "--quick", "--fs", "1000",
                            "-o", str(plan)]))  # fmt: skip
    doc = json.loads((plan / "plan.json").read_text())
    dataset = tmp_path / "dataset"
    dataset.mkdir()
    for f in doc["files"]:
        stem = f["log"][: -len(".csv")]
        if stem not in RECORDED:
            continue
        f["log"] = RECORDED[stem]
        # the bench run: the drive file through the virtual stage
        args = ["simulate", "--drive", str(plan / f["drive"]), "-o", str(plan / f["log"])]
        _ok(runner.invoke(cli, args))
        # the same signal as a built-in dataset makes it, under the dataset's file name
        argv = shlex.split(f["command"])[2:]
        k = argv.index("--vmin")
        del argv[k : k + 4]  # simulate takes the amplifier range from the stage (0-150 V)
        _ok(runner.invoke(cli, ["simulate", *argv, "-o", str(dataset / f"{stem}.csv")]))
    (plan / "plan.json").write_text(json.dumps(doc))

    out_plan, out_data = tmp_path / "out_plan", tmp_path / "out_data"
    _ok(runner.invoke(cli, ["pipeline", str(plan), "-o", str(out_plan)]))
    _ok(runner.invoke(cli, ["pipeline", str(dataset), "-o", str(out_data)]))

    names = sorted(p.name for p in out_data.glob("*.json") if not p.name.startswith("."))
    assert names == sorted(p.name for p in out_plan.glob("*.json") if not p.name.startswith("."))
    assert {"hysteresis.json", "plant.json", "report.json"} <= set(names)
    for name in names:
        text = (out_plan / name).read_text()
        for stem, recorded in RECORDED.items():  # the report's tables name the logs
            text = text.replace(f'"{recorded}"', f'"{stem}.csv"')
        a = json.loads(text)
        b = json.loads((out_data / name).read_text())
        if name.startswith("hysteresis"):
            # validation logs: plan order (sine, steps) is the dataset's glob order too
            assert [v["file"] for v in a["metrics"]["validation"]] == [
                "sine_10hz.csv",
                "steps.csv",
            ]
        assert _comparable(a) == _comparable(b), name
    # the plan's provenance names the recorded files
    hyst = json.loads((out_plan / "hysteresis.json").read_text())
    assert hyst["provenance"]["file"] == "run01_bursts.csv"


def test_plan_directory_without_recorded_logs(tmp_path):
    runner = CliRunner()
    plan = tmp_path / "plan"
    _ok(runner.invoke(cli, ["excitation", "--plan", "identification", "--quick", "-o", str(plan)]))
    r = runner.invoke(cli, ["pipeline", str(plan), "-o", str(tmp_path / "out")])
    assert r.exit_code == 1
    assert "plan.json: no identification log recorded yet" in r.output
    assert "ident_multirate.csv" in r.output


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("{", "not a JSON plan"),
        ('{"piezoid": "report"}', "not an excitation plan"),
        ('{"piezoid": "excitation-plan", "schema": 7, "files": []}', "schema 7 is not supported"),
        (
            '{"piezoid": "excitation-plan", "schema": 1, '
            '"files": [{"log": "../x.csv", "role": "plant"}]}',
            "must be a plain file name",
        ),
    ],
)
def test_bad_plan_json(tmp_path, text, fragment):
    plan = tmp_path / "plan"
    plan.mkdir()
    (plan / "plan.json").write_text(text)
    r = CliRunner().invoke(cli, ["pipeline", str(plan), "-o", str(tmp_path / "out")])
    assert r.exit_code == 1 and fragment in r.output
    assert "Traceback" not in r.output
