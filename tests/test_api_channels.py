"""The multi-channel API (what ``--channel all``, ``--direction both`` and several plants run).

The commands call these functions, so the CLI and a Python user write the same bytes;
one channel of a multi-channel run is the one-channel function on that channel.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

import piezoid as pz
from piezoid.cli.main import cli
from piezoid.errors import PiezoidError, PoorFitError


def _unbuilt(path) -> bytes:
    """An artifact's bytes without its output-set record (its build id depends on the names)."""
    return re.sub(rb',\n  "build": \{[^\n]*\}', b"", Path(path).read_bytes())


def _run(*args: object) -> str:
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r.output


@pytest.fixture(scope="module")
def ttp(tmp_path_factory) -> dict[str, Path]:
    """One-second logs of the three-actuator tip-tilt-piston stage (seed 7, not the dataset's)."""
    d = tmp_path_factory.mktemp("ttp")
    out = {"hyst": d / "two_tone.csv", "noise": d / "noise.csv"}
    _run("simulate", "--stage", "ttp", "--signal", "two-tone", "--duration", "1", "--seed", "7",
         "-o", out["hyst"])  # fmt: skip
    _run("simulate", "--stage", "ttp", "--signal", "noise", "--duration", "1", "--seed", "7",
         "-o", out["noise"])  # fmt: skip
    return out


def test_fit_hysteresis_all_is_the_command_and_the_one_channel_fit(ttp, tmp_path):
    _run("fit-hysteresis", ttp["hyst"], "--channel", "all", "--direction", "both", "--jobs", "1",
         "-o", tmp_path / "cli.json")  # fmt: skip
    log = pz.read_log(ttp["hyst"])

    def outputs(ch):
        return {d: str(tmp_path / f"api.{ch}{'.inverse' if d == 'inverse' else ''}.json")
                for d in ("forward", "inverse")}  # fmt: skip

    done = pz.fit_hysteresis_all(log, "pi", "both", outputs=outputs, jobs=2)
    assert list(done) == ["PEA1", "PEA2", "PEA3"]
    for ch, fits in done.items():
        assert [f.direction for f in fits] == ["forward", "inverse"]
        for f in fits:
            suffix = ".inverse" if f.direction == "inverse" else ""
            cli_bytes = _unbuilt(tmp_path / f"cli.{ch}{suffix}.json")
            assert _unbuilt(outputs(ch)[f.direction]) == cli_bytes, (ch, f.direction)
        # the one-channel, one-direction function on that channel: the same artifact
        one = pz.fit_hysteresis(log.channel(ch), "pi", "inverse")
        assert one.to_artifact() == fits[1].to_artifact()
    # one named channel, its held-out log split alike
    named = pz.fit_hysteresis_all(log, "pi", channel="PEA3", validate=[log])[None][0]
    assert named.provenance["channels"] == ["PEA3"]
    assert named.metrics["validation"][0]["metrics"]["rmse"] == pytest.approx(
        done["PEA3"][0].metrics["train"]["rmse"], rel=0.05
    )  # the training log itself, scored after the wiping-out start: close to the train RMSE


def test_fit_plant_all_is_the_command(ttp, tmp_path):
    _run("fit-plant", ttp["noise"], "--channel", "all", "--jobs", "1", "-o", tmp_path / "cli.json")
    done = pz.fit_plant_all(
        pz.read_log(ttp["noise"]),
        outputs=lambda ch: {"output": str(tmp_path / f"api.{ch}.json")},
        jobs=2,
    )
    for ch in ("PEA1", "PEA2", "PEA3"):
        assert _unbuilt(tmp_path / f"api.{ch}.json") == _unbuilt(tmp_path / f"cli.{ch}.json")
        assert done[ch].provenance["channels"] == [ch]
    one = pz.fit_plant(pz.read_log(ttp["noise"], channel="PEA2"))
    assert one.to_artifact() == done["PEA2"].to_artifact()


def test_design_controller_all_is_the_command(ttp, tmp_path):
    paths = []
    for ch in ("PEA1", "PEA2", "PEA3"):
        paths.append(tmp_path / f"plant.{ch}.json")
        pz.fit_plant(pz.read_log(ttp["noise"], channel=ch)).save(paths[-1])
    _run("design-controller", *paths, "--method", "pid", "-o", tmp_path / "cli.json")
    plants = pz.label_plants(paths)
    assert list(plants) == ["PEA1", "PEA2", "PEA3"]
    done = pz.design_controller_all(
        plants, ["pid"], outputs=lambda label, m: str(tmp_path / f"api.{label}.json")
    )
    for label in plants:
        assert isinstance(done[label]["pid"], pz.Design)
        assert _unbuilt(tmp_path / f"api.{label}.json") == _unbuilt(tmp_path / f"cli.{label}.json")


def test_compensate_is_the_command(ttp, tmp_path):
    model = tmp_path / "h.json"
    pz.fit_hysteresis(pz.read_log(ttp["hyst"], channel="PEA1")).save(model)
    ref = tmp_path / "ref.csv"
    ref.write_text("t,ref_um\n" + "".join(f"{k * 1e-3},{2 + k % 7}\n" for k in range(200)))
    _run("compensate", model, ref, "--vmax", "120", "-o", tmp_path / "cli.csv")
    warnings: list[str] = []
    comp = pz.compensate(model, ref, v_range=(0.0, 120.0), report=warnings.append)
    comp.save(tmp_path / "api.csv")
    assert (tmp_path / "api.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    assert comp.summary["n"] == 200 and list(comp.columns) == ["t_s", "ref_um", "u_V"]


def test_poor_fits_and_failed_channels_behave_as_the_commands(ttp, tmp_path):
    noise = pz.read_log(ttp["noise"], channel="PEA1")
    # a PI model of a broadband noise log explains little: refused as by fit-hysteresis
    with pytest.raises(PoorFitError, match="nothing written"):
        pz.fit_hysteresis(noise, "pi")
    kept = pz.fit_hysteresis(noise, "pi", accept_poor_fit=True)
    assert kept.doc["warnings"] and kept.metrics["train"]["r2"] < 0.5
    # one failing channel does not hide the others; the error names it
    seen: list[tuple[str | None, str]] = []

    def outputs(ch):
        if ch == "PEA2":
            raise OSError("disk full")
        return {"forward": str(tmp_path / f"h.{ch}.json")}

    with pytest.raises(PiezoidError, match=r"1 channel\(s\) failed .*PEA2.*done: PEA1, PEA3"):
        pz.fit_hysteresis_all(
            pz.read_log(ttp["hyst"]),
            "pi",
            outputs=outputs,
            on_channel_error=lambda ch, msg: seen.append((ch, msg)),
        )
    assert seen == [("PEA2", "OSError: disk full")]
    # the channels that succeeded, published as one set (with its manifest)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names[1:] == ["h.PEA1.json", "h.PEA3.json"] and names[0].startswith(".piezoid-set-")
