"""piezoid export-c on the command line: files, multi-axis, the guide's main(), refusals."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATASETS, REPO
from export_harness import CFLAGS, compiler, hysteresis_models, reference_and_measurement, run

from piezoid.artifacts import make_artifact, save_artifact
from piezoid.cli.main import cli
from piezoid.data import read_log
from piezoid.design.api import controller_body, design_method
from piezoid.export import ExportedLaw
from piezoid.plant.identify import fit_plant, frf_from_log, plant_body

TS = 2e-4


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """pvpf, smc and fhan controllers of stack-a (two of them labelled as channels), and the
    hysteresis models of the harness, as artifact files."""
    d = tmp_path_factory.mktemp("art")
    log = read_log(DATASETS / "stack-a" / "stepped_sine.csv")
    plant = make_artifact(
        "plant-model", plant_body(fit_plant(frf_from_log(log, "stepped-sine"), 2, 3))
    )
    out = {}
    for m in ("pvpf", "smc", "fhan"):
        body = controller_body(design_method(plant, m, TS), plant, TS, "tustin")
        for chan in ("PEA1", "PEA2"):
            prov = {"plant_provenance": {"channels": [chan]}, "ts": TS}
            path = d / f"c.{m}.{chan}.json"
            save_artifact(path, make_artifact("controller", body, provenance=prov))
            out[f"{m}.{chan}"] = path
    for name, doc in hysteresis_models(TS).items():
        path = d / f"h.{name}.json"
        save_artifact(path, doc)
        out[name] = path
    return out


def _readme_main() -> str:
    # the export-c guide (moved from the README to docs/) holds the example program
    text = (REPO / "docs" / "export-c.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```c\n(.*?)```", text, flags=re.S)
    mains = [b for b in blocks if "int main(" in b]
    assert len(mains) == 1, "docs/export-c.md has one C main()"
    return mains[0]


def test_readme_main_runs_the_export_on_a_csv(files, tmp_path):
    cc = compiler()
    out = tmp_path / "ctl"
    r = invoke("export-c", files["pvpf.PEA1"], "--hysteresis", files["mpi"], "-o", out)
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in out.iterdir()) == ["piezoid_ctl.c", "piezoid_ctl.h"]
    main = _readme_main()
    assert len(main.strip().splitlines()) <= 22  # "a complete 20-line main()"
    (tmp_path / "main.c").write_text(main)
    exe = tmp_path / "runcsv"
    proc = subprocess.run(
        [cc, *CFLAGS, "-O2", f"-I{out}", "-o", str(exe), str(tmp_path / "main.c"),
         str(out / "piezoid_ctl.c"), "-lm"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    ref, y = reference_and_measurement(800, seed=11)
    t = np.arange(ref.size) * TS
    csv = tmp_path / "run.csv"
    lines = ["# a comment", "t_s,r_um,y_um"]
    lines += [f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(t, ref, y, strict=True)]
    csv.write_text("\n".join(lines) + "\n")
    got = subprocess.run([str(exe), str(csv)], capture_output=True, text=True, check=True)
    rows = got.stdout.strip().splitlines()
    assert rows[0] == "t_s,u_V" and len(rows) == ref.size + 1
    u = np.array([float(x.split(",")[1]) for x in rows[1:]])
    law = ExportedLaw(
        json.loads(Path(files["pvpf.PEA1"]).read_text()), hysteresis_models(TS)["mpi"]
    )
    law.reset(y[0], 0.0)  # as the main() does at the first row, no drive given
    want = np.array([law.step(a, b) for a, b in zip(ref, y, strict=True)])
    # the main() prints 9 significant digits: 1e-7 of 150 V
    np.testing.assert_allclose(u, want, rtol=0, atol=2e-6)


def test_multi_axis_export_compiles_and_runs(files, tmp_path):
    cc = compiler()
    out = tmp_path / "axes"
    r = invoke(
        "export-c", files["pvpf.PEA1"], files["smc.PEA2"], "--hysteresis", files["pi"],
        "--hysteresis", files["rdpi"], "--float", "-o", out, "--json",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert [e["step"] for e in doc["exports"]] == ["piezoid_pea1_ctl_step", "piezoid_pea2_ctl_step"]
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "piezoid_pea1_ctl.c",
        "piezoid_pea1_ctl.h",
        "piezoid_pea2_ctl.c",
        "piezoid_pea2_ctl.h",
    ]
    h1 = (out / "piezoid_pea1_ctl.h").read_text()
    assert "float piezoid_pea1_ctl_step(piezoid_pea1_ctl_state *s, float r_um, float y_um);" in h1
    main = """#include <stdio.h>
