"""Plots of computed results (matplotlib, headless). Compute first, plot after.

Each function draws on an axes it is given (or a new figure) and returns the figure;
:func:`figure_png` renders a figure to PNG bytes for atomic writing or embedding.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from piezoid.design.prediction import Prediction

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
    for i, (ax, (title, x, meas, model)) in enumerate(zip(axes.flat, panels, strict=False)):
        plot_hysteresis_loop(
            x, meas, model, title=title, x_label=x_label, y_label=y_label, ax=ax, legend=i == 0
        )
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig


def plot_hysteresis_loop(
    x, measured, modelled, *, title: str, x_label: str, y_label: str, ax=None, legend: bool = True
):
    """Measured and modelled loop on one axis (a new figure when ``ax`` is None); returns ax."""
    if ax is None:
        plt = _pyplot()
        _, ax = plt.subplots(figsize=(4.8, 3.8))
    ax.plot(x, measured, color="0.6", lw=1.0, label="measured")
    ax.plot(x, modelled, color="C0", lw=0.9, ls="--", label="model")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=8)
    return ax


def figure_png(fig, dpi: int = 110) -> bytes:
    """Render a figure to PNG bytes and close it."""
    import io

    plt = _pyplot()
    buf = io.BytesIO()
    # bbox "tight": rotated or long tick labels are kept inside the image, not clipped
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None}, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def plot_bode(frf, num, den, *, title: str = "", delay_s: float = 0.0):
    """Bode plot of a measured FRF and a fitted model, with the coherence when present.

    ``delay_s`` is the model's dead time [s]: its phase ``-ω τ`` is drawn with the model,
    so a fit with a delay is compared with the data as it was fitted.
    """
    from piezoid.plant.invfreqs import freqresp

    plt = _pyplot()
    rows = 3 if frf.coherence is not None else 2
    fig, axes = plt.subplots(rows, 1, figsize=(6.4, 2.4 * rows), sharex=True)
    f = frf.freq_hz
    fine = np.geomspace(f.min(), f.max(), 600)
    model = freqresp(num, den, 2 * np.pi * fine) * np.exp(-2j * np.pi * fine * delay_s)
    label = f"model (dead time {delay_s * 1e6:.4g} µs)" if delay_s > 0 else "model"
    axes[0].semilogx(f, frf.mag_db, ".", color="0.4", ms=3, label=f"measured ({frf.method})")
    axes[0].semilogx(fine, 20 * np.log10(np.abs(model)), color="C0", lw=1.2, label=label)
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


def plot_loops(panels):
    """Hysteresis loops: (title, x, y, x_label, y_label) per panel."""
    plt = _pyplot()
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False)
    for ax, (title, x, y, xl, yl) in zip(axes.flat, panels, strict=True):
        ax.plot(x, y, lw=0.9)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_traces(t, ref, outputs: dict, *, title: str):
    """Reference and outputs (top) and tracking errors (bottom) per configuration."""
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True)
    a1.plot(t, ref, color="k", lw=1.0, label="reference")
    for name, y in outputs.items():
        a1.plot(t, y, lw=0.8, label=name)
        a2.plot(t, ref - y, lw=0.8, label=name)
    a1.set_ylabel("displacement [um]")
    a2.set_ylabel("error [um]")
    a2.set_xlabel("time [s]")
    a1.set_title(title, fontsize=9)
    a1.legend(fontsize=7, ncol=2)
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def _family(name: str) -> str:
    """The controller family of a configuration name (``pid + feedforward`` -> ``pid``)."""
    return name.split(" + ")[0]


def plot_traces_by_family(t, ref, outputs: dict, *, title: str):
    """One panel per controller family: its tracking errors with and without feedforward.

    The feedforward-only run is drawn in every panel (grey) as the common baseline.
    """
    plt = _pyplot()
    base = outputs.get("feedforward only")
    fams: dict[str, dict] = {}
    for name, y in outputs.items():
        if name != "feedforward only":
            fams.setdefault(_family(name), {})[name] = y
    if not fams:
        fams = {"feedforward only": {}}
    n = len(fams)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(4.0 * cols, 2.8 * rows), sharex=True, squeeze=False
    )
    for ax, (fam, runs) in zip(axes.flat, fams.items(), strict=False):
        if base is not None:
            ax.plot(t, ref - base, color="0.7", lw=0.8, label="feedforward only")
        for name, y in runs.items():
            ax.plot(t, ref - y, lw=0.8, label=name)
        ax.set_title(fam, fontsize=9)
        ax.set_ylabel("error [um]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_rmse_bars(runs: dict[str, dict[str, dict]], references: Sequence[str]):
    """RMSE [µm] per configuration (bars) and reference (groups), log scale."""
    plt = _pyplot()
    refs = [r for r in references if r in runs]
    names = list(dict.fromkeys(n for r in refs for n in runs[r]))
    fig, ax = plt.subplots(figsize=(min(12.0, max(7.0, 0.12 * len(names) * len(refs))), 4.0))
    width = 0.8 / max(len(refs), 1)
    x = np.arange(len(names))
    positive = False
    for i, r in enumerate(refs):
        vals = [
            runs[r][n].get("rmse", np.nan) if runs[r].get(n, {}).get("bounded") else np.nan
            for n in names
        ]
        positive = positive or any(np.isfinite(v) and v > 0 for v in vals)
        ax.bar(x + (i - (len(refs) - 1) / 2) * width, vals, width, label=r)
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=40, ha="right", fontsize=7)
    if positive:
        ax.set_yscale("log")
    else:
        # no bounded loop left a finite RMSE: an empty linear axis, and say so
        ax.text(0.5, 0.5, "no bounded loop", transform=ax.transAxes, ha="center")
    ax.set_ylabel("RMSE [µm]")
    ax.grid(alpha=0.3, axis="y")
    # above the axes, so no bar hides behind it
    ax.legend(fontsize=7, ncol=max(len(refs), 1), loc="lower center", bbox_to_anchor=(0.5, 1.0))
    fig.tight_layout()
    return fig


#: Markers of the pole map: one per design (filled or line) and one per pattern (open),
#: so no two legend entries look alike even in grey print.
DESIGN_MARKERS = ("x", "+", "^", "v", "s", "D", "*", "P", "X", "<")
PATTERN_MARKERS = ("o", "h", "p", "8")


def plot_pole_map(designs: dict, pattern: dict):
    """Closed-loop poles per design [rad/s] and the Butterworth patterns they were matched to."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 4.6))
    colour = {}
    for i, (name, poles) in enumerate(designs.items()):
        p = np.asarray(poles, dtype=complex)
        (line,) = ax.plot(
            p.real, p.imag, DESIGN_MARKERS[i % len(DESIGN_MARKERS)], ms=7, mew=1.4, label=name
        )
        colour[name] = line.get_color()
    for i, (name, (wb, poles)) in enumerate(pattern.items()):
        th = np.linspace(np.pi / 2, 3 * np.pi / 2, 200)
        ax.plot(wb * np.cos(th), wb * np.sin(th), color="0.7", lw=0.8)
        p = np.asarray(poles, dtype=complex)
        ax.plot(
            p.real,
            p.imag,
            PATTERN_MARKERS[i % len(PATTERN_MARKERS)],
            mfc="none",
            color=colour.get(name, "0.3"),
            ms=9,
            label=f"{name} pattern",
        )
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("Re [rad/s]")
    ax.set_ylabel("Im [rad/s]")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def report_images(
    val, plant_doc: dict, controllers: list, forward=None, ts: float = 2e-4
) -> dict[str, bytes]:
    """The report's PNG images from computed validation results."""
    from piezoid.plant.frf import FRF

    images: dict[str, bytes] = {}
    panels = []
    if forward is not None:
        t = np.arange(round(1.0 / ts)) * ts
        u = 75.0 - 70.0 * np.cos(2 * np.pi * t)
        panels.append(
            (
                "forward model, 1 Hz full-range sine",
                u,
                forward.predict(u, ts),
                "voltage [V]",
                "displacement [um]",
            )
        )
    tri = val.traces.get("triangle_5hz", {})
    for name in ("feedforward only", *[n for n in tri if n.endswith("+ feedforward")][:1]):
        if name in tri and tri[name].bounded:
            res = tri[name]
            panels.append(
                (f"compensated loop: {name}", res.r, res.y, "reference [um]", "displacement [um]")
            )
    if not panels:
        panels.append(("no hysteresis model", np.zeros(2), np.zeros(2), "-", "-"))
    images["hysteresis_loops.png"] = figure_png(plot_loops(panels))
    f = plant_doc["frf"]
    coh = np.asarray(f["coherence"]) if "coherence" in f else None
    frf = FRF(
        np.asarray(f["freq_hz"]),
        np.asarray(f["re"]) + 1j * np.asarray(f["im"]),
        coh,
        f.get("method", "file"),
    )
    tf = plant_doc["tf"]
    images["bode.png"] = figure_png(
        plot_bode(frf, tf["num"], tf["den"], delay_s=float(tf.get("delay_s", 0.0) or 0.0))
    )
    from piezoid.design.butterworth import pattern_poles

    designs, patterns = {}, {}
    for c in controllers:
        poles = Prediction.of(c).closed_loop_poles
        if poles:
            designs[c["method"]] = poles
        if c["method"] in ("pavpf", "pvpf"):
            order = 6 if c["method"] == "pavpf" else 5
            wb = c["gains"]["omega_b"]
            patterns[c["method"]] = (wb, pattern_poles(order, wb))
    images["pole_map.png"] = figure_png(plot_pole_map(designs, patterns))
    for ref, name in (("step", "step_responses.png"), ("triangle_5hz", "tracking.png")):
        runs = val.traces.get(ref, {})
        outs = {k: v.y for k, v in runs.items() if v.bounded}
        t = next(iter(runs.values())).t if runs else np.zeros(1)
        r = next(iter(runs.values())).r if runs else np.zeros(1)
        images[name] = figure_png(plot_traces_by_family(t, r, outs, title=ref))
    bar_refs = ("triangle_5hz", "sine_1hz", "sine_5hz", "sine_10hz", "step")
    images["rmse_bars.png"] = figure_png(plot_rmse_bars(val.runs, bar_refs))
    return images
