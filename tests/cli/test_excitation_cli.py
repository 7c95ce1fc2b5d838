"""``piezoid excitation`` and ``piezoid simulate --drive``, through the real commands."""

from __future__ import annotations

import json
import shlex

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from piezoid.cli.main import cli
from piezoid.excitation import max_slew, read_drive

# a stage with other numbers than stack-a: -30..120 V, a 420 Hz resonance, ζ = 0.03
OTHER_STAGE = {
    "name": "bench-b",
    "v_min": -30.0,
    "v_max": 120.0,
    "actuators": [
        {
            "name": "PEA1",
            "num": [4.2e9],
            "den": np.polymul([1.0, 2 * 0.03 * 2639.0, 2639.0**2], [1.0, 1500.0]).tolist(),
        }
    ],
}


@pytest.fixture
def runner():
    return CliRunner()


def _rows(path):
    """The data lines of a CSV (no comments)."""
    return [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]


def _ok(r):
    assert r.exit_code == 0, r.output
    return r


SIGNAL_CASES = [
    ["--signal", "steps", "--duration", "1", "--hold", "0.2"],
    ["--signal", "stepped-sine", "--grid", "log", "--band", "5:900", "--n", "8", "--low", "40"],
    ["--signal", "noise", "--band", "0:800", "--low", "45", "--high", "105", "--seed", "3"],
    ["--signal", "bursts", "--freqs", "3,11,40", "--duration", "1.5", "--fs", "4000"],
]


@pytest.mark.parametrize("args", SIGNAL_CASES, ids=lambda a: a[1])
@pytest.mark.parametrize("stage", ["stack-a", "ttp", "other"])
def test_simulate_drive_equals_direct_simulation(runner, tmp_path, args, stage):
    vrange = ["--vmin", "0", "--vmax", "150"]
    if stage == "other":
        st = tmp_path / "bench-b.json"
        st.write_text(json.dumps(OTHER_STAGE))
        stage, vrange = str(st), ["--vmin", "-30", "--vmax", "120"]
    drive = tmp_path / "drive.csv"
    _ok(runner.invoke(cli, ["excitation", *args, *vrange, "-o", str(drive)]))
    assert drive.read_text().startswith(f"# piezoid excitation --signal {args[1]} ")
    via = tmp_path / "via_drive.csv"
    direct = tmp_path / "direct.csv"
    # the same stage and noise seed (--seed seeds the signal and the sensor noise alike)
    sim = (
        ["simulate", "--stage", stage, "--seed", args[args.index("--seed") + 1]]
        if ("--seed" in args)
        else ["simulate", "--stage", stage]
    )
    _ok(runner.invoke(cli, [*sim, "--drive", str(drive), "-o", str(via)]))
    # simulate takes the default range from the stage, excitation from --vmin/--vmax
    _ok(runner.invoke(cli, [*sim[:3], *args, "-o", str(direct)]))
    assert _rows(via) == _rows(direct)  # sample for sample, every column


@pytest.mark.parametrize(("column", "factor"), [("u_kV", 1e-3), ("u [mV]", 1e3), ("u_V", 1.0)])
def test_drive_column_units_are_converted_as_every_reader_does(runner, tmp_path, column, factor):
    # the same 25-125 V drive written in kV, mV and V gives the same log; read as volts,
    # the kV file was a 0.025-0.125 V drive
    t = np.arange(2000) / 5000
    u_v = 75.0 + 50.0 * np.sin(2 * np.pi * 5 * t)
    ref, other = tmp_path / "v.csv", tmp_path / "other.csv"
    np.savetxt(ref, np.c_[t, u_v], delimiter=",", header="t_s,u_V", comments="", fmt="%.17g")
    np.savetxt(
        other, np.c_[t, u_v * factor], delimiter=",", header=f"t_s,{column}", comments="",
        fmt="%.17g",
    )  # fmt: skip
    logs = []
    for k, drive in enumerate((ref, other)):
        out = tmp_path / f"log{k}.csv"
        _ok(runner.invoke(cli, ["simulate", "--drive", str(drive), "-o", str(out)]))
        logs.append(pd.read_csv(out, comment="#"))
    # 1e-9 relative: kV values pass through a decimal print and a multiplication
    np.testing.assert_allclose(logs[1]["u_V"], logs[0]["u_V"], rtol=1e-9, atol=1e-9)
    assert logs[1]["u_V"].min() > 24.9  # volts, not kilovolts


