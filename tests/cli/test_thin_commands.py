"""Each command parses its options, calls one API function and prints what it returns.

The API function is wrapped by a spy: the test fails if a command stops calling it (and
so grew its own fitting again), calls it twice, or hands it other option values than
the ones parsed. The spy then alters one number of the result, and the printed table
must show the altered number: the command prints the API's result, it does not compute
its own.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from piezoid import api
from piezoid.cli.main import cli

STAGE_B = Path(__file__).parents[1] / "data" / "stage_b.json"


def _run(*args: str) -> Any:
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    """Short logs of a made-up stage (tests/data/stage_b.json, not the sample stage)."""
    d = tmp_path_factory.mktemp("thin")
    st = str(STAGE_B)
    out = {"hyst": d / "two_tone.csv", "held": d / "sine.csv", "noise": d / "noise.csv"}
    _run("simulate", "--stage", st, "--signal", "two-tone", "--duration", "1", "-o", out["hyst"])
    _run("simulate", "--stage", st, "--signal", "sine", "--freq", "5", "--duration", "0.6",
         "-o", out["held"])  # fmt: skip
    _run("simulate", "--stage", st, "--signal", "noise", "--duration", "1", "--fs", "10000",
         "-o", out["noise"])  # fmt: skip
    return out


def _spy(monkeypatch, name: str, alter=None) -> list[tuple[tuple, dict]]:
    real = getattr(api, name)
    calls: list[tuple[tuple, dict]] = []

    def wrapper(*args, **kwargs):
        calls.append((args, kwargs))
        out = real(*args, **kwargs)
        return alter(out) if alter else out

    monkeypatch.setattr(api, name, wrapper)
    return calls


def test_fit_hysteresis_calls_fit_hysteresis_all_once(monkeypatch, logs, tmp_path):
    def alter(done):
        next(iter(done.values()))[0].doc["metrics"]["train"]["rmse"] = 123.456
        return done

    calls = _spy(monkeypatch, "fit_hysteresis_all", alter)
    r = _run("fit-hysteresis", logs["hyst"], "--model", "mpi", "--operators", "7",
             "--deadzones", "5", "--direction", "both", "--seed", "3", "--score-all",
             "--train-range", "0:0.8", "--validate", logs["held"], "--no-refine",
             "-o", tmp_path / "m.json")  # fmt: skip
    assert len(calls) == 1
    (log, model, direction), kw = calls[0]
    assert (model, direction, log.source) == ("mpi", "both", "two_tone.csv")
    assert kw["n_operators"] == 7 and kw["n_deadzones"] == 5 and kw["refine"] is False
    assert kw["seed"] == 3 and kw["score_all"] is True and kw["train_range"] == (0.0, 0.8)
    assert [v.source for v in kw["validate"]] == ["sine.csv"] and kw["channel"] is None
    assert kw["outputs"](None) == {
        "forward": str(tmp_path / "m.json"),
        "inverse": str(tmp_path / "m.inverse.json"),
    }
    # the table shows the API's (altered) training RMSE
    assert "    123.5 " in r.output.splitlines()[2]
    assert (tmp_path / "m.json").exists() and (tmp_path / "m.inverse.json").exists()


def test_fit_plant_calls_fit_plant_all_once(monkeypatch, logs, tmp_path):
    def alter(done):
        next(iter(done.values())).doc["dc_gain"] = 42.5
        return done

    calls = _spy(monkeypatch, "fit_plant_all", alter)
    r = _run("fit-plant", logs["noise"], "--nb", "1", "--na", "2", "--band", "5:2000",
             "--weights", "ones", "--delay", "auto", "--iter", "20", "-o",
             tmp_path / "p.json")  # fmt: skip
    assert len(calls) == 1
    (src, nb, na), kw = calls[0]
    assert (src.source, nb, na) == ("noise.csv", 1, 2)
    assert kw["band_hz"] == (5.0, 2000.0) and kw["weights"] == "ones"
    assert kw["delay"] == "auto" and kw["max_iter"] == 20 and kw["name"] == str(logs["noise"])
    assert "DC gain 42.5;" in r.output


def test_design_controller_calls_design_controller_all_once(monkeypatch, logs, tmp_path):
    plant = tmp_path / "p.json"
    api.fit_plant(logs["noise"]).save(plant)

    def alter(done):
        next(iter(done.values()))["pid"].doc["gains"]["kp"] = 7.25
        return done

    calls = _spy(monkeypatch, "design_controller_all", alter)
    r = _run("design-controller", plant, "--method", "pid", "--vmin", "-5", "--vmax", "100",
             "--ts", "2e-4", "-o", tmp_path / "c.json")  # fmt: skip
    assert len(calls) == 1
    (plants, methods), kw = calls[0]
    assert list(methods) == ["pid"] and [p.path for p in plants.values()] == [str(plant)]
    assert kw["v_range"] == (-5.0, 100.0) and kw["ts"] == 2e-4
    assert "kp 7.25" in r.output


def test_compare_hysteresis_calls_compare_hysteresis_once(monkeypatch, logs):
    def alter(doc):
        doc["models"][0]["train"]["rmse"] = 98.7
        return doc

    calls = _spy(monkeypatch, "compare_hysteresis", alter)
    r = _run("compare-hysteresis", logs["hyst"], "--models", "pi,mpi", "--epochs", "7",
             "--seed", "2", "--validate", logs["held"], "--score-all")  # fmt: skip
    assert len(calls) == 1
    (log, models, direction), kw = calls[0]
    assert (log.source, models, direction) == ("two_tone.csv", ["pi", "mpi"], "forward")
    assert kw["epochs"] == 7 and kw["seed"] == 2 and kw["score_all"] is True
    assert "   98.7 /" in r.output


def test_compensate_calls_compensate_once(monkeypatch, logs, tmp_path):
    model = tmp_path / "h.json"
    api.fit_hysteresis(logs["hyst"]).save(model)

    def alter(comp):
        comp.summary["n"] = 31337
        return comp

    calls = _spy(monkeypatch, "compensate", alter)
    r = _run("compensate", model, logs["held"], "--vmin", "1", "--vmax", "120", "--seed", "4",
             "-o", tmp_path / "ff.csv")  # fmt: skip
    assert len(calls) == 1
    (m, ref), kw = calls[0]
    assert (m, ref) == (str(model), str(logs["held"]))
    assert kw["v_range"] == (1.0, 120.0) and kw["seed"] == 4 and kw["stage"] is None
    assert "31337 samples" in r.output


def test_validate_calls_validate_once(monkeypatch, logs, tmp_path):
    plant, ctl = tmp_path / "p.json", tmp_path / "pid.json"
    pl = api.fit_plant(logs["noise"])
    pl.save(plant)
    api.design_controller(pl, method="pid").save(ctl)

    def alter(report):
        report.doc["summary"]["items"] = {"made-up item": 0.5}
        return report

    calls = _spy(monkeypatch, "validate", alter)
    r = _run("validate", "--plant", plant, "--controller", ctl, "--noise", "0.02",
             "--seed", "5", "--max-rmse", "1.0", "-o", tmp_path / "r.html")  # fmt: skip
    assert len(calls) == 1
    (plants, controllers), kw = calls[0]
    assert plants == [str(plant)] and controllers == [str(ctl)]
    assert kw["noise_rms"] == 0.02 and kw["seed"] == 5 and kw["criteria"] == {"max_rmse": 1.0}
    assert "  made-up item: 0.5" in r.output
    assert (tmp_path / "r.json").exists() and (tmp_path / "r.html").exists()


# ------------------------------------------------ simulate, excitation, predict, export-c, info


def test_simulate_calls_simulate_once(monkeypatch, tmp_path):
    def alter(made):
        made.summary["n"] = 4242
        return made

    calls = _spy(monkeypatch, "simulate", alter)
    r = _run("simulate", "--stage", STAGE_B, "--signal", "sine", "--freq", "7",
             "--duration", "0.2", "--high", "90", "--seed", "6",
             "-o", tmp_path / "s.csv")  # fmt: skip
    assert len(calls) == 1
    (stage,), kw = calls[0]
    assert stage.name == "stack-b" and kw["drive"] is None and kw["seed"] == 6
    spec = kw["signal"]
    assert (spec.name, spec.freq_hz, spec.duration_s, spec.high) == ("sine", 7.0, 0.2, 90.0)
    assert kw["command"].startswith("piezoid simulate --stage ")
    assert "4242 samples" in r.output
    assert (tmp_path / "s.csv").read_text().startswith("# " + kw["command"])


def test_simulate_api_writes_the_command_bytes(tmp_path):
    from piezoid.excitation import SignalSpec

    _run("simulate", "--stage", STAGE_B, "--signal", "two-tone", "--duration", "0.2",
         "--low", "-40", "--seed", "2", "-o", tmp_path / "cli.csv")  # fmt: skip
    first = (tmp_path / "cli.csv").read_text().splitlines()[0].removeprefix("# ")
    spec = SignalSpec(name="two-tone", fs_hz=5000.0, low=-40.0, high=150.0, duration_s=0.2)
    made = api.simulate(str(STAGE_B), signal=spec, seed=2, command=first)
    made.save(tmp_path / "api.csv")
    assert (tmp_path / "api.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    # -40 V is below the made-up stage's amplifier: the clipped samples are reported
    assert made.summary["clipped"]["PEA1"] > 0 and "clipped" in made.warnings[0]


def test_excitation_calls_excitation_once(monkeypatch, tmp_path):
    def alter(made):
        made.summary["max_slew_v_per_s"] = 1234.5
        return made

    calls = _spy(monkeypatch, "excitation", alter)
    r = _run("excitation", "--signal", "sine", "--freq", "3", "--duration", "0.5",
             "--vmin", "-10", "--vmax", "80", "--ramp", "0.05", "--rest", "5",
             "-o", tmp_path / "d.csv")  # fmt: skip
    assert len(calls) == 1
    (spec, limits), kw = calls[0]
    assert (spec.name, spec.freq_hz, spec.low, spec.high) == ("sine", 3.0, -10.0, 80.0)
    assert (limits.v_min, limits.v_max) == (-10.0, 80.0)
    assert kw["rest_v"] == 5.0 and kw["ramp_s"] == 0.05 and kw["limit"] is False
    assert "max |du/dt| 1234.5 V/s" in r.output


def test_excitation_header_and_summary_agree(tmp_path):
    """Range [V] and slew [V/s], computed once, are the same in the header and the summary."""
    from piezoid.excitation import BenchLimits, SignalSpec, max_slew

    spec = SignalSpec(name="sine", fs_hz=2000.0, low=5.0, high=60.0, duration_s=0.5, freq_hz=4)
    made = api.excitation(spec, BenchLimits(v_min=0.0, v_max=100.0), command="made here")
    s = made.summary
    u = made.columns["u_V"]
    # exact: the same float operations on the same samples
    assert s["range_v"] == [float(u.min()), float(u.max())]
    assert s["max_slew_v_per_s"] == max_slew(u, 2000.0)
    lo, hi = s["range_v"]
    assert made.comments[0] == "made here"
    header = f"u {lo:.6g} to {hi:.6g} V; max |du/dt| {s['max_slew_v_per_s']:.6g} V/s"
    assert header in made.comments[1]
    # a 55 V peak-to-peak sine at 4 Hz: slew near pi * f * span (sampled, so within 1 %)
    assert s["max_slew_v_per_s"] == pytest.approx(3.141592653589793 * 4 * 55.0, rel=1e-2)


def test_excitation_plan_calls_excitation_plan_once(monkeypatch, tmp_path):
    def alter(plan):
        plan.doc["total_duration_s"] = 99.9
        return plan

    calls = _spy(monkeypatch, "excitation_plan", alter)
    r = _run("excitation", "--plan", "identification", "--quick", "--fs", "4000",
             "--vmax", "120", "-o", tmp_path / "plan")  # fmt: skip
    assert len(calls) == 1
    (limits,), kw = calls[0]
    assert limits.v_max == 120.0 and kw["fs"] == 4000.0 and kw["quick"] is True
    assert kw["refine"] is None and kw["rest_v"] == 0.0
    assert "99.9 s of drive in total at 4000 Hz" in r.output
    assert (tmp_path / "plan" / "plan.json").exists()


def test_predict_calls_predict_once(monkeypatch, logs, tmp_path):
    model = tmp_path / "h.json"
    api.fit_hysteresis(logs["hyst"]).save(model)

    def alter(made):
        made.summary["metrics"]["rmse"] = 0.0123
        return made

    calls = _spy(monkeypatch, "predict", alter)
    r = _run("predict", model, logs["held"], "--history", logs["hyst"], "--initial",
             "periodic", "--score-all", "-o", tmp_path / "p.csv")  # fmt: skip
    assert len(calls) == 1
    (m, lg), kw = calls[0]
    assert (m, lg) == (str(model), str(logs["held"])) and kw["history"] == str(logs["hyst"])
    assert kw["initial"] == "periodic" and kw["score_all"] is True and kw["direction"] is None
    assert "RMSE 0.0123 um" in r.output


def test_export_c_calls_export_c_once(monkeypatch, logs, tmp_path):
    ctl = tmp_path / "pid.json"
    api.design_controller(api.fit_plant(logs["noise"]), method="pid").save(ctl)

    def alter(made):
        made.precision = "made-up precision"
        return made

    calls = _spy(monkeypatch, "export_c", alter)
    r = _run("export-c", ctl, "--float", "-o", tmp_path / "c")  # fmt: skip
    assert len(calls) == 1
    (ctls, hyst), kw = calls[0]
    assert list(ctls) == [str(ctl)] and list(hyst) == []
    assert kw["single"] is True and kw["channel_all"] is False
    assert "(made-up precision)" in r.output
    assert (tmp_path / "c" / "piezoid_ctl.c").exists()


def test_info_calls_info_once(monkeypatch, logs):
    def alter(summary):
        summary["n"] = 777
        return summary

    calls = _spy(monkeypatch, "info", alter)
    r = _run("info", logs["held"])
    assert len(calls) == 1 and calls[0][0] == (str(logs["held"]),)
    assert r.output.startswith(f"{logs['held']}: 777 samples")


def test_excitation_computes_the_slew_once_per_drive(monkeypatch, tmp_path):
    import piezoid.excitation as exc

    real, calls = exc.max_slew, []
    monkeypatch.setattr(exc, "max_slew", lambda u, fs: calls.append(fs) or real(u, fs))
    _run("excitation", "--signal", "two-tone", "--duration", "0.3", "-o", tmp_path / "d.csv")
    assert calls == [5000.0]  # one drive, one slew for both its header and its summary


def test_convert_calls_convert_once(monkeypatch, logs, tmp_path):
    def alter(made):
        made.summary["n"] = 555
        return made

    calls = _spy(monkeypatch, "convert", alter)
    r = _run("convert", logs["held"], "-o", tmp_path / "c.csv")
    assert len(calls) == 1 and calls[0][0] == (str(logs["held"]),)
    assert r.output.startswith(f"wrote {tmp_path / 'c.csv'}: 555 samples at 5000 Hz")
    assert (tmp_path / "c.csv").read_text().startswith("# converted by piezoid from sine.csv")
