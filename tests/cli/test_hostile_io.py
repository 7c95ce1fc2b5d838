"""Hostile runs that need a real process: pipes, FIFOs, full disks, signals, device nodes.

Each catalogue entry gives how the command is run, its exit code and the first stderr
line (a regular expression; None: nothing on stderr). Every entry runs in a fresh
directory, and a failing run may neither create nor change a file there. The classes:
device nodes and FIFOs as outputs, concatenated logs, inputs that can be read only once
(pipes, FIFOs with a writer, process substitution), stdout closed or full, SIGTERM, and
a kill between two files of a set (the set stays whole: tests/test_publish.py runs
that one before every step of the publication).
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from piezoid.cli.main import cli

P = r"piezoid: error: "
DATASETS = Path(__file__).resolve().parents[2] / "datasets"


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("io")
    r = CliRunner().invoke(
        cli,
        [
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
            str(d / "h.csv"),
        ],
    )
    assert r.exit_code == 0, r.output
    text = (d / "h.csv").read_text()
    (d / "cat.csv").write_text(text + text)  # two logs, one after the other
    return d


def _hashes(d: Path) -> dict[str, str]:
    return {
        str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(d.rglob("*"))
        if p.is_file() and not p.is_symlink()
    }


def _env() -> dict[str, str]:
    return {**os.environ, "OPENBLAS_NUM_THREADS": "1"}


PIEZOID = [sys.executable, "-m", "piezoid"]


def _fifo_writer(path: Path, data: bytes) -> threading.Thread:
    def write() -> None:
        with open(path, "wb") as fh:  # blocks until the reader opens it
            fh.write(data)

    t = threading.Thread(target=write, daemon=True)
    t.start()
    return t


def run_plain(argv: str, d: Path) -> tuple[int, str]:
    r = subprocess.run(
        [*PIEZOID, *argv.split()],
        cwd=d,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    return r.returncode, r.stderr


def run_stdout_closed(argv: str, d: Path) -> tuple[int, str]:
    """The reader of stdout is gone before the command prints (``| head -1`` at its limit)."""
    proc = subprocess.Popen(
        [*PIEZOID, *argv.split()], cwd=d, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.close()
    with proc.stderr:
        err = proc.stderr.read().decode()
    return proc.wait(timeout=120), err


def run_head(argv: str, d: Path) -> tuple[int, str]:
    """Through a real shell pipe into ``head -1`` (the exit status of piezoid's side)."""
    script = (
        f"{shlex_join([*PIEZOID, *argv.split()])} | head -1 >/dev/null; exit ${{PIPESTATUS[0]}}"
    )
    r = subprocess.run(
        ["bash", "-c", script],
        cwd=d,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    return r.returncode, r.stderr


def shlex_join(parts: list[str]) -> str:
    import shlex

    return " ".join(shlex.quote(p) for p in parts)


def run_dev_full(argv: str, d: Path) -> tuple[int, str]:
    with open("/dev/full", "w") as full:
        r = subprocess.run(
            [*PIEZOID, *argv.split()],
            cwd=d,
            env=_env(),
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
            check=False,
        )
    return r.returncode, r.stderr


def run_stdin_pipe(argv: str, d: Path) -> tuple[int, str]:
    """The log arrives on a pipe (``/dev/stdin``), so it can be read only once."""
    data = (d / "h.csv").read_bytes()
    r = subprocess.run(
        [*PIEZOID, *argv.split()],
        cwd=d,
        env=_env(),
        input=data,
        capture_output=True,
        timeout=120,
        check=False,
    )
    return r.returncode, r.stderr.decode()


def run_process_substitution(argv: str, d: Path) -> tuple[int, str]:
    script = shlex_join([*PIEZOID, *argv.split()]).replace("SUBST", "<(cat h.csv)")
    r = subprocess.run(
        ["bash", "-c", script],
        cwd=d,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    return r.returncode, r.stderr


def run_fifo_input(argv: str, d: Path) -> tuple[int, str]:
    """A FIFO with a writer that writes once and closes: the reader must not hang."""
    fifo = d / "in.fifo"
    os.mkfifo(fifo)
    writer = _fifo_writer(fifo, (d / "h.csv").read_bytes())
    try:
        return run_plain(argv, d)
    finally:
        writer.join(timeout=5)
        fifo.unlink()


def run_fifo_output(argv: str, d: Path) -> tuple[int, str]:
    fifo = d / "out.fifo"
    os.mkfifo(fifo)
    try:
        code, err = run_plain(argv, d)
        assert fifo.is_fifo()  # still the FIFO, not replaced by a file
        return code, err
    finally:
        fifo.unlink()


def run_device_node(argv: str, d: Path) -> tuple[int, str]:
    """``mknod n c 1 3`` (a /dev/null twin; needs root, as in CI)."""
    node = d / "n"
    try:
        os.mknod(node, 0o666 | 0o020000, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("mknod not permitted here")
    try:
        code, err = run_plain(argv, d)
        assert node.is_char_device()  # not replaced by a regular file
        return code, err
    finally:
        node.unlink()


def run_sigterm(argv: str, d: Path) -> tuple[int, str]:
    """SIGTERM while the command works (what ``timeout`` and CI send)."""
    proc = subprocess.Popen(
        [*PIEZOID, *argv.split()],
        cwd=d,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(4.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


def run_kill_in_set(argv: str, d: Path) -> tuple[int, str]:
    """SIGKILL after the first file of a two-file set is staged; the next run cleans up."""
    r = subprocess.run(
        [*PIEZOID, *argv.split()],
        cwd=d,
        capture_output=True,
        text=True,
        env={**_env(), "PIEZOID_TEST_KILL_AT": "2"},
        timeout=120,
        check=False,
    )
    assert r.returncode == -signal.SIGKILL
    assert list(d.glob(".piezoid-stage-*")), "the killed run left its staging folder"
    code, err = run_plain(argv, d)  # the next run: finds and removes it, then works
    assert not list(d.glob(".piezoid-stage-*"))
    return code, err


CATALOGUE: list[dict] = [
    # device nodes, FIFOs and directories are not files: refused with or without --overwrite
    {
        "id": "dev-null-overwrite",
        "run": run_plain,
        "argv": "convert h.csv -o /dev/null --overwrite",
        "exit": 2,
        "first": P + r"/dev/null: is a character device, not a regular file; refusing to replace "
        r"it \(with or without --overwrite\)",
    },
    {
        "id": "mknod-char-device",
        "run": run_device_node,
        "argv": "convert h.csv -o n --overwrite",
        "exit": 2,
        "first": P + r"n: is a character device, not a regular file; .*",
    },
    {
        "id": "fifo-as-output",
        "run": run_fifo_output,
        "argv": "info h.csv -o out.fifo --overwrite",
        "exit": 2,
        "first": P + r"out\.fifo: is a FIFO \(named pipe\), not a regular file; .*",
    },
    {
        "id": "plot-to-dev-null",
        "run": run_plain,
        "argv": "fit-hysteresis h.csv -o m.json --plot /dev/null --overwrite",
        "exit": 2,
        "first": P + r"/dev/null: is a character device, not a regular file; .*",
    },
    # concatenated logs: an error naming the line, unless --concatenated
    {
        "id": "concatenated-info",
        "run": run_plain,
        "argv": "info cat.csv",
        "exit": 1,
        "first": P + r"cat\.csv: line \d+: the header line 't_s,u_V,y_um' again after data rows: "
        r"two logs written one after the other\? pass --concatenated .*",
    },
    {
        "id": "concatenated-fit",
        "run": run_plain,
        "argv": "fit-hysteresis cat.csv -o q.json",
        "exit": 1,
        "first": P + r"cat\.csv: line \d+: the header line .* again after data rows.*",
    },
    {
        "id": "concatenated-read-as-one",
        "run": run_plain,
        "argv": "info cat.csv --concatenated",
        "exit": 0,
        "first": r"warning: cat\.csv: line \d+: part 2 \(t from 0\) shifted by 1 to go on after "
        r"the previous part",
    },
    # inputs that can be read only once
    {
        "id": "stdin-pipe",
        "run": run_stdin_pipe,
        "argv": "info /dev/stdin",
        "exit": 0,
        "first": None,
    },
    {
        "id": "process-substitution",
        "run": run_process_substitution,
        "argv": "info SUBST",
        "exit": 0,
        "first": None,
    },
    {
        "id": "fifo-with-writer",
        "run": run_fifo_input,
        "argv": "info in.fifo",
        "exit": 0,
        "first": None,
    },
    {
        "id": "fifo-fit",
        "run": run_fifo_input,
        "argv": "fit-hysteresis in.fifo -o m.json",
        "exit": 0,
        "first": None,
    },
    # stdout closed by its reader: quiet, exit 141 (a Unix tool ended by SIGPIPE)
    {
        "id": "stdout-closed-info",
        "run": run_stdout_closed,
        "argv": "info --json h.csv",
        "exit": 141,
        "first": None,
    },
    {
        "id": "stdout-closed-compare",
        "run": run_stdout_closed,
        "argv": "compare-hysteresis h.csv --models pi,mpi",
        "exit": 141,
        "first": None,
    },
    # stdout on a full device: one clear line
    {
        "id": "stdout-dev-full",
        "run": run_dev_full,
        "argv": "info h.csv",
        "exit": 1,
        "first": P + r"stdout: cannot write the results \(No space left on device\)",
    },
    # signals
    {
        "id": "sigterm-during-pipeline",
        "run": run_sigterm,
        "argv": f"pipeline {DATASETS / 'stack-a'} -o out",
        "exit": 130,
        "first": P + r"interrupted \(SIGTERM\); outputs not yet published were removed",
    },
    # a kill between two files of a set, then the next run
    {
        "id": "kill-between-set-files",
        "run": run_kill_in_set,
        "argv": "fit-hysteresis h.csv --direction both -o m.json",
        "exit": 0,
        "first": r"piezoid: warning: removed the unfinished outputs of an interrupted run .*",
    },
]


def test_catalogue_ids_are_unique():
    ids = [c["id"] for c in CATALOGUE]
    assert len(ids) == len(set(ids)) >= 15


@pytest.mark.parametrize("case", CATALOGUE, ids=[c["id"] for c in CATALOGUE])
def test_hostile_io(case, base, tmp_path):
    d = tmp_path / "w"
    shutil.copytree(base, d)
    before = _hashes(d)
    code, err = case["run"](case["argv"], d)
    lines = [ln for ln in err.splitlines() if not ln.startswith("piezoid-step")]
    assert code == case["exit"], err
    if case["first"] is None:
        assert lines == [], err
    else:
        assert lines and re.fullmatch(case["first"], lines[0]), lines
    assert "Traceback" not in err and "internal error" not in err
    after = _hashes(d)
    if case["exit"] != 0:  # nothing written, nothing changed
        assert after == before
    else:  # only new files; the inputs as they were
        assert {k: v for k, v in after.items() if k in before} == before
    assert not [p for p in d.rglob("*") if ".piezoid-stage-" in p.name or p.suffix == ".tmp"]


def test_head_of_a_long_output_is_quiet(base, tmp_path):
    d = tmp_path / "w"
    shutil.copytree(base, d)
    code, err = run_head("compare-hysteresis h.csv --models pi,mpi --json", d)
    assert code in (0, 141) and err == "", err
