"""Designs checked on measured FRFs: dead time, a near-cancelled pair, sparse points (issue 25)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from frf_shapes import DELAY_S, TS, nanopositioner_frf, sparse_frf, write_frf_csv

from piezoid.design.api import controller_body, design_method, loop_check
from piezoid.design.common import Design, discrete_stable
from piezoid.design.measured import MeasuredLoop
from piezoid.design.sampled import ModelLoop, plant_response
from piezoid.errors import FitError
from piezoid.plant.frf import FRF
from piezoid.plant.identify import fit_plant, plant_body
from piezoid.plant.reduce import second_order

#: Margins agree with python-control's on the same sampled loop to this [dB, deg]
#: (python-control reads its own frequency grid; ours interpolates on a denser one).
MARGIN_ATOL = 0.05


@pytest.fixture(scope="module")
def issue_plant() -> dict:
    """The issue-shaped FRF fitted as the issue did: (2, 3), --delay auto, --band 0:2000."""
    f, h = nanopositioner_frf()
    full = FRF(f, h)
    pf = fit_plant(full.band(None, 2000.0), 2, 3, delay="auto", full=full)
    doc = json.loads(json.dumps(plant_body(pf), default=lambda a: np.asarray(a).tolist()))
    doc["provenance"] = {"dt_s": TS}
    return doc


def _pid_plant() -> tuple[list[float], list[float]]:
    w = 2 * np.pi * 300.0
    return [0.5 * w * w], [1.0, 2 * 0.05 * w, w * w]


def test_sampled_margins_match_python_control() -> None:
    """The grid margins of a sampled, delayed loop equal python-control's exact ones."""
    import control

    num, den = _pid_plant()
    ts, tau = 1e-4, 2e-4  # two whole samples: z^-2, built independently below
    blocks = {"C": ([0.03, 60.0], [1.0, 0.0])}  # PI: 0.03 + 60/s
    ml = ModelLoop((num, den), tau, ts)
    fig = ml.figures("unity", blocks, "tustin")
    g = control.sample_system(control.tf(num, den), ts, "zoh") * control.tf([1], [1, 0, 0], ts)
    c = control.sample_system(control.tf(*blocks["C"]), ts, "tustin")
    gm, pm, *_ = control.stability_margins(g * c, method="frd")
    assert fig.gain_margin_db == pytest.approx(20 * np.log10(gm), abs=MARGIN_ATOL)
    assert fig.phase_margin_deg == pytest.approx(pm, abs=MARGIN_ATOL)
    d = Design("pid", {}, blocks, "unity", (num, den))
    assert fig.stable == discrete_stable(d, (num, den), ts, "tustin", tau)


def test_nyquist_count_flags_an_unstable_loop() -> None:
    """Too much gain: the encirclement count finds the closed-loop poles outside |z| = 1."""
    num, den = _pid_plant()
    ts, tau = 1e-4, 2.5e-4
    blocks = {"C": ([3.0, 3000.0], [1.0, 0.0])}
    fig = ModelLoop((num, den), tau, ts).figures("unity", blocks, "tustin")
    d = Design("pid", {}, blocks, "unity", (num, den))
    assert not discrete_stable(d, (num, den), ts, "tustin", tau)
    assert not fig.stable and fig.unstable_poles >= 1 and fig.gain_margin_db < 0


def test_measured_points_of_the_model_itself_give_the_model_margins() -> None:
    """An FRF that is the model (hold and delay added by the check) reads the model's margins."""
    num, den = _pid_plant()
    ts, tau = 1e-4, 2.5e-4
    blocks = {"C": ([0.05, 100.0], [1.0, 0.0])}
    f = np.geomspace(1.0, 4000.0, 400)
    s = 2j * np.pi * f
    h = np.polyval(num, s) / np.polyval(den, s)
    meas = MeasuredLoop((num, den), tau, f, h, ts, carries="none").check("unity", blocks, "tustin")
    model = ModelLoop((num, den), tau, ts).figures("unity", blocks, "tustin")
    # the ZOH-sampled plant differs from hold x continuous by aliasing only: small here
    assert meas.figures.gain_margin_db == pytest.approx(model.gain_margin_db, abs=0.3)
    assert meas.figures.phase_margin_deg == pytest.approx(model.phase_margin_deg, abs=1.0)
    assert meas.added_delay_s == tau
    # the same points taken as already carrying hold and delay read a better loop
    both = MeasuredLoop((num, den), tau, f, h, ts, carries="both").check("unity", blocks, "tustin")
    assert both.figures.gain_margin_db > meas.figures.gain_margin_db + 0.5
    assert both.figures.stable and meas.figures.stable


