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


def plot_bode(frf, num, den, *, title: str = ""):
    """Bode plot of a measured FRF and a fitted model, with the coherence when present."""
    from piezoid.plant.invfreqs import freqresp

    plt = _pyplot()
    rows = 3 if frf.coherence is not None else 2
    fig, axes = plt.subplots(rows, 1, figsize=(6.4, 2.4 * rows), sharex=True)
    f = frf.freq_hz
    fine = np.geomspace(f.min(), f.max(), 600)
    model = freqresp(num, den, 2 * np.pi * fine)
    axes[0].semilogx(f, frf.mag_db, ".", color="0.4", ms=3, label=f"measured ({frf.method})")
    axes[0].semilogx(fine, 20 * np.log10(np.abs(model)), color="C0", lw=1.2, label="model")
    axes[0].set_ylabel("magnitude [dB]")
    axes[0].legend(fontsize=8)
    phase_m = np.degrees(np.unwrap(np.angle(model)))
    phase_d = frf.phase_deg
    # align the model's unwrapped phase with the data's at the lowest frequency
    shift = 360.0 * np.round((phase_d[0] - np.interp(f[0], fine, phase_m)) / 360.0)
    axes[1].semilogx(f, phase_d, ".", color="0.4", ms=3)
    axes[1].semilogx(fine, phase_m + shift, color="C0", lw=1.2)
    axes[1].set_ylabel("phase [deg]")
    if frf.coherence is not None:
        axes[2].semilogx(f, frf.coherence, color="C2", lw=1.0)
        axes[2].set_ylabel("coherence")
        axes[2].set_ylim(0, 1.05)
    axes[-1].set_xlabel("frequency [Hz]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    if title:
        axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    return fig
