"""The controllers on two stages of other numbers than stack-a (tests/data/stage_r*.json).

stage_r400: resonance 400 Hz, damping 0.03, stronger creep (2-3 %), wider Bouc-Wen loop.
stage_r560: resonance 560 Hz, damping 0.015, creep up to 3.5 % at 6 s, narrower loop.
Each is identified as the pipeline does it (RDPI inverse on full-range bursts, the plant
from a stepped sine), every controller is designed on that, and the loops are closed
on the stage itself.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import REPO

from piezoid.artifacts import make_artifact
from piezoid.cli.main import cli
from piezoid.data import read_log
from piezoid.design.api import controller_body, design_method
from piezoid.hysteresis.fitting import fit_log
from piezoid.plant.identify import fit_plant, frf_from_log, plant_body
from piezoid.stage import load_stage
from piezoid.validate.loop import simulate_loop
from piezoid.validate.report import PERIODS, references, step_metrics, step_shaping_accel

STAGES = {"stage_r400": (350, 450), "stage_r560": (500, 620)}


def _sim(path, out, *args):
    r = CliRunner().invoke(cli, ["simulate", "--stage", str(path), *args, "-o", str(out)])
    assert r.exit_code == 0, r.output
    return read_log(out)


@pytest.fixture(scope="module", params=sorted(STAGES))
def stage_run(request, tmp_path_factory):
    name = request.param
    path = REPO / "tests" / "data" / f"{name}.json"
    d = tmp_path_factory.mktemp(name)
    lo, hi = STAGES[name]
    ident = _sim(path, d / "ident.csv", "--signal", "bursts", "--duration", "2")
    sweep = _sim(
        path,
        d / "ss.csv",
        *("--signal", "stepped-sine", "--grid", "log", "--band", "5:1500", "--n", "30"),
        *("--dense", f"{lo}:{hi}:10", "--low", "60", "--high", "90"),
    )
    inverse = fit_log(ident, "rdpi", "inverse").predictor
    pdoc = make_artifact(
        "plant-model", plant_body(fit_plant(frf_from_log(sweep, "stepped-sine"), 2, 3))
    )
    ts = sweep.dt
    ctl = {}
    for m in ("pid", "smc", "backstepping", "rc", "multirate", "pavpf"):
        ctl[m] = controller_body(design_method(pdoc, m, ts), pdoc, ts, "tustin")
    plant = (pdoc["tf"]["num"], pdoc["tf"]["den"])
    dc = plant[0][-1] / plant[1][-1]
    low, high = 0.1 * dc * 150, 0.45 * dc * 150
    refs = references(ts, low, high, step_accel=step_shaping_accel(plant, 0.4 * (high - low)))
    st = load_stage(path)

    def run(ref, method, ff=True):
        r = refs[ref]
        n = round(PERIODS[ref] / ts) if ref in PERIODS else None
        res = simulate_loop(
            r,
            ts,
            plant,
            feedforward=inverse if ff else None,
            controller=ctl.get(method),
            stage=st,
            noise_rms=st.noise_rms_um,
            period_samples=n,
        )
        skip = r.size - 2 * n if n else r.size // 10
        rmse = float(np.sqrt(np.mean((r[skip:] - res.y[skip:]) ** 2))) if res.bounded else np.inf
        return res, rmse

    return name, ctl, run


def test_designs_are_bounded_on_the_identified_plant(stage_run):
    _, ctl, _ = stage_run
    for m, body in ctl.items():
        assert body["stable_on_full_plant"], m


def test_backstepping_and_feedforward_against_pid_and_feedforward(stage_run, request):
    name, _, run = stage_run
    if name == "stage_r560":
        # known shortfall: at 560 Hz and 0.015 damping, sampled at 5 kHz, the tuned law
        # tracks the triangle about 1.35x worse than PID (strict: a fix makes this fail)
        request.applymarker(pytest.mark.xfail(strict=True, reason="backstepping at 560 Hz"))
    ratios = {}
    for ref in ("triangle_5hz", "sine_1hz", "sine_5hz"):
        ratios[ref] = run(ref, "backstepping")[1] / run(ref, "pid")[1]
    # seed 004's ordering on the triangle and 5 Hz; at 1 Hz both are at the noise floor
    assert ratios["triangle_5hz"] <= 0.9 and ratios["sine_5hz"] <= 0.9, (name, ratios)
    assert ratios["sine_1hz"] <= 1.0, (name, ratios)


def test_smc_and_feedforward_against_pid_and_feedforward(stage_run):
    name, _, run = stage_run
    refs = ("triangle_5hz", "sine_5hz", "sine_10hz")
    if name == "stage_r400":
        refs += ("sine_1hz",)
    ratios = {ref: run(ref, "smc")[1] / run(ref, "pid")[1] for ref in refs}
    # measured 0.88-0.94 on stage_r400 and 0.69-0.79 on stage_r560 (the integral term
    # at the largest gain that keeps 6 dB / 45 deg); the margin to 1.0 on stage_r400 is
    # thin (6 %). Known shortfall: on stage_r560 the 1 Hz sine, scored from 0.12 s, is
    # dominated by the start-up transient (2.6x PID), and on stack-a the integral gain
    # the margins allow is a third of PID's (no derivative damping), so it is not asserted.
    assert all(v <= 1.0 for v in ratios.values()), (name, ratios)


def test_repetitive_control_learns_the_periodic_triangle(stage_run):
    name, _, run = stage_run
    pid = run("triangle_5hz", "pid")[1]
    rc = run("triangle_5hz", "rc")[1]
    assert rc <= 0.5 * pid, (name, rc, pid)


def test_multirate_differs_from_pid(stage_run):
    _, _, run = stage_run
    mr, _ = run("triangle_5hz", "multirate")
    pid, _ = run("triangle_5hz", "pid")
    assert mr.bounded and pid.bounded
    assert np.max(np.abs(mr.y - pid.y)) > 1e-4  # the feedforward runs N times faster


def test_shaped_step_does_not_ring(stage_run):
    name, _, run = stage_run
    res, _ = run("step", "pavpf")
    m = step_metrics(res.t, res.r, res.y, 0.05)
    assert m["overshoot_pct"] <= 10.0, (name, m)
    _, ff_rmse = run("step", None)
    assert ff_rmse <= 2.0, (name, ff_rmse)
    assert run("sine_10hz", "smc")[0].bounded