def test_sparse_points_near_a_crossover_say_the_margin_is_interpolated() -> None:
    """Few points around the resonance: the phase jumps > 30 deg and the note bounds the margin."""
    f, h = sparse_frf()
    full = FRF(f, h)
    pf = fit_plant(full.band(None, 2000.0), 2, 3, delay="auto", full=full)
    num, den = pf.fit.num, pf.fit.den
    # a PI whose crossover sits on the resonance's flank
    blocks = {"C": ([0.3, 2000.0], [1.0, 0.0])}
    chk = MeasuredLoop((num, den), pf.fit.delay_s, f, h, TS).check("unity", blocks, "tustin")
    assert chk.notes and "interpolated" in " ".join(chk.notes)
    key = next(iter(chk.bounds))
    lo, hi = chk.bounds[key]
    assert lo <= getattr(chk.figures, key) <= hi and hi - lo > 0
    dense = nanopositioner_frf(3000, noise=0.0)
    fine = MeasuredLoop((num, den), pf.fit.delay_s, *dense, TS).check("unity", blocks, "tustin")
    assert "interpolated" not in " ".join(fine.notes)
    # the dense truth lies within the bounds the sparse points gave
    assert lo - 1.0 <= getattr(fine.figures, key) <= hi + 1.0


def test_pavpf_no_longer_claims_stability_falsely(issue_plant: dict) -> None:
    """The issue's case: the default omega_b either meets the margins on the delayed,
    sampled loop and on the data, or is refused with the feasible range named."""
    try:
        d = design_method(issue_plant, "pavpf", TS)
    except FitError as exc:
        msg = str(exc)
        assert "omega_b" in msg and "GM >= 6 dB" in msg and "--wb" in msg
        assert "207" in msg or "20" in msg  # names the delay it checked with
        return
    body = controller_body(d, issue_plant, TS, "tustin")
    assert body["stable_on_full_plant"] is True
    assert body["margins"]["pass"] is True
    assert "stable on the full plant" in d.notes[0]


def test_pavpf_given_wb_refused_with_the_range(issue_plant: dict) -> None:
    """A user's omega_b that fails the margins carries the range that meets them."""
    wm = second_order(issue_plant["tf"]["num"], issue_plant["tf"]["den"])["omega_m"]
    d = design_method(issue_plant, "pavpf", TS, omega_b=wm)
    body = controller_body(d, issue_plant, TS, "tustin")
    assert body["margins"]["pass"] is False
    assert "omega_b" in body["margins"]["feasible"]
    # the note never says stable on the full plant when the artifact says otherwise
    if body["stable_on_full_plant"] is False:
        assert not any("stable on the full plant" in n for n in body["notes"])


def test_pid_with_delay_holds_on_the_measured_points(issue_plant: dict) -> None:
    """The PID's promise (GM >= 6 dB, PM >= 45 deg) holds on the measured FRF."""
    d = design_method(issue_plant, "pid", TS)
    body = controller_body(d, issue_plant, TS, "tustin")
    meas = body["predicted"]["measured"]
    assert meas["n_points"] == 302  # the whole measured range, not only the fitted band
    assert meas["stable"] is True
    assert meas["gain_margin_db"] is None or meas["gain_margin_db"] >= 6.0
    assert meas["phase_margin_deg"] >= 45.0
    assert body["predicted"]["full"]["sampled"]["gain_margin_db"] >= 6.0
    assert body["margins"]["pass"] is True
    assert f"{1e6 * issue_plant['tf']['delay_s']:.4g} µs delay" in d.notes[0]


def test_pid_without_the_check_fails_on_the_data(issue_plant: dict) -> None:
    """The old tuning (continuous, delay-free margins) falls short on the measured points:
    the check is what makes the test above pass."""
    from piezoid.design.pid import design_pid

    full = (issue_plant["tf"]["num"], issue_plant["tf"]["den"])
    d = design_pid(full, TS, omega_m=2 * np.pi * 660.0)
    v = loop_check(issue_plant, TS).verdict(d)
    assert not v.ok


def test_delay_moves_the_sampled_plant_phase() -> None:
    """plant_response carries the dead time exactly: the phase lags by ωτ (mod 360)."""
    num, den = _pid_plant()
    w = np.array([2 * np.pi * 50.0])
    ts = 1e-4
    a = plant_response(num, den, ts, 0.0, w)
    b = plant_response(num, den, ts, 3e-4, w)
    lag = np.angle(a / b)
    # 3 whole samples: exact
    assert lag[0] == pytest.approx(w[0] * 3e-4, rel=1e-9, abs=1e-12)


