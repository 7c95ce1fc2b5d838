"""Figures of a walking-stage validation (matplotlib, Agg), as PNG bytes for the report."""

from __future__ import annotations

import numpy as np

from piezoid.validate.plots import figure_png, plot_traces
from piezoid.validate.type1 import SINE_SCORED_PERIODS, WalkingValidation

__all__ = ["walking_images"]


def _ptp_figure(val: WalkingValidation, move: float):
    from piezoid.validate.plots import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    band = val.settings["band_um"]
    for (name, m), run in val.traces["ptp"].items():
        if m == move and run.bounded:
            ax.plot(run.t, np.abs(move - run.y), lw=0.8, label=name)
    ax.axhline(band, color="k", lw=0.8, ls="--", label=f"band {band:g} um")
    ax.set_yscale("log")
    ax.set_ylim(bottom=band / 100)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|target - position| [um]")
    ax.set_title(f"{move:g} um point-to-point move (fhan-shaped)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def walking_images(val: WalkingValidation) -> dict[str, bytes]:
    """``ptp_<move>um.png`` for the largest move and ``sine.png`` (last scored periods)."""
    images: dict[str, bytes] = {}
    moves = val.settings["moves_um"]
    if moves and val.traces["ptp"]:
        big = max(moves, key=abs)
        images[f"ptp_{big:g}um.png"] = figure_png(_ptp_figure(val, big))
    runs = val.traces["sine"]
    if runs:
        first = next(iter(runs.values()))
        n = round(SINE_SCORED_PERIODS / val.settings["sine_hz"] / (first.t[1] - first.t[0]))
        outputs = {k: r.y[-n:] for k, r in runs.items() if r.bounded}
        fig = plot_traces(
            first.t[-n:], first.r[-n:], outputs, title="sine tracking, last scored periods"
        )
        images["sine.png"] = figure_png(fig)
    return images
