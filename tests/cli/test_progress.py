"""Progress on stderr: a line per stage with the elapsed time, off unless asked or a tty."""

from __future__ import annotations

import io
import re
import subprocess
import sys

from click.testing import CliRunner
from conftest import DATASETS

from piezoid import progress
from piezoid.cli.main import cli
from piezoid.cli.progress import StderrProgress, progress_enabled

LOG = str(DATASETS / "stack-a" / "ident_two_tone.csv")
ELAPSED = re.compile(r"^\[\s*\d+\.\d s\] ", re.M)


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_lines_carry_the_elapsed_time_and_counted_stages_their_count():
    out = io.StringIO()
    with progress.reporting(StderrProgress(out)):
        progress.stage("plant")
        for k in range(101):
            progress.advance("loops", k, 100)
    lines = out.getvalue().splitlines()
    assert all(ELAPSED.match(line) for line in lines), lines
    assert lines[0].endswith("plant")
    # a log file gets the start, every tenth and the end, not 101 lines
    assert [ln.split()[-1] for ln in lines[1:]] == [f"{10 * k}/100" for k in range(11)]


def test_a_terminal_gets_one_bar_redrawn_in_place():
    out = _Tty()
    p = StderrProgress(out)
    with progress.reporting(p):
        for k in range(6):
            progress.advance("designs", k, 5)
    text = out.getvalue()
    assert "\r" in text and text.count("\n") == 1  # one line, ended when the bar is full
    assert "[########################] 5/5" in text


def test_without_a_reporter_nothing_is_called():
    with progress.reporting(None):
        progress.stage("silent")  # no callback: must not fail, prints nothing


def test_enabled_on_a_terminal_unless_quiet_and_when_forced():
    tty, pipe = _Tty(), io.StringIO()
    assert progress_enabled(None, 0, tty) and not progress_enabled(None, -1, tty)
    assert not progress_enabled(None, 0, pipe)
    assert progress_enabled(True, -1, pipe) and not progress_enabled(False, 0, tty)


def test_compare_hysteresis_reports_progress_only_when_asked():
    args = ["compare-hysteresis", LOG, "--models", "pi,mpi"]
    quiet = CliRunner().invoke(cli, args)  # stderr is not a terminal here
    assert quiet.exit_code == 0, quiet.output
    assert not ELAPSED.search(quiet.stderr)
    loud = CliRunner().invoke(cli, [*args, "--progress"])
    assert loud.exit_code == 0, loud.output
    assert "fitting mpi 1/2" in loud.stderr and ELAPSED.search(loud.stderr)
    assert not ELAPSED.search(loud.stdout)  # the table on stdout stays clean
    assert loud.stdout.splitlines()[0] == quiet.stdout.splitlines()[0]


def test_the_hook_needs_no_click():
    code = "import sys, piezoid.progress; print('click' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "False"
