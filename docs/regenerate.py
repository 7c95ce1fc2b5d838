"""Regenerate every figure in docs/figures from datasets/stack-a (``make docs``).

The docs show only figures this script makes, so none can go stale: a test checks that
every image a docs page links is in :data:`FIGURES`. Run from the repository root:

    python docs/regenerate.py            # about two minutes on two cores

It runs the real commands (``piezoid fit-hysteresis --plot``, ``fit-plant --plot``,
``pipeline``), takes the report's own figures out of report.html, and, where Debian's
headless Chromium is installed, a screenshot of the report's first screen at 1280 px.
"""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "figures"
DATA = ROOT / "datasets" / "stack-a"

#: docs/figures file -> what makes it.
FIGURES = {
    "fit_hysteresis_loops.png": "piezoid fit-hysteresis ident_multirate.csv --model rdpi --plot",
    "fit_plant_bode.png": "piezoid fit-plant stepped_sine.csv --plot",
    "report_hysteresis_loops.png": "pipeline report: hysteresis_loops.png",
    "report_bode.png": "pipeline report: bode.png",
    "report_pole_map.png": "pipeline report: pole_map.png",
    "report_rmse_bars.png": "pipeline report: rmse_bars.png",
    "report_tracking.png": "pipeline report: tracking.png",
    "report_step_responses.png": "pipeline report: step_responses.png",
    "report_1280px.png": "headless Chromium screenshot of report.html at 1280 px",
}


def _piezoid(*args: str) -> None:
    cmd = [sys.executable, "-m", "piezoid", *args]
    print("+", " ".join(args), flush=True)
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)


def _report_images(html: str) -> dict[str, bytes]:
    found = re.findall(r"<img alt='([^']+)' src='data:image/png;base64,([^']+)'>", html)
    return {alt: base64.b64decode(data) for alt, data in found}


def _screenshot(report: Path, target: Path) -> bool:
    chromium = shutil.which("chromium")
    if chromium is None:
        print("chromium absent: report_1280px.png kept as it is", file=sys.stderr)
        return False
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [
                chromium,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--hide-scrollbars",
                f"--user-data-dir={profile}",
                "--window-size=1280,1100",
                f"--screenshot={target}",
                report.resolve().as_uri(),
            ],
            check=True,
            capture_output=True,
            timeout=120,
        )
    return True


def main() -> None:
    """Write every figure of :data:`FIGURES` into docs/figures."""
    OUT.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="piezoid-docs-") as tmp:
        t = Path(tmp)
        _piezoid(
            "fit-hysteresis",
            str(DATA / "ident_multirate.csv"),
            "--model",
            "rdpi",
            "-o",
            str(t / "rdpi.json"),
            "--validate",
            str(DATA / "sine_100hz.csv"),
            "--plot",
            str(OUT / "fit_hysteresis_loops.png"),
            "--overwrite",
        )
        _piezoid(
            "fit-plant",
            str(DATA / "stepped_sine.csv"),
            "-o",
            str(t / "plant.json"),
            "--plot",
            str(OUT / "fit_plant_bode.png"),
            "--overwrite",
        )
        _piezoid("pipeline", str(DATA), "-o", str(t / "out"), "--no-progress")
        report = t / "out" / "report.html"
        for alt, png in _report_images(report.read_text(encoding="utf-8")).items():
            name = f"report_{alt}"
            if name in FIGURES:
                (OUT / name).write_bytes(png)
        _screenshot(report, OUT / "report_1280px.png")
    missing = [n for n in FIGURES if not (OUT / n).exists()]
    if missing:
        sys.exit(f"docs/regenerate.py: not made: {', '.join(missing)}")
    print(f"wrote {len(FIGURES)} figures into {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
