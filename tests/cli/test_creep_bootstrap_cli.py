"""--creep, --bootstrap and --bootstrap-plant through the real command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATASETS

from piezoid.artifacts import load_artifact
from piezoid.cli.main import cli
from piezoid.hysteresis.creep import CreepBank
from piezoid.hysteresis.fitting import model_from_artifact
from piezoid.hysteresis.pi import PIModel, equal_thresholds
from piezoid.signals import bursts, time_vector, two_tone

STACK = DATASETS / "stack-a"
DT = 1e-3


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def _write(path: Path, u: np.ndarray, seed: int = 0) -> Path:
    """A log of a PI + creep stage (not stack-a: other weights, lags, sample rate)."""
    r = equal_thresholds(u, 8)
    w = np.array([0.5, 0.1, 0.08, 0.06, 0.05, 0.04, 0.03, 0.02])
    truth = PIModel(
        r, w, np.zeros(8), 0.0, 1.0, CreepBank(np.array([0.05, 0.6]), np.array([0.01, 0.04]))
    )
    y = truth.predict(u, DT) + 0.01 * np.random.default_rng(seed).standard_normal(u.size)
    t = np.arange(u.size) * DT
    rows = "\n".join(f"{a:.6f},{b:.9g},{c:.9g}" for a, b, c in zip(t, u, y, strict=True))
    path.write_text("t,u,y\n" + rows + "\n")
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    slow = _write(d / "slow.csv", two_tone(time_vector(6.0, 1 / DT), 50.0, 20.0))
    fast = _write(d / "fast.csv", bursts(time_vector(3.0, 1 / DT), [40.0, 90.0], 100.0, 0.0))
    return slow, fast


def test_creep_and_bootstrap_in_the_artifact(logs, tmp_path):
    slow, _ = logs
    out = tmp_path / "pi.json"
    args = ["fit-hysteresis", slow, "--creep", "auto", "--bootstrap", "30", "--seed", "2"]
    r = run(*args, "-o", out, "--direction", "both")
    assert r.exit_code == 0, r.output
    doc = load_artifact(out, "hysteresis-model")
    creep = doc["params"]["creep"]
    assert len(creep["weights"]) == len(creep["time_constants_s"]) >= 3
    assert creep["dominant_time_constant_s"] == pytest.approx(0.6, rel=0.3)
    unc = doc["uncertainty"]
    assert unc["n"] == 30 and unc["level"] == 0.9 and unc["seed"] == 2
    assert len(unc["params"]["weights"]["low"]) == len(doc["params"]["weights"])
    assert len(unc["params"]["creep.weights"]["high"]) == len(creep["weights"])
    assert "90 % bootstrap intervals" in r.output and "creep:" in r.output
    # the inverse artifact serves the exact inverse with creep
    inv = load_artifact(tmp_path / "pi.inverse.json", "hysteresis-model")
    assert inv["uncertainty"] == unc  # the same forward parameters in both artifacts
    fwd = model_from_artifact(doc, "forward")
    u = two_tone(time_vector(2.0, 1 / DT), 50.0, 15.0)
    back = model_from_artifact(inv, "inverse").predict(fwd.predict(u, DT), DT)
    np.testing.assert_allclose(back, u, rtol=0, atol=1e-9)  # exact inverse, rounding only
    # same seed, same artifact numbers
    out2 = tmp_path / "pi2.json"
    assert run(*args, "-o", out2).exit_code == 0
    assert load_artifact(out2, "hysteresis-model")["uncertainty"] == unc


def test_fast_bursts_warn_about_creep(logs, tmp_path):
    _, fast = logs
    r = CliRunner().invoke(
        cli, ["fit-hysteresis", str(fast), "--creep", "auto", "-o", str(tmp_path / "f.json")]
    )
    assert r.exit_code == 0, r.output
    assert "not identifiable" in r.stderr and "two-tone" in r.stderr
    assert "creep" not in load_artifact(tmp_path / "f.json", "hysteresis-model")["params"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--creep", "fast"], "none, auto or a count"),
        (["--bootstrap", "-3"], "--bootstrap"),
        (["--level", "1.2"], "--level"),
        (["--model", "tdnn", "--creep", "auto"], "tdnn"),
    ],
)
def test_bad_options_are_refused(logs, tmp_path, args, needle):
    slow, _ = logs
    out = tmp_path / "x.json"
    r = run("fit-hysteresis", slow, *args, "-o", out)
    assert r.exit_code in (1, 2), r.output
    assert needle in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_compare_with_and_without_creep(logs):
    slow, _ = logs
    r = run("compare-hysteresis", slow, "--models", "pi,rdpi", "--creep", "auto", "--json")
    assert r.exit_code == 0, r.output
    rows = {row["model"]: row for row in json.loads(r.stdout)["models"]}
    assert set(rows) == {"pi", "pi+creep", "rdpi", "rdpi+creep"}
    assert rows["pi+creep"]["train"]["rmse"] < 0.5 * rows["pi"]["train"]["rmse"]


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    out = tmp_path_factory.mktemp("p") / "plant.json"
    r = run("fit-plant", STACK / "stepped_sine.csv", "--bootstrap", "12", "--seed", "1", "-o", out)
    assert r.exit_code == 0, r.output
    return out


def test_plant_bootstrap_intervals(plant):
    doc = load_artifact(plant, "plant-model")
    unc = doc["uncertainty"]
    assert unc["method"] == "frf-residual-bootstrap" and unc["n"] == 12
    assert len(unc["replicates"]) == 12 - unc["n_failed"]
    f_lo = unc["params"]["resonances.freq_hz"]["low"][0]
    f_hi = unc["params"]["resonances.freq_hz"]["high"][0]
    assert f_lo <= doc["resonances"][0]["freq_hz"] <= f_hi
    lo, hi = unc["params"]["dc_gain"]["low"], unc["params"]["dc_gain"]["high"]
    assert lo <= doc["dc_gain"] <= hi


def test_design_on_bootstrap_plants(plant, tmp_path):
    out = tmp_path / "c.json"
    r = run("design-controller", plant, "--method", "pavpf", "--bootstrap-plant", "-o", out)
    assert r.exit_code == 0, r.output
    unc = load_artifact(out, "controller")["uncertainty"]
    assert unc["method"] == "plant-bootstrap" and unc["n"] >= 10
    gains = load_artifact(out, "controller")["gains"]
    kt = unc["params"]["gains.kt"]
    assert kt["low"] <= kt["high"] and kt["low"] > 0 and gains["kt"] > 0
    assert "bandwidth_hz" in unc["params"] and "bootstrap plants" in r.output


def test_bootstrap_plant_needs_replicates(tmp_path):
    plain = tmp_path / "plain.json"
    assert run("fit-plant", STACK / "stepped_sine.csv", "-o", plain).exit_code == 0
    out = tmp_path / "c.json"
    r = run("design-controller", plain, "--bootstrap-plant", "-o", out)
    assert r.exit_code == 1 and "fit-plant --bootstrap" in r.output
    assert not out.exists()


def test_plant_bootstrap_with_a_fitted_delay(tmp_path):
    out = tmp_path / "pd.json"
    r = run(
        "fit-plant", STACK / "stepped_sine.csv", "--delay", "auto", "--bootstrap", "5", "-o", out
    )
    assert r.exit_code == 0, r.output
    doc = load_artifact(out, "plant-model")
    iv = doc["uncertainty"]["params"]["tf.delay_s"]
    assert 0 <= iv["low"] <= iv["high"]
    assert all("delay_s" in rep for rep in doc["uncertainty"]["replicates"])


def test_creep_auto_that_finds_none_says_so(tmp_path):
    # a PI stage whose output relaxes against the drive (the opposite of creep): every
    # creep weight comes out 0 under c_j >= 0, and the summary said "dominant tau 0 s"
    t = time_vector(6.0, 1e3)
    u = two_tone(t, 75.0, 37.5)
    r = equal_thresholds(u, 10)
    w = np.array([0.3, 0.1, 0.05, 0.04, 0.03, 0.02, 0.02, 0.01, 0.01, 0.005])
    y = PIModel(r, w, np.zeros(10)).predict(u)
    lag = CreepBank(np.array([0.2]), np.array([1.0])).predict(u, 1e-3)
    log = tmp_path / "anticreep.csv"
    np.savetxt(log, np.c_[t, u, y - 0.05 * (lag - u[0])], delimiter=",",
               header="t_s,u_V,y_um", comments="", fmt="%.12g")  # fmt: skip
    out = tmp_path / "m.json"
    res = run("fit-hysteresis", log, "--model", "pi", "--creep", "auto", "-o", out)
    assert res.exit_code == 0, res.output
    assert not any(load_artifact(out)["params"]["creep"]["weights"])
    assert "creep: none found: all 6 lags" in res.stdout
    assert "dominant tau" not in res.stdout
