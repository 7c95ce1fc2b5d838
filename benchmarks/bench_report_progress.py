"""Cost of progress reporting and of the report's presentation (issue 27), same run.

Goal: neither slows ``pipeline datasets/stack-a`` by more than 5 %. Measured in one
process, CPU time (``time.process_time``, steadier than wall time on a shared machine):

* the pipeline with progress off and on, alternated, best of two each (a terminal bar
  drawn into a buffer that claims to be a terminal, so every redraw is paid for);
* the presentation work of the report: the document's tables (units, splits, headline,
  the plant-departure bands), the HTML, and the figures with and without the
  ``bbox_inches="tight"`` that keeps labels unclipped.
"""

from __future__ import annotations

import io
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def _pipeline(out: Path, reporter=None) -> float:
    from piezoid import progress
    from piezoid.pipeline import run_pipeline

    out.mkdir()
    t0 = time.process_time()
    with progress.reporting(reporter):
        run_pipeline(REPO / "datasets" / "stack-a", out)
    return time.process_time() - t0


def main() -> None:
    from piezoid.cli.progress import StderrProgress

    with tempfile.TemporaryDirectory() as d:
        # alternated, best of two each: the first run also pays for imports and caches
        offs, ons = [], []
        for k in range(2):
            offs.append(_pipeline(Path(d) / f"off{k}"))
            tty = _Tty()
            ons.append(_pipeline(Path(d) / f"on{k}", StderrProgress(tty, bar=True)))
        off, on = min(offs), min(ons)
        redraws = tty.getvalue().count("\r")

        from piezoid.artifacts import load_artifact
        from piezoid.validate import report_tables as rt
        from piezoid.validate.report_html import render_html

        doc = load_artifact(Path(d) / "off0" / "report.json", "report")
        plant = load_artifact(Path(d) / "off0" / "plant.json", "plant-model")
        hyst = [
            load_artifact(Path(d) / "off0" / "hysteresis.json"),
            load_artifact(Path(d) / "off0" / "hysteresis.inverse.json"),
        ]
        html = (Path(d) / "off0" / "report.html").read_text(encoding="utf-8")
        images = {"x.png": b"\x89PNG"}
        t0 = time.process_time()
        for _ in range(10):
            rt.loop_tables(doc["runs"], {})
            rt.hysteresis_tables(hyst)
            rt.plant_departure_table(plant)
            rt.headline_sentence(doc["runs"]["triangle_5hz"], "triangle_5hz", True, 0)
            render_html(doc, {k: images["x.png"] for k in _images(doc)})
        tables = (time.process_time() - t0) / 10
        tight, plain = _figure_cost()
    print("bench_report_progress: pipeline datasets/stack-a, CPU time, one process")
    print(f"  progress off {off:7.2f} s (runs: {', '.join(f'{v:.2f}' for v in offs)})")
    print(
        f"  progress on  {on:7.2f} s (runs: {', '.join(f'{v:.2f}' for v in ons)}; "
        f"{100 * (on / off - 1):+.1f} %, {redraws} bar redraws; goal < +5 %)"
    )
    print(
        f"  report tables + HTML {1e3 * tables:.1f} ms ({100 * tables / off:.2f} % of the "
        f"pipeline); report HTML {len(html) / 1e6:.2f} MB"
    )
    print(
        f"  six report figures: {tight:.2f} s with bbox tight, {plain:.2f} s without "
        f"({100 * (tight - plain) / off:+.2f} % of the pipeline)"
    )


def _images(doc: dict) -> list[str]:
    return [i for sec in doc["sections"].values() for i in sec.get("images", [])]


def _figure_cost() -> tuple[float, float]:
    """CPU time [s] to render six report-sized figures to PNG, with and without bbox tight."""
    import numpy as np

    from piezoid.validate.plots import _pyplot, figure_png

    plt = _pyplot()

    def fig():
        f, ax = plt.subplots(figsize=(7.0, 4.0))
        x = np.linspace(0, 1, 2000)
        for k in range(14):
            ax.plot(x, np.sin(2 * np.pi * (k + 1) * x), lw=0.8, label=f"configuration {k}")
        ax.set_xticks(np.arange(14) / 14)
        ax.set_xticklabels([f"backstepping + feedforward {k}" for k in range(14)], rotation=40)
        ax.legend(fontsize=6)
        f.tight_layout()
        return f

    t0 = time.process_time()
    for _ in range(6):
        figure_png(fig())
    tight = time.process_time() - t0
    t0 = time.process_time()
    for _ in range(6):
        f = fig()
        f.savefig(io.BytesIO(), format="png", dpi=110)
        plt.close(f)
    return tight, time.process_time() - t0


if __name__ == "__main__":
    main()
