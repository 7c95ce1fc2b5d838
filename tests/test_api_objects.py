"""The Python API's result objects as a new user meets them (README objects)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import piezoid as pz
from piezoid.errors import ParameterError

DATA = Path(__file__).resolve().parents[1] / "datasets" / "stack-a"


@pytest.fixture(scope="module")
def log():
    return pz.read_log(DATA / "sine_10hz.csv")


@pytest.fixture(scope="module")
def hyst(log):
    return pz.fit_hysteresis(log, model="pi")


@pytest.fixture(scope="module")
def plant():
    return pz.fit_plant(pz.read_log(DATA / "noise.csv"), nb=2, na=3)


@pytest.fixture(scope="module")
def pid(plant):
    return pz.design_controller(plant, method="pid")


def test_predict_takes_a_log(hyst, log):
    # a Log and its input column give the same prediction, exactly (same code path)
    np.testing.assert_array_equal(hyst.predict(log), hyst.predict(log.u, log.dt))
    inv = hyst.inverse()
    np.testing.assert_array_equal(inv.predict(log), inv.predict(log.y, log.dt))


def test_plot_takes_a_path_or_an_axes_on_every_result(hyst, plant, pid, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    for name, result in (("h", hyst), ("p", plant), ("c", pid)):
        out = result.plot(tmp_path / f"{name}.png")
        assert out == tmp_path / f"{name}.png"
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        fig = result.plot()
        assert isinstance(fig, matplotlib.figure.Figure)
        plt.close(fig)
    _, ax = plt.subplots()
    assert hyst.plot(ax) is ax.figure
    with pytest.raises(ParameterError, match="Bode plot"):
        plant.plot(ax)
    plt.close("all")


def test_both_directions_from_python(log):
    fwd, inv = pz.fit_hysteresis(log, model="pi", direction="both")
    assert (fwd.direction, inv.direction) == ("forward", "inverse")
    # the analytic inverse undoes the forward model to rounding (identity of the PI)
    u = inv.predict(fwd.predict(log.u))
    np.testing.assert_allclose(u, log.u, rtol=0, atol=1e-9)


def test_validate_with_the_analytic_inverse(plant, pid, hyst):
    # the analytic inverse has no train metrics; the report used to fail with KeyError
    val = pz.validate(plant, [pid], hysteresis=[hyst, hyst.inverse()], stage="stack-a")
    assert isinstance(val.passed, bool)
    assert "\n" not in repr(val) and len(repr(val)) < 200


def test_plant_poles_dc_gain_resonances(plant):
    den = np.asarray(plant.den)
    # the poles are the denominator's roots: A(p) = 0 to rounding, relative to |A|'s scale
    for p in plant.poles:
        assert abs(np.polyval(den, p)) <= 1e-9 * np.polyval(np.abs(den), abs(p))
    assert len(plant.poles) == len(den) - 1
    assert plant.dc_gain == pytest.approx(plant.num[-1] / plant.den[-1], rel=1e-12)
    f = [r["freq_hz"] for r in plant.resonances]
    # stack-a's first resonance is near 206 Hz (the README's figure)
    assert f and abs(f[0] - 206) < 3


def test_design_to_control_and_gains_apart_from_metrics(pid, plant):
    blocks = pid.to_control()
    c = pid.doc["continuous"]["C"]
    w = 2 * np.pi * 50.0
    ref = np.polyval(c["num"], 1j * w) / np.polyval(c["den"], 1j * w)
    # python-control evaluates the same rational function: equal to rounding
    assert complex(blocks["C"](1j * w)) == pytest.approx(ref, rel=1e-12)
    dz = pid.to_control(discrete=True)["C"]
    assert dz.dt == pid.discrete["ts"]
    assert "iae_step" not in pid.gains and "iae_step" in pid.design_metrics
    assert pid.gain_units["kp"] == "V/um" and pid.gain_units["ki"] == "V/(um s)"
    assert all(pid.gain_units.values())
    pav = pz.design_controller(plant, method="pavpf")
    assert set(pav.to_control()) == {"Cd", "Ct"} and all(pav.gain_units.values())


def test_reprs_are_one_line(hyst, plant, pid):
    for r in (hyst, plant, pid):
        text = repr(r)
        assert "\n" not in text and len(text) < 200, text
        assert r._repr_html_().startswith("<div>")


def test_dir_lists_public_names_only():
    names = dir(pz)
    assert "fit_hysteresis" in names and "validate" in names
    assert not {"Any", "importlib", "annotations"} & set(names)
