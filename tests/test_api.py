"""The Python API (``import piezoid as pz``): typed results, byte-identical to the CLI."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import piezoid as pz
import piezoid.errors
from piezoid.cli.main import cli

STAGE_B = Path(__file__).parent / "data" / "stage_b.json"


def _run(*args: str) -> None:
    r = CliRunner().invoke(cli, list(args))
    assert r.exit_code == 0, r.output


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    """Logs of a made-up stage (not stack-a: other gain, loop width and resonance)."""
    d = tmp_path_factory.mktemp("api")
    st = str(STAGE_B)
    out = {"hyst": d / "two_tone.csv", "held": d / "sine.csv", "noise": d / "noise.csv"}
    _run(
        "simulate", "--stage", st, "--signal", "two-tone", "--duration", "1", "-o", str(out["hyst"])
    )
    _run("simulate", "--stage", st, "--signal", "sine", "--freq", "5", "--duration", "0.6",
         "-o", str(out["held"]))  # fmt: skip
    _run("simulate", "--stage", st, "--signal", "noise", "--duration", "1", "--fs", "10000",
         "-o", str(out["noise"]))  # fmt: skip
    return out


def test_import_is_cheap_and_names_are_lazy():
    probe = (
        "import sys, piezoid; a = 'numpy' in sys.modules; "
        "f = piezoid.fit_hysteresis; print(a, 'numpy' in sys.modules, callable(f))"
    )
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    # resolving an API name loads the API module but still no numpy (that waits for a call)
    assert r.stdout.split() == ["False", "False", "True"]
    assert {"read_log", "fit_hysteresis", "validate", "load"} <= set(dir(pz))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        pz.nope  # noqa: B018


def test_cli_and_api_write_the_same_bytes(logs, tmp_path):
    c = {k: tmp_path / f"cli_{k}.json" for k in ("h", "p", "c")}
    a = {k: tmp_path / f"api_{k}.json" for k in ("h", "p", "c")}
    _run("fit-hysteresis", str(logs["hyst"]), "--model", "pi", "--validate", str(logs["held"]),
         "-o", str(c["h"]))  # fmt: skip
    _run("fit-plant", str(logs["noise"]), "-o", str(c["p"]))
    _run("design-controller", str(c["p"]), "--method", "pid", "-o", str(c["c"]))

    log = pz.read_log(logs["hyst"])
    pz.fit_hysteresis(log, model="pi", validate=[pz.read_log(logs["held"])]).save(a["h"])
    pz.fit_plant(pz.read_log(logs["noise"])).save(a["p"])
    # the CLI records the plant's file name; design on the CLI's plant file
    pz.design_controller(pz.load(c["p"]), method="pid").save(a["c"])
    for k in c:
        assert a[k].read_bytes() == c[k].read_bytes(), k


def test_validate_matches_the_cli(logs, tmp_path):
    plant = pz.fit_plant(logs["noise"])
    plant.save(tmp_path / "plant.json")
    design = pz.design_controller(plant, method="pid")
    design.save(tmp_path / "pid.json")
    html = tmp_path / "cli.html"
    _run("validate", "--plant", str(tmp_path / "plant.json"), "--controller",
         str(tmp_path / "pid.json"), "-o", str(html))  # fmt: skip
    # importing a submodule binds piezoid.validate to the subpackage: it must still be callable
    importlib.import_module("piezoid.validate.run")

    val = pz.validate(plant, [design])
    val.save(tmp_path / "api.html")
    assert (tmp_path / "api.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    assert (tmp_path / "api.html").read_text() == html.read_text()
    assert isinstance(pz.load(tmp_path / "api.json"), pz.Validation)
    tri = val.metrics["triangle_5hz"]
    assert all(np.isfinite(m["rmse"]) for m in tri.values() if m.get("bounded"))


def test_typed_results(logs, tmp_path):
    log = pz.read_log(logs["hyst"])
    hyst = pz.fit_hysteresis(log, model="pi")
    # predict() is the model the metrics were computed with: same RMSE to rounding
    rmse = float(np.sqrt(np.mean((hyst.predict(log.u) - log.y) ** 2)))
    assert rmse == pytest.approx(hyst.metrics["train"]["rmse"], rel=1e-12)
    # analytic inverse: PI(inverse(PI)) is the identity to machine precision
    y = hyst.predict(log.u)
    inv = hyst.inverse()
    assert inv.direction == "inverse" and inv.units == {"input": "um", "output": "V"}
    np.testing.assert_allclose(inv.predict(y), log.u, rtol=0, atol=1e-9 * 150)
    hyst.save(tmp_path / "h.json")
    back = pz.load(tmp_path / "h.json")
    assert isinstance(back, pz.HysteresisFit) and back.to_artifact() == hyst.to_artifact()
    np.testing.assert_array_equal(back.predict(log.u), hyst.predict(log.u))
    rd = pz.fit_hysteresis(log, model="rdpi")
    with pytest.raises(pz.errors.ParameterError, match="direction='inverse'"):
        rd.inverse()

    plant = pz.fit_plant(pz.read_log(logs["noise"]))
    tf = plant.to_control()
    assert list(tf.den[0][0]) == pytest.approx(plant.den, rel=1e-15)
    assert plant.frf.freq_hz.size == len(plant.doc["frf"]["freq_hz"])
    d = pz.design_controller(plant, method="pavpf")
    assert d.gains and all(type(v) is float for v in d.gains.values())
    assert d.discrete["ts"] == pytest.approx(1e-4, rel=1e-12)
    assert d.predicted["full"]["stable"] is True


def test_design_method_takes_a_plant_fit(logs):
    from piezoid.design.api import design_method

    plant = pz.fit_plant(logs["noise"])
    by_doc = design_method(plant.to_artifact(), "pvpf", 1e-4)
    # the library PlantFit (no artifact) and the typed result give the same gains
    assert design_method(plant.fit, "pvpf", 1e-4).gains == by_doc.gains
    assert design_method(plant, "pvpf", 1e-4).gains == by_doc.gains
    with pytest.raises(pz.errors.ParameterError, match="method must be one of"):
        design_method(plant, "lqg", 1e-4)


def test_plots(logs):
    import matplotlib

    matplotlib.use("Agg")
    hyst = pz.fit_hysteresis(logs["hyst"], model="pi")
    fig = hyst.plot()  # every result's plot() returns its figure
    assert len(fig.axes[0].lines) == 2  # measured and model
    loaded = pz.HysteresisFit(hyst.to_artifact())
    with pytest.raises(pz.errors.ParameterError, match="pass log="):
        loaded.plot()
    fig = pz.fit_plant(logs["noise"]).plot()
    assert len(fig.axes) == 3  # magnitude, phase, coherence
    import matplotlib.pyplot as plt

    plt.close("all")


def test_json_dump_of_results_is_plain(logs):
    doc = pz.fit_hysteresis(logs["hyst"], model="mpi").to_artifact()
    json.dumps(doc, allow_nan=False)  # plain JSON types only
    assert doc["piezoid"] == "hysteresis-model" and doc["units"]["output"] == "um"


def test_creep_and_bootstrap_same_bytes_as_the_cli(logs, tmp_path):
    """--creep / --bootstrap go through the shared builders: the API writes the same file."""
    c, a = tmp_path / "cli.json", tmp_path / "api.json"
    _run("fit-hysteresis", str(logs["hyst"]), "--model", "pi", "--creep", "2",
         "--bootstrap", "12", "--seed", "3", "-o", str(c))  # fmt: skip
    fit = pz.fit_hysteresis(logs["hyst"], model="pi", creep=2, bootstrap=12, seed=3)
    fit.save(a)
    assert a.read_bytes() == c.read_bytes()
    doc = json.loads(a.read_text())
    assert len(doc["params"]["creep"]["weights"]) == 2
    assert doc["uncertainty"]["n"] == 12 and "creep.weights" in doc["uncertainty"]["params"]
    cp, ap = tmp_path / "cli_p.json", tmp_path / "api_p.json"
    _run("fit-plant", str(logs["noise"]), "--bootstrap", "8", "--seed", "1", "-o", str(cp))
    pz.fit_plant(logs["noise"], bootstrap=8, seed=1).save(ap)
    assert ap.read_bytes() == cp.read_bytes()
    assert json.loads(ap.read_text())["uncertainty"]["n"] == 8
