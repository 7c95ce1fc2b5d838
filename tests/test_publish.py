"""Output sets (piezoid.publish): a kill at any step leaves the old set or the new one.

The crash tests run the real command in a subprocess and stop it before every step of
the publication (``PIEZOID_TEST_KILL_AT=N``: SIGKILL; ``N:TERM``: SIGTERM). After a
SIGKILL the next run's recovery (:func:`piezoid.publish.recover`, called by every
command that plans outputs in that directory or reads artifacts from it) must leave
exactly the old files or exactly the new ones, and no leftovers.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from piezoid.cli.main import cli
from piezoid.errors import ArtifactError
from piezoid.publish import (
    OutputSet,
    check_set,
    marked_tmp_name,
    output_set,
    recover,
)

TERM_LINE = "piezoid: error: interrupted (SIGTERM); outputs not yet published were removed"


def _piezoid(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "piezoid", *args],
        cwd=cwd,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1", **env},
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def _invoke(*args: object) -> None:
    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert r.exit_code == 0, r.output


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """A log, a plant and two controllers (old and new run) of a stage unlike the sample."""
    d = tmp_path_factory.mktemp("sets")
    f = np.logspace(0, 3.3, 60)
    s = 2j * np.pi * f
    h = 3e9 / ((s + 800.0) * (s**2 + 2 * 0.05 * 6000 * s + 6000**2))
    np.savetxt(
        d / "frf.csv", np.c_[f, h.real, h.imag], delimiter=",", header="freq_hz,re,im", comments=""
    )
    _invoke("fit-plant", d / "frf.csv", "-o", d / "p.json")
    _invoke(
        "design-controller", d / "p.json", "--method", "pid", "--ts", "2e-4", "-o", d / "c_old.json"
    )
    _invoke(
        "design-controller", d / "p.json", "--method", "pid", "--ts", "1e-4", "-o", d / "c_new.json"
    )
    _invoke(
        "simulate",
        "--stage",
        "stack-a",
        "--signal",
        "sine",
        "--freq",
        "2",
        "--duration",
        "1",
        "--fs",
        "2000",
        "-o",
        d / "h.csv",
    )
    return d


#: command -> (argv of the old run, argv of the new run, the set's members, input swap)
COMMANDS = {
    "export-c": (
        ["export-c", "c.json", "-o", "out"],
        ["export-c", "c.json", "-o", "out", "--overwrite"],
        ["out/piezoid_ctl.h", "out/piezoid_ctl.c"],
    ),
    "fit-hysteresis-both": (
        ["fit-hysteresis", "h.csv", "--direction", "both", "--operators", "6", "-o", "out/m.json"],
        [
            "fit-hysteresis",
            "h.csv",
            "--direction",
            "both",
            "--operators",
            "9",
            "-o",
            "out/m.json",
            "--overwrite",
        ],
        ["out/m.json", "out/m.inverse.json"],
    ),
}


def _workdir(inputs: Path, where: Path, controller: str) -> Path:
    where.mkdir()
    (where / "out").mkdir()
    shutil.copy(inputs / controller, where / "c.json")
    shutil.copy(inputs / "h.csv", where / "h.csv")
    return where


def _members(d: Path, names: list[str]) -> dict[str, bytes | None]:
    return {n: (d / n).read_bytes() if (d / n).exists() else None for n in names}


def _leftovers(d: Path) -> list[str]:
    return [p.name for p in d.iterdir() if ".piezoid-stage-" in p.name or p.name.endswith(".tmp")]


def _steps(inputs: Path, tmp: Path, new: list[str]) -> list[str]:
    d = _workdir(inputs, tmp / "count", "c_new.json")
    r = _piezoid(new, d, PIEZOID_TEST_KILL_AT="list")
    assert r.returncode == 0, r.stderr
    return re.findall(r"^piezoid-step \d+: (.*)$", r.stderr, re.M)


@pytest.mark.parametrize("command", list(COMMANDS))
def test_kill_between_every_two_steps_leaves_old_or_new_set(command, inputs, tmp_path):
    old_argv, new_argv, names = COMMANDS[command]
    steps = _steps(inputs, tmp_path, new_argv)
    commit = steps.index("commit point (journal)") + 1
    assert commit >= 3 and steps[commit:] and steps[-1] == "remove the staging folder"
    ref = _workdir(inputs, tmp_path / "ref", "c_new.json")
    assert _piezoid(new_argv[:-1], ref).returncode == 0
    new = _members(ref, names)
    for n in range(1, len(steps) + 1):
        d = _workdir(inputs, tmp_path / f"kill{n}", "c_old.json")
        assert _piezoid(old_argv, d).returncode == 0
        old = _members(d, names)
        assert old != new and None not in old.values()
        shutil.copy(inputs / "c_new.json", d / "c.json")
        r = _piezoid(new_argv, d, PIEZOID_TEST_KILL_AT=str(n))
        assert r.returncode == -9, (n, r.stderr)
        if n <= commit:  # killed before the commit point: the targets were never touched
            assert _members(d, names) == old, steps[n - 1]
        recover(d / "out")  # what the next run in that directory does first
        after = _members(d, names)
        assert after in (old, new), f"a mixed set after a kill before step {n}: {steps[n - 1]}"
        assert after == (old if n <= commit else new), steps[n - 1]
        assert _leftovers(d / "out") == []
        manifests = sorted((d / "out").glob(".piezoid-set-*.json"))
        assert len(manifests) == 1
        files = json.loads(manifests[0].read_text())["files"]
        if after == new:  # the manifest names the new files by their hashes
            import hashlib

            assert {k: hashlib.sha256(new[f"out/{k}"]).hexdigest() for k in files} == files


@pytest.mark.parametrize("command", list(COMMANDS))
def test_sigterm_at_every_step_removes_temporaries(command, inputs, tmp_path):
    """SIGTERM as SIGINT: exit 130, one line, no leftovers, old set or the whole new one."""
    old_argv, new_argv, names = COMMANDS[command]
    steps = _steps(inputs, tmp_path, new_argv)
    commit = steps.index("commit point (journal)") + 1
    ref = _workdir(inputs, tmp_path / "ref", "c_new.json")
    assert _piezoid(new_argv[:-1], ref).returncode == 0
    new = _members(ref, names)
    for n in (1, commit - 1, commit, commit + 1, len(steps)):
        d = _workdir(inputs, tmp_path / f"term{n}", "c_old.json")
        assert _piezoid(old_argv, d).returncode == 0
        old = _members(d, names)
        shutil.copy(inputs / "c_new.json", d / "c.json")
        r = _piezoid(new_argv, d, PIEZOID_TEST_KILL_AT=f"{n}:TERM")
        assert r.returncode == 130, (n, r.stderr)
        assert r.stderr.splitlines()[-1] == TERM_LINE
        assert "Traceback" not in r.stderr
        # the moves after the commit point finish before the signal is taken
        assert _members(d, names) == (old if n <= commit else new), steps[n - 1]
        assert _leftovers(d / "out") == []


def test_sigterm_from_outside_during_the_work(inputs, tmp_path):
    """What ``timeout`` sends: the command stops, says so, and leaves nothing behind."""
    d = _workdir(inputs, tmp_path / "w", "c_new.json")
    before = sorted(p.name for p in d.rglob("*"))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "piezoid",
            "pipeline",
            str(Path(__file__).resolve().parents[1] / "datasets" / "stack-a"),
            "-o",
            "out",
        ],
        cwd=d,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    import time

    time.sleep(4.0)
    proc.terminate()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.splitlines()[-1] == TERM_LINE
    assert sorted(p.name for p in d.rglob("*")) == before


def test_a_running_writers_staging_is_left_alone(tmp_path):
    s = OutputSet()
    s.plan([tmp_path / "a.json", tmp_path / "b.json"])
    s.write(tmp_path / "a.json", b"{}\n")
    assert recover(tmp_path) == []  # its lock is held: the writer is alive
    assert len(list(tmp_path.glob(".piezoid-stage-*"))) == 1
    s.abort()
    assert list(tmp_path.iterdir()) == []


def test_only_files_with_piezoid_marker_are_cleaned(tmp_path):
    user = [
        tmp_path / ".m.json.abc123.tmp",  # the old, unmarked temporary-file pattern
        tmp_path / ".m.json.piezoid-0123456789ab0000.tmp",  # marker check wrong
        tmp_path / "notes.tmp",
    ]
    for p in user:
        p.write_text("a user's file\n")
    fake = tmp_path / ".piezoid-stage-0123456789abcdef0000"
    fake.mkdir()
    (fake / "data").write_text("not ours\n")
    dead = tmp_path / marked_tmp_name("m.json")  # a writer that died: nobody holds its lock
    dead.write_text("half a file")
    done = recover(tmp_path)
    assert len(done) == 1 and "temporary file" in done[0]
    assert not dead.exists()
    assert all(p.exists() for p in user) and (fake / "data").exists()


def test_next_run_cleans_an_interrupted_runs_leftovers(inputs, tmp_path):
    d = _workdir(inputs, tmp_path / "w", "c_new.json")
    r = _piezoid(["export-c", "c.json", "-o", "out"], d, PIEZOID_TEST_KILL_AT="2")
    assert r.returncode == -9
    assert len(list((d / "out").glob(".piezoid-stage-*"))) == 1
    r = _piezoid(["export-c", "c.json", "-o", "out"], d)
    assert r.returncode == 0, r.stderr
    assert "removed the unfinished outputs of an interrupted run" in r.stderr
    assert _leftovers(d / "out") == []


def test_failed_command_publishes_nothing(inputs, tmp_path):
    d = _workdir(inputs, tmp_path / "w", "c_new.json")
    before = {p.name: p.read_bytes() for p in d.iterdir() if p.is_file()}
    r = _piezoid(
        ["fit-hysteresis", "h.csv", "--direction", "both", "--operators", "7", "-o", "out/m.json"],
        d,
        PIEZOID_TEST_KILL_AT="",
    )
    assert r.returncode == 0
    # a second run to the same names without --overwrite is refused before any work
    r = _piezoid(["fit-hysteresis", "h.csv", "--direction", "both", "-o", "out/m.json"], d)
    assert r.returncode == 1 and "exists; pass --overwrite" in r.stderr
    assert {p.name: p.read_bytes() for p in d.iterdir() if p.is_file()} == before
    assert _leftovers(d / "out") == []


# ---------------------------------------------------------------- readers of a set


def _both(d: Path, log: Path, n: int) -> tuple[Path, Path]:
    _invoke(
        "fit-hysteresis",
        log,
        "--direction",
        "both",
        "--operators",
        n,
        "-o",
        d / "m.json",
        "--overwrite",
    )
    return d / "m.json", d / "m.inverse.json"


def test_members_record_one_build_id(inputs, tmp_path):
    fwd, inv = _both(tmp_path, inputs / "h.csv", 6)
    a, b = json.loads(fwd.read_text())["build"], json.loads(inv.read_text())["build"]
    assert a == b and re.fullmatch(r"[0-9a-f]{16}", a["id"])
    assert a["files"] == ["m.json", "m.inverse.json"]
    manifest = json.loads((tmp_path / f".piezoid-set-{a['id']}.json").read_text())
    assert manifest["piezoid"] == "output-set" and set(manifest["files"]) == set(a["files"])


def test_validate_names_the_member_of_another_run(inputs, tmp_path):
    fwd, inv = _both(tmp_path, inputs / "h.csv", 6)
    other = tmp_path / "other"
    other.mkdir()
    _, inv2 = _both(other, inputs / "h.csv", 9)
    shutil.copy(inv2, inv)  # as an interrupted publication would leave it
    r = CliRunner().invoke(
        cli,
        [
            "validate",
            "--plant",
            str(inputs / "p.json"),
            "--controller",
            str(inputs / "c_old.json"),
            "--hysteresis",
            str(fwd),
            "--hysteresis",
            str(inv),
            "-o",
            str(tmp_path / "r.html"),
        ],
    )
    assert r.exit_code == 1, r.output
    first = r.stderr.splitlines()[0]
    assert re.fullmatch(
        r"piezoid: error: .*m\.inverse\.json: not from the run that wrote m\.json \(that run, "
        r"build [0-9a-f]{16}, also wrote m\.inverse\.json; this file has build [0-9a-f]{16}\): "
        r"a mixed set, .*",
        first,
    ), first
    assert not (tmp_path / "r.html").exists()


def test_files_without_a_build_record_still_load(inputs, tmp_path):
    fwd, inv = _both(tmp_path, inputs / "h.csv", 6)
    docs = {p: json.loads(p.read_text()) for p in (fwd, inv)}
    check_set(docs.items())  # one run: accepted
    hand = dict(docs[inv])
    hand.pop("build")
    with pytest.raises(ArtifactError, match="this file has no build id"):
        check_set([(fwd, docs[fwd]), (inv, hand)])  # the forward model lists the inverse
    alone = dict(docs[fwd])
    alone.pop("build")
    check_set([(fwd, alone), (inv, hand)])  # both written by hand: legal
    check_set([(tmp_path / "elsewhere" / "m.inverse.json", docs[inv]), (fwd, docs[fwd])])


def test_report_json_and_html_share_the_build_id(tmp_path):
    from piezoid.results import Validation, html_with_build

    v = Validation(
        {"piezoid": "report", "schema": 1, "version": "0", "summary": {}, "sections": []},
        html="<html><head></head><body></body></html>",
    )
    assert html_with_build(v.html) == v.html  # outside a set: unchanged
    v.save(tmp_path / "r.html")
    build = json.loads((tmp_path / "r.json").read_text())["build"]["id"]
    assert f'<meta name="piezoid-build" content="{build}">' in (tmp_path / "r.html").read_text()


def test_c_header_of_another_build_does_not_compile(inputs, tmp_path):
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    _invoke("export-c", inputs / "c_old.json", "-o", tmp_path / "a")
    _invoke("export-c", inputs / "c_new.json", "-o", tmp_path / "b")

    def compiles(header_dir: Path) -> subprocess.CompletedProcess:
        return subprocess.run(
            [cc, "-std=c99", "-fsyntax-only", f"-I{header_dir}", str(tmp_path / "a/piezoid_ctl.c")],
            capture_output=True,
            text=True,
            check=False,
        )

    shutil.copy(tmp_path / "a/piezoid_ctl.c", tmp_path / "b/mixed.c")
    assert compiles(tmp_path / "a").returncode == 0
    # the source includes "piezoid_ctl.h" from its own directory first: move it aside
    (tmp_path / "a/piezoid_ctl.h").rename(tmp_path / "a_h")
    r = compiles(tmp_path / "b")
    assert r.returncode != 0 and "is not the header written with piezoid_ctl.c" in r.stderr


def test_api_multi_file_save_is_one_set(tmp_path):
    with output_set([tmp_path / "x.txt", tmp_path / "y.txt"]):
        from piezoid.artifacts import write_atomic

        write_atomic(tmp_path / "x.txt", "1\n")
        write_atomic(tmp_path / "y.txt", "2\n")
        assert not (tmp_path / "x.txt").exists()  # staged until the block ends
    assert (tmp_path / "x.txt").read_text() == "1\n"
    assert len(list(tmp_path.glob(".piezoid-set-*.json"))) == 1
    with pytest.raises(RuntimeError), output_set():
        write_atomic(tmp_path / "z.txt", "3\n")
        raise RuntimeError("a bug")
    assert not (tmp_path / "z.txt").exists() and _leftovers(tmp_path) == []
