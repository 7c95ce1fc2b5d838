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


def _comparable(node, drop=("provenance", "file", "sha256", "version")):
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

    names = sorted(p.name for p in out_data.glob("*.json"))
    assert names == sorted(p.name for p in out_plan.glob("*.json"))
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


def test_plan_limits_reach_the_designs_the_validation_and_the_export(tmp_path):
    """A plan made for a 0-120 V amplifier under a 30 kV/s slew limit: the pipeline's
    controllers record both, the validation loop keeps them (no step faster than the
    limit), multirate is left out with the reason, and export-c writes the rails."""
    import numpy as np

    from piezoid.artifacts import load_artifact
    from piezoid.validate.loop import simulate_loop

    runner = CliRunner()
    plan = tmp_path / "plan"
    slew = 3e4
    _ok(runner.invoke(cli, ["excitation", "--plan", "identification", "--quick", "--fs", "2000",
                            "--vmax", "120", "--max-slew", str(slew), "--limit",
                            "-o", str(plan)]))  # fmt: skip
    doc = json.loads((plan / "plan.json").read_text())
    assert doc["limits"]["max_slew_v_per_s"] == slew and doc["limits"]["v_max"] == 120
    for f in doc["files"]:
        if f["log"] in ("ident_multirate.csv", "stepped_sine.csv", "sine_10hz.csv"):
            args = ["simulate", "--drive", str(plan / f["drive"]), "-o", str(plan / f["log"])]
            _ok(runner.invoke(cli, args))
    out = tmp_path / "out"
    r = _ok(runner.invoke(cli, ["pipeline", str(plan), "-o", str(out)]))
    assert "multirate: left out: the plan's slew limit" in r.stderr
    assert not (out / "controller.multirate.json").exists()
    ctl = load_artifact(out / "controller.pid.json", "controller")
    assert ctl["extra"]["v_range"] == [0.0, 120.0]
    assert ctl["extra"]["max_slew_v_per_s"] == slew
    plant = load_artifact(out / "plant.json", "plant-model")
    ts = ctl["discrete"]["ts"]
    t = np.arange(2000) * ts
    ref = np.where(t > 0.2, 60.0, 10.0)  # a step the drive cannot follow at once
    res = simulate_loop(ref, ts, (plant["tf"]["num"], plant["tf"]["den"]), controller=ctl)
    assert res.bounded
    assert np.abs(np.diff(res.u)).max() <= slew * ts * (1 + 1e-9)
    assert res.u.max() <= 120.0
    assert res.u[0] == 0.0  # bumpless from the stage at rest at the amplifier minimum
    c_out = tmp_path / "c"
    _ok(runner.invoke(cli, ["export-c", str(out / "controller.pid.json"), "-o", str(c_out)]))
    src = (c_out / "piezoid_ctl.c").read_text()
    assert f"SLEW_STEP = {slew * ts:.17g}" in src and "VMAX = 120.0" in src