def test_multichannel_drive_maps_channels_by_name(runner, tmp_path):
    t = np.arange(2000) / 5000
    u = {"PEA3": 20 + 10 * np.sin(2 * np.pi * 7 * t), "PEA1": 60 + 0 * t + t, "PEA2": 90 - 40 * t}
    lines = ["t_s,u_PEA3_V,u_PEA1_V,u_PEA2_V"] + [
        f"{t[k]:.6f},{u['PEA3'][k]:.6f},{u['PEA1'][k]:.6f},{u['PEA2'][k]:.6f}"
        for k in range(t.size)
    ]
    drive = tmp_path / "d.csv"
    drive.write_text("\n".join(lines) + "\n")
    out = tmp_path / "log.csv"
    _ok(runner.invoke(cli, ["simulate", "--stage", "ttp", "--drive", str(drive), "-o", str(out)]))
    from piezoid.data import read_log

    log = read_log(out)
    assert log.channels == ("PEA1", "PEA2", "PEA3")
    for k, ch in enumerate(log.channels):
        assert np.abs(log.u[:, k] - u[ch]).max() < 1e-4  # the log prints volts to 0.1 mV
    # a drive with channels the stage does not have
    r = runner.invoke(cli, ["simulate", "--stage", "stack-a", "--drive", str(drive), "-o", "x.csv"])
    assert r.exit_code == 1 and "do not match the actuators of stage stack-a" in r.output


def _drive_text(t, u):
    return "t_s,u_V\n" + "".join(f"{a:.9f},{float(b)!r}\n" for a, b in zip(t, u, strict=True))


def _bad_drive_cases(tmp_path):
    t = np.arange(400) / 5000
    u = 75 + 20 * np.sin(2 * np.pi * 10 * t)
    jitter = t.copy()
    jitter[200:] += 0.5 / 5000  # one period half as long again
    nan = [repr(float(v)) for v in u]
    nan[57] = "nan"
    high = u.copy()
    high[123] = 151.5
    stage = tmp_path / "fast.json"
    fast = dict(OTHER_STAGE, name="fast-stage")
    fast["actuators"] = [dict(OTHER_STAGE["actuators"][0], den=[1.0, 600.0, 1.2e8])]  # 1.74 kHz
    stage.write_text(json.dumps(fast))
    return {
        "jitter": (_drive_text(jitter, u), "stack-a", "sample period varies by 50 %"),
        "nan": (
            "t_s,u_V\n" + "".join(f"{a:.9f},{b}\n" for a, b in zip(t, nan, strict=True)),
            "stack-a",
            "row 58: column 'u_V' is empty or NaN",
        ),
        "range": (
            _drive_text(t, high),
            "stack-a",
            "row 124: column 'u_V' is 151.5 V, outside the amplifier range 0 to 150 V",
        ),
        "range-other": (_drive_text(t, u - 100), str(stage), "outside the amplifier range -30"),
        "rate": (
            _drive_text(np.arange(400) / 3000, u),
            str(stage),
            "sample rate 3000 Hz is not supported by stage fast-stage",
        ),
        "no-voltage": ("t_s,y_um\n0,1\n0.1,2\n", "stack-a", "no drive column found"),
    }


@pytest.mark.parametrize("case", ["jitter", "nan", "range", "range-other", "rate", "no-voltage"])
def test_bad_drive_files(runner, tmp_path, case):
    text, stage, fragment = _bad_drive_cases(tmp_path)[case]
    drive = tmp_path / "bad drive.csv"
    drive.write_text(text)
    out = tmp_path / "log.csv"
    r = runner.invoke(cli, ["simulate", "--stage", stage, "--drive", str(drive), "-o", str(out)])
    assert r.exit_code == 1, r.output
    assert fragment in r.output and "bad drive.csv" in r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1
    assert not out.exists()


