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


def test_backstepping_and_feedforward_against_pid_and_feedforward(stage_run):
    name, _, run = stage_run
    ratios = {}
    for ref in ("triangle_5hz", "sine_1hz", "sine_5hz"):
        ratios[ref] = run(ref, "backstepping")[1] / run(ref, "pid")[1]
    # del Rio et al., Micromachines 2025, Table 6's ordering: backstepping + the inverse model
    # well below PID + it. Measured 0.26-0.49 on stage_r400 and 0.11-0.31 on stage_r560
    # (the disturbance observer on the full plant; before it 0.68-0.95 and 1.3-1.55)
    assert all(v <= 0.9 for v in ratios.values()), (name, ratios)


def test_smc_and_feedforward_against_pid_and_feedforward(stage_run):
    name, _, run = stage_run
    refs = ("triangle_5hz", "sine_1hz", "sine_5hz", "sine_10hz")
    ratios = {ref: run(ref, "smc")[1] / run(ref, "pid")[1] for ref in refs}
    # the integral sliding surface on the second-order model with the observer: measured
    # 0.19-0.55 on stage_r400 and 0.07-0.22 on stage_r560 (the first-order law of the
    # PI + ISMC paper had 0.88-0.94 and, on stage_r560's 1 Hz sine, 2.6)
    assert all(v <= 1.0 for v in ratios.values()), (name, ratios)


def test_model_based_laws_survive_a_resonance_error(stage_run):
    """The laws invert the identified resonance; 10 % off it they still track (no limit cycle)."""
    from piezoid.design.discrete_plant import DiscretePlant
    from piezoid.design.tracking import _run, _setup, shifted_resonance

    name, ctl, _ = stage_run
    for m in ("smc", "backstepping"):
        fp = ctl[m]["extra"]["full_plant"]
        full = (fp["num"], fp["den"])
        ts = ctl[m]["discrete"]["ts"]
        plant, _, t, r = _setup(full, ts, (0.0, 150.0), 0.4)
        rms = {}
        for f in (0.9, 1.0, 1.1):
            true = DiscretePlant.from_tf(*shifted_resonance(full, f), ts)
            ys = _run(ctl[m], plant, ts, (0.0, 150.0), r, 1.0, true=true)
            rms[f] = float(np.sqrt(np.mean((r - ys)[t >= 0.2] ** 2)))
        # within 1.5x of the nominal figure (backstepping on stage_r560 was 14x at +10 %,
        # a limit cycle of its switching term, before the tuning tracked through it)
        assert max(rms[0.9], rms[1.1]) <= 1.5 * rms[1.0], (name, m, rms)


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


def test_inverse_error_bends_faster_than_the_hysteresis(stage_run):
    """The finding of the report's sliding-mode table holds on these stages too.

    On the 5 Hz sine SMC's max error is larger with the inverse than without it (measured
    1.98 against 0.64 % of the amplitude on stage_r400, 1.81 against 0.23 % on stage_r560),
    and the disturbance the observer removes bends faster with it (curvature ratio
    measured 5.4 and 5.2).
    """
    from piezoid.validate.report import smc_inverse_diagnosis

    name, ctl, run = stage_run
    a, _ = run("sine_5hz", "smc", ff=False)
    b, _ = run("sine_5hz", "smc")
    fp = ctl["smc"]["extra"]["full_plant"]
    dc = fp["num"][-1] / fp["den"][-1]
    ts = ctl["smc"]["discrete"]["ts"]
    traces = {"sine_5hz": {"smc": a, "smc + feedforward": b}}
    diag = smc_inverse_diagnosis(traces, ts, dc, ctl["smc"])["sines"]["sine_5hz"]
    skip = a.r.size - 2 * round(PERIODS["sine_5hz"] / ts)
    e_max = {k: np.max(np.abs(v.r - v.y)[skip:]) for k, v in (("smc", a), ("smc+ff", b))}
    assert e_max["smc+ff"] > e_max["smc"], (name, e_max)
    assert diag["ratio"] > 2.0, (name, diag)
