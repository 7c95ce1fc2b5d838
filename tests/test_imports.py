"""`import piezoid` and `piezoid --help` stay light."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("matplotlib", "pandas", "scipy.optimize", "control")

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