def test_jittery_drive_accepted_when_asked(runner, tmp_path):
    text, _, _ = _bad_drive_cases(tmp_path)["jitter"]
    drive = tmp_path / "d.csv"
    drive.write_text(text)
    out = tmp_path / "log.csv"
    args = ["simulate", "--drive", str(drive), "--allow-jitter", "-o", str(out)]
    _ok(runner.invoke(cli, args))


def test_signal_sample_rate_checked_too(runner, tmp_path):
    out = tmp_path / "x.csv"
    r = runner.invoke(cli, ["simulate", "--fs", "400", "--duration", "1", "-o", str(out)])
    assert r.exit_code == 1 and "not supported by stage stack-a" in r.output
    assert not out.exists()


def test_drive_and_signal_options_exclusive(runner, tmp_path):
    r = runner.invoke(cli, ["simulate", "--drive", "d.csv", "--freq", "3", "-o", "x.csv"])
    assert r.exit_code == 2 and "drop --freq" in r.output


def test_excitation_limits_from_the_command_line(runner, tmp_path):
    out = tmp_path / "sine.csv"
    args = ["excitation", "--signal", "sine", "--freq", "100", "--max-slew", "20000"]
    r = runner.invoke(cli, [*args, "-o", str(out)])
    assert r.exit_code == 1 and "exceeds --max-slew 20000 V/s" in r.output
    assert "47" in r.output  # 150 V at 100 Hz: π · 150 · 100 ≈ 47.1 kV/s
    assert not out.exists()
    r = _ok(runner.invoke(cli, [*args, "--limit", "--ramp", "0.02", "-o", str(out)]))
    assert "limited: amplitude scaled to 42.5 %" in r.stderr
    d = read_drive(out)
    assert max_slew(d.u, d.fs_hz) <= 20000 * (1 + 1e-9)
    assert d.u[0] == 0.0 and d.u[-1] == 0.0  # rests at --vmin before and after
    text = out.read_text()
    assert "# limited: amplitude scaled" in text and "--limit" in text.splitlines()[0]
    r = runner.invoke(cli, ["excitation", "--signal", "sine", "--vmax", "80", "--high", "100"])
    assert r.exit_code == 2  # no -o
    other = tmp_path / "other.csv"
    r = runner.invoke(
        cli, ["excitation", "--signal", "sine", "--vmax", "80", "--high", "100", "-o", str(other)]
    )
    assert r.exit_code == 1 and "outside the amplifier range 0 to 80 V" in r.output
    assert not other.exists()


def test_excitation_usage(runner, tmp_path):
    r = runner.invoke(cli, ["excitation", "-o", str(tmp_path / "x.csv")])
    assert r.exit_code == 2 and "one of --signal NAME or --plan" in r.output
    r = runner.invoke(cli, ["excitation", "--plan", "identification", "--freq", "3", "-o", "d"])
    assert r.exit_code == 2 and "--freq shapes a single --signal" in r.output


def test_plan_files_commands_and_refusal(runner, tmp_path):
    plan = tmp_path / "plan"
    r = _ok(runner.invoke(cli, ["excitation", "--plan", "identification", "--quick", "--fs",
                                 "2000", "-o", str(plan)]))  # fmt: skip
    doc = json.loads((plan / "plan.json").read_text())
    assert doc["piezoid"] == "excitation-plan" and doc["schema"] == 1
    assert "piezoid pipeline" in r.output and "ident_multirate.drive.csv" in r.output
    for f in doc["files"]:
        d = read_drive(plan / f["drive"])
        assert d.duration_s == pytest.approx(f["duration_s"], rel=0, abs=1e-9)
        assert f["purpose"] and f["models"] and f["role"]
    # each file's own command makes the same drive
    f = next(f for f in doc["files"] if f["signal"] == "stepped-sine")
    alone = tmp_path / "alone.csv"
    argv = shlex.split(f["command"])[1:]
    _ok(runner.invoke(cli, [*argv, "-o", str(alone)]))
    assert _rows(alone) == _rows(plan / f["drive"])
    # an existing plan is not overwritten; a limit violation writes nothing
    r = runner.invoke(cli, ["excitation", "--plan", "identification", "-o", str(plan)])
    assert r.exit_code == 1 and "exists; pass --overwrite" in r.output
    fresh = tmp_path / "fresh"
    r = runner.invoke(
        cli, ["excitation", "--plan", "identification", "--max-slew", "1e4", "-o", str(fresh)]
    )
    assert r.exit_code == 1 and "plan file ident_multirate.drive.csv:" in r.output
    assert not fresh.exists()


