"""fit-plant through the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATASETS, shared_path

from piezoid.artifacts import load_artifact
from piezoid.cli.main import cli
from piezoid.plant.frfio import read_frf
from piezoid.plant.identify import to_control


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_stepped_sine_to_artifact_and_control(tmp_path):
    out, frf, png = tmp_path / "plant.json", tmp_path / "frf.csv", tmp_path / "bode.png"
    r = run(
        "fit-plant",
        DATASETS / "stack-a" / "stepped_sine.csv",
        "-o",
        out,
        "--frf-out",
        frf,
        "--plot",
        png,
    )
    assert r.exit_code == 0, r.output
    assert "G(s) = " in r.stdout and "second order" in r.stdout
    doc = load_artifact(out, "plant-model")
    assert len(doc["tf"]["den"]) == 4 and doc["frf"]["method"] == "lockin"
    g, tau = to_control(doc)
    assert tau == 0.0 and doc["tf"]["delay_s"] == 0.0
    assert g.dcgain() == pytest.approx(doc["dc_gain"], rel=1e-9)
    assert read_frf(frf).freq_hz.size == len(doc["frf"]["freq_hz"])
    assert png.read_bytes().startswith(b"\x89PNG")


def test_frf_file_input_and_json(tmp_path):
    path = shared_path("data", "frf-cases", "case2_noisy1pct.csv")
    r = run(
        "fit-plant",
        path,
        "--nb",
        "1",
        "--na",
        "6",
        "--weights",
        "inv-mag2",
        "-o",
        tmp_path / "p.json",
        "--json",
    )
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    # the README's reference optimum for this weighting
    assert doc["diagnostics"]["cost"] <= 0.019987505 * (1 + 1e-6)
    assert doc["gain_limit"] == pytest.approx(0.69, abs=0.02)


def test_broadband_defaults_to_coherence_weights(tmp_path):
    out = tmp_path / "p.json"
    r = run("fit-plant", DATASETS / "stack-a" / "noise.csv", "-o", out)
    assert r.exit_code == 0, r.output
    doc = load_artifact(out)
    assert doc["provenance"]["weights"] == "coherence" and "coherence" in doc["frf"]


def test_errors(tmp_path):
    band = ("--band", "5:6")  # two frequency points
    r = run(
        "fit-plant", DATASETS / "stack-a" / "stepped_sine.csv", *band, "-o", tmp_path / "p.json"
    )
    # fewer independent points than parameters: refused before the fit, as a usage error
    assert r.exit_code == 2
    assert "2 independent frequency points (5-5.728 Hz) for 6 parameters (nb=2, na=3)" in r.output
    r = run(
        "fit-plant",
        DATASETS / "stack-a" / "steps.csv",
        "--method",
        "stepped-sine",
        "-o",
        tmp_path / "p.json",
    )
    assert r.exit_code == 1 and "needs a frequency_hz column" in r.output
    r = run(
        "fit-plant",
        DATASETS / "stack-a" / "stepped_sine.csv",
        "--weights",
        "coherence",
        "-o",
        tmp_path / "p.json",
    )
    assert r.exit_code == 1 and "needs a coherence estimate" in r.output
    bad = tmp_path / "bad_frf.csv"
    bad.write_text("freq_hz,re,im\n1,1,0\n2,nan,0\n3,1,0\n")
    r = run("fit-plant", bad, "-o", tmp_path / "p.json")
    assert r.exit_code == 1 and "row 2: column 're' is empty or NaN" in r.output
    assert not (tmp_path / "p.json").exists()


def test_correlation_method_states_its_limit(tmp_path):
    r = run(
        "fit-plant",
        DATASETS / "stack-a" / "stepped_sine.csv",
        "--method",
        "correlation",
        "-o",
        tmp_path / "p.json",
    )
    assert r.exit_code == 0, r.output
    assert "|phase| <= 180 deg" in r.stderr
    doc = load_artifact(tmp_path / "p.json")
    assert any("|phase| <= 180" in w for w in doc["warnings"])
    assert np.isfinite(doc["diagnostics"]["rel_error"])


def _write_delayed_frf(path, tau):
    from piezoid.plant.invfreqs import freqresp

    w = 2 * np.pi * np.geomspace(1.0, 2000.0, 120)
    rng = np.random.default_rng(7)
    noise = (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)) / np.sqrt(2)
    h = freqresp([682.2, 2.43e5, 1.785e9], [1, 1371, 1.722e6, 2.225e9], w)
    h = h * np.exp(-1j * w * tau) * (1 + 0.01 * noise)
    rows = "\n".join(f"{a:.17g},{b.real:.17g},{b.imag:.17g}" for a, b in zip(w, h, strict=True))
    path.write_text("w_rad_s,re,im\n" + rows + "\n")
    return path


def test_fit_plant_delay_auto_cli(tmp_path):
    p = _write_delayed_frf(tmp_path / "frf.csv", 180e-6)
    out = tmp_path / "p.json"
    r = run("fit-plant", p, "--delay", "auto", "-o", out)
    assert r.exit_code == 0, r.output
    assert "dead time" in r.stdout and "exp(-s" in r.stdout
    doc = load_artifact(out, "plant-model")
    assert doc["tf"]["delay_s"] == pytest.approx(180e-6, rel=0.02)  # 1 % noise: τ to 2 %


@pytest.mark.parametrize("bad", ["-1e-4", "nan", "soon", "5"])
def test_fit_plant_bad_delay_cli(tmp_path, bad):
    p = _write_delayed_frf(tmp_path / "frf.csv", 0.0)
    out = tmp_path / "p.json"
    r = run("fit-plant", p, "--delay", bad, "-o", out)
    assert r.exit_code != 0 and "delay" in r.output and "Traceback" not in r.output
    assert not out.exists()