def test_cli_design_shows_both(tmp_path, issue_plant) -> None:
    """design-controller --frf prints the model's and the measured figures, stores both, and
    refuses a --wb short of the margins naming the option."""
    from click.testing import CliRunner

    from piezoid.artifacts import make_artifact, save_artifact
    from piezoid.cli.main import cli

    doc = make_artifact("plant-model", issue_plant, provenance={"dt_s": TS})
    plant = tmp_path / "plant.json"
    save_artifact(plant, doc)
    frf_file = write_frf_csv(tmp_path / "frf.csv", *nanopositioner_frf(seed=7))
    out = tmp_path / "pid.json"
    r = CliRunner().invoke(
        cli,
        ["design-controller", str(plant), "--method", "pid", "--ts", str(TS), "--frf",
         str(frf_file), "-o", str(out)],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "sampled model" in r.output and "measured FRF" in r.output
    body = json.loads(out.read_text())
    assert body["predicted"]["measured"]["n_points"] == 302
    assert body["margins"]["pass"] is True
    r = CliRunner().invoke(
        cli,
        ["design-controller", str(plant), "--method", "pavpf", "--ts", str(TS), "--wb", "4100",
         "-o", str(tmp_path / "x.json")],
    )  # fmt: skip
    assert r.exit_code == 1 and "short of the margins" in r.output and "--wb" in r.output
    assert not (tmp_path / "x.json").exists()


def test_fixture_delay_is_fitted() -> None:
    """The fixture's dead time is found by --delay auto (the checks rely on it)."""
    f, h = nanopositioner_frf()
    full = FRF(f, h)
    pf = fit_plant(full.band(None, 2000.0), 2, 3, delay="auto", full=full)
    assert pf.fit.delay_s == pytest.approx(DELAY_S, rel=0.1)


def test_validate_tabulates_model_and_measured_margins(issue_plant: dict) -> None:
    """validate's margin rows: both loops per linear design; --frf replaces the plant's points."""
    from piezoid.validate.run import _margin_table, design_margins

    d = design_method(issue_plant, "pid", TS)
    body = controller_body(d, issue_plant, TS, "tustin")
    ctl = json.loads(json.dumps({**body, "loop": d.loop}, default=float))
    rows = design_margins(issue_plant, [ctl], TS)
    assert rows[0]["model"]["gain_margin_db"] == pytest.approx(
        body["predicted"]["full"]["sampled"]["gain_margin_db"], abs=1e-9
    )
    assert rows[0]["measured"]["n_points"] == 302 and rows[0]["pass"] is True
    table = _margin_table(rows)
    assert table["headers"][4] == "GM measured [dB]" and table["rows"][0][0] == "pid"
    # the same design judged on a response with 150 µs more delay than the plant's
    f, h = nanopositioner_frf(delay_s=DELAY_S + 150e-6)
    worse = design_margins(issue_plant, [ctl], TS, frf=(f, h))
    assert worse[0]["measured"]["phase_margin_deg"] < rows[0]["measured"]["phase_margin_deg"]


def test_validate_prints_both_margins(capsys) -> None:
    """The validate command's lines: model | measured, with the interpolation note."""
    from piezoid.cli.validate import _margin_lines

    fig = {"gain_margin_db": 6.5, "phase_margin_deg": 45.9, "sensitivity_peak_db": 8.9}
    meas = {**fig, "gain_margin_db": None, "stable": True, "notes": ["phase margin 45 deg at "
            "208.7 Hz is interpolated"]}  # fmt: skip
    _margin_lines([{"method": "pid", "model": fig, "measured": meas, "pass": True}])
    out = capsys.readouterr().out
    assert "pid" in out and "GM 6.5 dB" in out and "| GM inf dB" in out and "interpolated" in out


def test_type1_pi_gain_search_uses_the_delay() -> None:
    """The walking stage's PI bisection reads its margins on the sampled loop with the delay:
    a dead time of two samples lowers the largest kp that keeps them."""
    from walking_cases import EQ11, SENSOR_HZ, V_RANGE
    from walking_cases import TS as WTS

    from piezoid.design.pid import _figures_z, _plant_and_filter_z, design_pid_type1

    plain = design_pid_type1(EQ11, WTS, v_range=V_RANGE, sensor_hz=SENSOR_HZ)
    late = design_pid_type1(EQ11, WTS, v_range=V_RANGE, sensor_hz=SENSOR_HZ, delay_s=2 * WTS)
    assert late.gains["kp"] < 0.95 * plain.gains["kp"]
    # the plain gains, run with the delay, fall short of the margins the search promised
    gh = _plant_and_filter_z(*EQ11, WTS, SENSOR_HZ, 2 * WTS)
    f = _figures_z(gh, plain.gains["kp"], plain.gains["ki"], WTS)
    assert f["gain_margin_db"] < 10.0 or f["phase_margin_deg"] < 50.0
