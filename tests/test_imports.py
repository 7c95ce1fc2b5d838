"""`import piezoid` and `piezoid --help` stay light."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = (
    "matplotlib",
    "pandas",
    "scipy.optimize",
    "control",
    "sqlalchemy",
    "alembic",
    "distributed",
)

PROBE = """
import json, sys
import piezoid
after_import = sorted(m for m in {heavy!r} if m in sys.modules)
from piezoid.cli.main import cli
try:
    cli(["--help"], prog_name="piezoid")
except SystemExit:
    pass
after_help = sorted(m for m in {heavy!r} if m in sys.modules)
print(json.dumps([after_import, after_help]), file=sys.stderr)
"""


def test_no_heavy_modules_at_startup():
    r = subprocess.run(
        [sys.executable, "-c", PROBE.format(heavy=HEAVY)],
        capture_output=True,
        text=True,
        check=True,
    )
    after_import, after_help = json.loads(r.stderr.strip().splitlines()[-1])
    assert after_import == []
    assert after_help == []


def test_help_imports_no_numpy():
    probe = (
        "import sys\n"
        "from piezoid.cli.main import cli\n"
        "try:\n    cli(['--help'], prog_name='piezoid')\nexcept SystemExit:\n    pass\n"
        "print('numpy' in sys.modules, file=sys.stderr)\n"
    )
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    # the command list builds every command's short help: none may pull numpy in
    assert r.stderr.strip().splitlines()[-1] == "False"


def test_golden_update_refused_under_ci(tmp_path):
    import os
    from pathlib import Path

    test = tmp_path / "test_g.py"
    test.write_text("from conftest import update_golden\n\n\ndef test_g():\n    update_golden()\n")
    (tmp_path / "conftest.py").write_text((Path(__file__).parent / "conftest.py").read_text())
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(test)]
    env = {**os.environ, "PIEZOID_UPDATE_GOLDEN": "1", "CI": "true"}
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 1 and "refused under CI=true" in r.stdout
    env["CI"] = "false"
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stdout
