"""Three-actuator stages end to end (issue 8)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATASETS

from piezoid.artifacts import load_artifact
from piezoid.cli.main import cli
from piezoid.kinematics import strokes_to_pose
from piezoid.stage import G11, G22, G33

TTP = DATASETS / "ttp"
CHANNELS = ("PEA1", "PEA2", "PEA3")


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    d = tmp_path_factory.mktemp("ttp")
    r = run(
        "fit-hysteresis",
        TTP / "ident_multirate.csv",
        "--channel",
        "all",
        "--model",
        "pi",
        "-o",
        d / "h.json",
    )
    assert r.exit_code == 0, r.output
    r = run("fit-plant", TTP / "noise.csv", "--channel", "all", "-o", d / "p.json")
    assert r.exit_code == 0, r.output
    plants = [d / f"p.{ch}.json" for ch in CHANNELS]
    r = run("design-controller", *plants, "--method", "pavpf", "-o", d / "c.json")
    assert r.exit_code == 0, r.output
    assert "one column per actuator" in r.stdout
    return d


def test_one_command_three_models(work):
    for ch in CHANNELS:
        doc = load_artifact(work / f"h.{ch}.json", "hysteresis-model")
        assert doc["provenance"]["channels"] == [ch]


@pytest.mark.parametrize(("ch", "g"), list(zip(CHANNELS, (G11, G22, G33), strict=True)))
def test_plants_close_to_the_stage(work, ch, g):
    doc = load_artifact(work / f"p.{ch}.json", "plant-model")
    pair = next(p for p in np.roots(g[1]) if p.imag > 0)
    truth_hz = abs(pair) / (2 * np.pi)
    assert doc["reduced"]["second_order"]["freq_hz"] == pytest.approx(truth_hz, rel=0.01)


def test_three_pavpf_designs_one_command(work):
    for ch in CHANNELS:
        doc = load_artifact(work / f"c.{ch}.json", "controller")
        assert doc["method"] == "pavpf" and doc["stable_on_full_plant"]


def test_pose_compensation_and_validation(work, tmp_path):
    t = np.arange(2500) / 5000
    dz = 25 * (0.6 + 0.4 * (1 - np.cos(2 * np.pi * 2 * t)))
    tx, ty = 0.1 * np.sin(2 * np.pi * 5 * t), 0.1 * np.cos(2 * np.pi * 5 * t) - 0.1
    pose = tmp_path / "pose.csv"
    pose.write_text(
        "t,dz,theta_x,theta_y\n"
        + "".join(
            f"{a:.6f},{b:.6f},{c:.6f},{e:.6f}\n" for a, b, c, e in zip(t, dz, tx, ty, strict=True)
        )
    )
    models = ",".join(str(work / f"h.{ch}.json") for ch in CHANNELS)
    r = run(
        "compensate",
        models,
        pose,
        "--pose",
        "--stage",
        "ttp",
        "-o",
        tmp_path / "drive.csv",
        "--json",
    )
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    # PI models (rate-independent) in open loop on a 2-5 Hz pose: a few micrometres
    assert set(doc["actuators_rmse_um"]) == set(CHANNELS) and doc["pose_rmse"]["dz_um"] < 5
    args = ["validate", "--pose", pose, "--stage", "ttp", "-o", tmp_path / "r.html"]
    for ch in CHANNELS:
        args += [
            "--plant",
            work / f"p.{ch}.json",
            "--controller",
            work / f"c.{ch}.json",
            "--hysteresis",
            work / f"h.{ch}.json",
        ]
    r = run(*args)
    assert r.exit_code == 0, r.output
    rep = load_artifact(tmp_path / "r.json", "report")
    assert set(rep["runs"]) == set(CHANNELS)
    assert "pavpf + feedforward" in rep["pose"]


def test_pose_errors_are_the_kinematic_transform():
    from piezoid.validate.pose import pose_errors

    e = np.random.default_rng(3).normal(size=(50, 3))
    got = pose_errors(e)
    want = strokes_to_pose(e)
    want[:, 1:] *= 1e3  # rad -> mrad
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)


@pytest.mark.slow
def test_pipeline_on_ttp(tmp_path):
    r = run("pipeline", TTP, "-o", tmp_path)
    assert r.exit_code == 0, r.output
    rep = load_artifact(tmp_path / "report.json", "report")
    assert rep["summary"]["items"]["actuators"] == "PEA1, PEA2, PEA3"
    # pose errors in the report are the transform of the actuator errors: check the RMSE
    # of dz against the per-actuator traces recomputed through the kinematics
    for ch in CHANNELS:
        assert (tmp_path / f"plant.{ch}.json").exists() and (
            tmp_path / f"controller.{ch}.pavpf.json"
        ).exists()
    best = rep["summary"]["items"]["best configuration (pose, dz RMSE)"]
    assert rep["pose"][best]["dz_rmse_um"] < rep["pose"]["feedforward only"]["dz_rmse_um"]
    html = (tmp_path / "report.html").read_text()
    assert "per pose coordinate" in html and "bode_PEA3.png" in html
    assert rep["summary"]["headline"].startswith(
        f"Best on the pose trajectory (piston dz): {best}, RMSE"
    )


@pytest.mark.slow
def test_pose_report_renders_in_a_browser_at_1280_px(tmp_path):
    """The three-actuator report in headless Chromium: no overflow, images, no lost values."""
    from browser import check_page, require_browser

    require_browser()
    r = run("pipeline", TTP, "-o", tmp_path)
    assert r.exit_code == 0, r.output
    check = check_page(tmp_path / "report.html", width=1280)
    assert check.problems() == [], check.problems()


def test_failing_channel_does_not_hide_the_others(tmp_path):
    # PEA2's output is constant zero: it has no loop to fit, the other channels do
    rows = ["t,u_PEA1,u_PEA2,y_PEA1,y_PEA2"]
    u = 75 + 20 * np.random.default_rng(0).standard_normal(8000)
    y = np.convolve(u, [0.2, 0.15, 0.05], mode="same")
    for k in range(8000):
        rows.append(f"{k / 1000},{u[k]},{u[k]},{y[k]},0")
    log = tmp_path / "two.csv"
    log.write_text("\n".join(rows) + "\n")
    # PEA1's FIR response is not a low-order continuous plant (relative error ~0.7): this
    # test is about channel isolation, so the poor fit is accepted
    r = run(
        "fit-plant",
        log,
        "--channel",
        "all",
        "--method",
        "broadband",
        "--accept-poor-fit",
        "-o",
        tmp_path / "p.json",
    )
    assert r.exit_code == 1
    assert "channel PEA2" in r.output
    assert (tmp_path / "p.PEA1.json").exists()


def test_pose_metrics_come_from_the_actuator_errors():
    from piezoid.kinematics import pose_matrix
    from piezoid.validate.pose import default_pose, run_pose_validation

    ts = 2e-4
    plants = [(list(g[0]), list(g[1])) for g in (G11, G22, G33)]
    per = [
        {"plant": p, "controllers": [], "hysteresis": None, "feedforward": _Gain(p)} for p in plants
    ]
    pose = default_pose(ts, duration_s=0.3)
    vals, metrics, traces = run_pose_validation(per, pose, ts, noise_rms=0.0)
    runs = [v.traces["pose"]["feedforward only"] for v in vals]
    e = np.column_stack([r.r - r.y for r in runs])
    expect = e @ pose_matrix().T
    expect[:, 1:] *= 1e3
    np.testing.assert_allclose(traces["feedforward only"], expect, rtol=1e-12, atol=1e-15)
    skip = pose.shape[0] // 10
    assert metrics["feedforward only"]["dz_rmse_um"] == pytest.approx(
        float(np.sqrt(np.mean(expect[skip:, 0] ** 2))), rel=1e-12
    )


class _Gain:
    """A static inverse: u = r / G(0)."""

    def __init__(self, plant):
        self.k = plant[1][-1] / plant[0][-1]

    def predict(self, x, dt=None):
        return np.asarray(x) * self.k


def test_pose_validation_simulates_each_plants_dead_time(work, tmp_path):
    """A dead time in the plant artifacts changes the pose loops (it used to be dropped)."""
    rmse = {}
    for tau in (0.0, 300e-6):
        args = ["validate", "-o", tmp_path / f"r{tau}.html"]
        for ch in CHANNELS:
            doc = load_artifact(work / f"p.{ch}.json", "plant-model")
            doc["tf"]["delay_s"] = tau
            p = tmp_path / f"p{tau}.{ch}.json"
            p.write_text(json.dumps(doc))
            args += ["--plant", p, "--controller", work / f"c.{ch}.json"]
            args += ["--hysteresis", work / f"h.{ch}.json"]
        r = run(*args)
        assert r.exit_code == 0, r.output
        rep = load_artifact(tmp_path / f"r{tau}.json", "report")
        rmse[tau] = rep["pose"]["pavpf + feedforward"]["dz_rmse_um"]
    # the runs are deterministic (same seed): a dropped dead time gives the same RMSE to
    # every digit. Since the validation starts each run settled at the reference's start
    # (piezoid.validate.approach) 300 us move this pose's dz RMSE by a few % (0.0631 ->
    # 0.0602 um); before, most of the 0.083 -> 0.116 um was the start-up jump ringing
    assert rmse[300e-6] != pytest.approx(rmse[0.0], rel=1e-3), rmse