#include "piezoid_pea1_ctl.h"
#include "piezoid_pea2_ctl.h"
int main(void)
{
    piezoid_pea1_ctl_state a;
    piezoid_pea2_ctl_state b;
    int k;
    piezoid_pea1_ctl_reset(&a, 29.5f, 0.0f);
    piezoid_pea2_ctl_reset(&b, 29.5f, 0.0f);
    for (k = 0; k < 2000; ++k) {
        float r = 30.0f + (float)(k % 400) * 0.1f, y = r - 0.5f;
        printf("%.9g %.9g\\n", (double)piezoid_pea1_ctl_step(&a, r, y),
               (double)piezoid_pea2_ctl_step(&b, r, y));
    }
    return 0;
}
"""
    (tmp_path / "axes.c").write_text(main)
    exe = tmp_path / "axes_run"
    srcs = [str(out / "piezoid_pea1_ctl.c"), str(out / "piezoid_pea2_ctl.c")]
    proc = subprocess.run(
        [cc, *CFLAGS, f"-I{out}", "-o", str(exe), str(tmp_path / "axes.c"), *srcs, "-lm"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    u = run(exe, "").reshape(-1, 2)
    assert u.shape == (2000, 2) and np.all((u >= 0) & (u <= 150))
    assert np.ptp(u[:, 0]) > 1 and np.ptp(u[:, 1]) > 1  # both axes drive
    assert not np.allclose(u[:, 0], u[:, 1])  # and they are different laws


def test_channel_all_finds_the_per_channel_files(files, tmp_path):
    import shutil

    for chan in ("PEA1", "PEA2"):
        shutil.copy(files[f"pvpf.{chan}"], tmp_path / f"c.{chan}.json")
        shutil.copy(files["rdpi"], tmp_path / f"h.{chan}.json")
    (tmp_path / "c.json.bak").write_text("not an artifact")  # not a channel file
    out = tmp_path / "out"
    r = invoke(
        "export-c", tmp_path / "c.json", "--channel", "all", "--hysteresis", tmp_path / "h.json",
        "-o", out, "--json",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)["exports"]
    assert [Path(e["hysteresis"]).name for e in rows] == ["h.PEA1.json", "h.PEA2.json"]
    assert sorted(p.name for p in out.iterdir())[::2] == [
        "piezoid_pea1_ctl.c",
        "piezoid_pea2_ctl.c",
    ]
    r = invoke("export-c", tmp_path / "none.json", "--channel", "all", "-o", out)
    assert r.exit_code == 1 and "found no none.<channel>.json" in r.output


def test_header_names_the_sources_by_sha256(files, tmp_path):
    import hashlib

    out = tmp_path / "o"
    r = invoke("export-c", files["pvpf.PEA1"], "--hysteresis", files["tdnn"], "-o", out)
    assert r.exit_code == 0, r.output
    h = (out / "piezoid_ctl.h").read_text()
    for key, kind in (("pvpf.PEA1", "controller"), ("tdnn", "hysteresis-model")):
        digest = hashlib.sha256(Path(files[key]).read_bytes()).hexdigest()
        assert f"{Path(files[key]).name} ({kind}, " in h and digest in h
    # existing files are refused, and kept, without --overwrite
    before = (out / "piezoid_ctl.c").read_text()
    r = invoke("export-c", files["smc.PEA1"], "-o", out)
    assert r.exit_code == 1 and "exists; pass --overwrite" in r.output
    assert (out / "piezoid_ctl.c").read_text() == before
    r = invoke("export-c", files["smc.PEA1"], "-o", out, "--overwrite")
    assert r.exit_code == 0 and "smc" in (out / "piezoid_ctl.h").read_text()


def test_fitted_pi_artifact_exports_and_compiles(files, tmp_path):
    """A PI model as fit-hysteresis writes it (not hand-made) goes through export-c."""
    cc = compiler()
    model = tmp_path / "pi.json"
    r = invoke(
        "fit-hysteresis", DATASETS / "stack-a" / "sine_10hz.csv", "--model", "pi", "-o", model
    )
    assert r.exit_code == 0, r.output
    out = tmp_path / "c"
    r = invoke("export-c", files["pvpf.PEA1"], "--hysteresis", model, "--float", "-o", out)
    assert r.exit_code == 0, r.output
    proc = subprocess.run(
        [cc, *CFLAGS, "-c", "-o", str(tmp_path / "x.o"), str(out / "piezoid_ctl.c")],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr


def _with_dt(path: Path, dt: float, tmp_path: Path) -> Path:
    doc = json.loads(path.read_text())
    doc["provenance"]["dt_s"] = dt
    new = tmp_path / f"dt.{path.name}"
    new.write_text(json.dumps(doc))
    return new


def _forward_rdpi(path: Path, tmp_path: Path) -> Path:
    doc = json.loads(path.read_text())
    doc["direction"] = "forward"
    doc["params"].pop("creep", None)  # the inverse's creep weights have the inverse's sign
    new = tmp_path / "fwd.rdpi.json"
    new.write_text(json.dumps(doc))
    return new


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("fhan", "fhan controller is a reference shaper, not a feedback law"),
        ("forward", "this rdpi model is the forward model"),
        ("period", "sample period 0.0001 s of the hysteresis model differs from the controller"),
        ("count", "--hysteresis given 2 times for 1 controllers"),
        ("kind", "is a hysteresis-model artifact, expected controller"),
    ],
)
def test_bad_input_is_one_clear_line(files, tmp_path, case, message):
    out = tmp_path / "never"
    args = {
        "fhan": [files["fhan.PEA1"]],
        "forward": [files["pvpf.PEA1"], "--hysteresis", _forward_rdpi(files["rdpi"], tmp_path)],
        "period": [files["pvpf.PEA1"], "--hysteresis", _with_dt(files["tdnn"], 1e-4, tmp_path)],
        "count": [files["pvpf.PEA1"], "--hysteresis", files["pi"], "--hysteresis", files["pi"]],
        "kind": [files["pi"]],
    }[case]
    r = invoke("export-c", *args, "-o", out)
    assert r.exit_code == 1, r.output
    lines = r.output.strip().splitlines()
    assert (
        len(lines) == 1 and lines[0].startswith("piezoid: error: ") and "Traceback" not in r.output
    )
    assert message in lines[0], lines[0]
    assert not out.exists()  # nothing written


def test_an_input_named_like_a_generated_file_is_never_replaced(files, tmp_path):
    import shutil

    out = tmp_path / "ex"
    out.mkdir()
    ctl = out / "piezoid_ctl.h"  # the controller artifact under the header's name
    shutil.copy(files["pvpf.PEA1"], ctl)
    before = ctl.read_bytes()
    r = invoke("export-c", ctl, "-o", out, "--overwrite")
    assert r.exit_code == 2 and "input" in r.output, r.output
    assert ctl.read_bytes() == before and not (out / "piezoid_ctl.c").exists()