def test_refine_adds_dense_grid_around_the_fitted_resonance(runner, tmp_path):
    from conftest import DATASETS

    plant = tmp_path / "plant.json"
    ss = str(DATASETS / "stack-a" / "stepped_sine.csv")
    _ok(runner.invoke(cli, ["fit-plant", ss, "-o", str(plant)]))
    f_res = json.loads(plant.read_text())["resonances"][0]["freq_hz"]
    plan = tmp_path / "plan"
    args = ["excitation", "--plan", "identification", "--quick", "--refine", str(plant)]
    r = _ok(runner.invoke(cli, [*args, "-o", str(plan)]))
    doc = json.loads((plan / "plan.json").read_text())
    f0, f1, step = doc["refine"]["dense_hz"][0]
    assert f0 < f_res < f1 and step <= 0.011 * f_res
    d = read_drive(plan / "stepped_sine.drive.csv")
    grid = np.unique(d.frequency_hz[d.frequency_hz > 0])
    near = grid[(grid > 0.8 * f_res) & (grid < 1.2 * f_res)]
    assert near.size >= 30  # the quick grid alone has 1 or 2 points there
    assert "Refined around the resonances of plant.json" in r.output


def test_li2019_grid_drive(runner, tmp_path):
    out = tmp_path / "li.csv"
    _ok(runner.invoke(cli, ["excitation", "--signal", "stepped-sine", "--grid", "li2019",
                            "--low", "70", "--high", "80", "-o", str(out)]))  # fmt: skip
    d = read_drive(out)
    assert np.unique(d.frequency_hz).size == 76  # Li et al. 2019: 76 frequencies
    assert d.u.min() >= 70 - 1e-9 and d.u.max() <= 80 + 1e-9


@pytest.fixture(scope="module")
def default_plan(tmp_path_factory):
    plan = tmp_path_factory.mktemp("default") / "plan"
    _ok(CliRunner().invoke(cli, ["excitation", "--plan", "identification", "-o", str(plan)]))
    return plan


@pytest.mark.parametrize("name", ["sine_5hz", "steps"])
def test_default_plan_recorded_on_stack_a_is_the_sample_dataset(
    runner, tmp_path, default_plan, name
):
    """At 0-150 V and 5 kHz a plan file through stack-a is the committed dataset log."""
    from conftest import DATASETS

    log = tmp_path / f"{name}.csv"
    drive = default_plan / f"{name}.drive.csv"
    _ok(runner.invoke(cli, ["simulate", "--drive", str(drive), "-o", str(log)]))
    assert _rows(log) == _rows(DATASETS / "stack-a" / f"{name}.csv")


def test_info_summarises_a_drive_file_as_a_drive(runner, tmp_path):
    out = tmp_path / "d.csv"
    args = ["excitation", "--signal", "triangle", "--freq", "4", "--duration", "0.5"]
    r = runner.invoke(cli, [*args, "--low", "10", "--high", "90", "-o", str(out)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(cli, ["info", str(out), "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.output)
    drive = read_drive(out)
    assert s["kind"] == "drive" and s["n"] == drive.t.size == 2500
    # the summary is computed from the file as read back: exact
    assert s["range_v"] == [float(drive.u.min()), float(drive.u.max())]
    assert s["max_slew_v_per_s"] == max_slew(drive.u, drive.fs_hz)
    r = runner.invoke(cli, ["info", str(out)])
    assert "drive file" in r.output and "no measured output" in r.output


def test_a_log_without_the_drive_mark_still_needs_an_output(runner, tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("# recorded by hand\nt,u\n0,1\n0.001,2\n")
    r = runner.invoke(cli, ["info", str(p)])
    assert r.exit_code == 1 and "no output column found" in r.output
