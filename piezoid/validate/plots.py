"""Plots of computed results (matplotlib, headless). Compute first, plot after.

Each function draws on an axes it is given (or a new figure) and returns the figure;
:func:`figure_png` renders a figure to PNG bytes for atomic writing or embedding.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["figure_png", "plot_hysteresis_fits"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_hysteresis_fits(
    panels: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray]],
    *,
    x_label: str,
    y_label: str,
):
    """One panel per data set: measured and modelled loops (output against input).

    Parameters
    ----------
    panels : sequence of (title, x, measured, modelled)
    x_label, y_label : str
        Axis labels with units.
    """
    plt = _pyplot()
    n = len(panels)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    for ax, (title, x, meas, model) in zip(axes.flat, panels, strict=False):
        ax.plot(x, meas, color="0.6", lw=1.0, label="measured")
        ax.plot(x, model, color="C0", lw=0.9, ls="--", label="model")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def figure_png(fig, dpi: int = 110) -> bytes:
    """Render a figure to PNG bytes and close it."""
    import io

    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()
