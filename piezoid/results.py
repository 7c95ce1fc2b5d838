"""Typed results of the Python API, and the artifact builders the CLI shares with it.

Each result wraps one artifact document (the public JSON format) plus, when it was
just computed, the live objects behind it. Every result has ``to_artifact()`` (the
document, a plain dict) and ``save(path)`` (atomic JSON); :func:`load` turns a file
back into the result of its kind.

The ``*_artifact`` functions build the documents. The CLI commands, the pipeline and
the API all call them, so the same inputs give the same bytes whichever way a user
goes.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from piezoid.errors import ParameterError

__all__ = [
    "Compensation",
    "Design",
    "HysteresisFit",
    "PlantFit",
    "Validation",
    "hysteresis_artifact",
    "load",
    "plant_artifact",
    "report_json_path",
]


# ---------------------------------------------------------------- artifact builders


def hysteresis_artifact(
    fit: Any,
    train: Any,
    held_out: list[Any] = (),  # type: ignore[assignment]
    validation: list[dict[str, Any]] | None = None,
    train_range: tuple[float | None, float | None] = (None, None),
    *,
    uncertainty: dict[str, Any] | None = None,
    warnings: list[str] | None = None,
) -> dict[str, Any]:
    """The ``hysteresis-model`` artifact of a fit.

    Creep time constants and weights travel in ``fit.params`` and ``fit.info["creep"]``
    (from :func:`~piezoid.hysteresis.fitting.fit_log` with ``creep=``); bootstrap
    intervals are passed as ``uncertainty``.

    Parameters
    ----------
    fit : piezoid.hysteresis.fitting.HysteresisFit
        From :func:`piezoid.hysteresis.fitting.fit_log`.
    train : Log
        The data it was fitted on (after any channel and time selection).
    held_out : list of Log
        Validation logs.
    validation : list of dict, optional
        Their :func:`~piezoid.hysteresis.fitting.evaluate` entries; computed when not given.
    train_range : (float or None, float or None)
        The ``--train-range`` [s] that selected ``train``.
    uncertainty : dict, optional
        Bootstrap intervals
        (:func:`~piezoid.hysteresis.bootstrap.bootstrap_hysteresis`), stored as the
        artifact's ``uncertainty``.
    warnings : list of str, optional
        Reasons a poor fit was kept (``--accept-poor-fit``), stored as ``warnings``.
    """
    from piezoid.artifacts import make_artifact
    from piezoid.hysteresis.fitting import evaluate

    held_out = list(held_out)
    if validation is None:
        validation = [evaluate(fit, v) for v in held_out]
    fwd = fit.direction == "forward"
    prov = {
        **train.provenance(),
        "train_range_s": list(train_range),
        "n_train": train.n,
        "validation_files": [{"file": v.source, "sha256": v.sha256} for v in held_out],
    }
    body = {
        "model": fit.model_name,
        "direction": fit.direction,
        "params": fit.params,
        "metrics": {"train": fit.train, "validation": validation},
        "fit": fit.info,
        "warnings": list(warnings or []),
        "units": {
            "input": train.units["input" if fwd else "output"],
            "output": train.units["output" if fwd else "input"],
        },
    }
    if uncertainty is not None:
        body["uncertainty"] = uncertainty
    return make_artifact("hysteresis-model", body, provenance=prov)


def plant_artifact(
    pf: Any,
    method: str,
    provenance: dict[str, Any],
    *,
    weights: str,
    band_hz: tuple[float | None, float | None] = (None, None),
    extra: dict[str, Any] | None = None,
    uncertainty: dict[str, Any] | None = None,
    warnings: list[str] | None = None,
) -> dict[str, Any]:
    """The ``plant-model`` artifact of a plant fit.

    Parameters
    ----------
    pf : piezoid.plant.identify.PlantFit
    method : str
        FRF estimator used (``stepped-sine``, ``correlation``, ``broadband``, ``frf``).
    provenance : dict
        Where the data came from (a log's ``provenance()`` or an FRF file's name and hash).
    weights : str
        Fit weights used.
    band_hz : (float or None, float or None)
        Frequency band fitted [Hz].
    extra : dict, optional
        More fit options to record in the provenance (e.g. ``delay``).
    uncertainty : dict, optional
        Bootstrap intervals (:func:`~piezoid.plant.bootstrap.bootstrap_plant`), stored
        as the artifact's ``uncertainty``.
    warnings : list of str, optional
        Reasons a poor fit was kept (``--accept-poor-fit``), added to ``warnings``.
    """
    from piezoid.artifacts import make_artifact
    from piezoid.plant.identify import plant_body

    body = plant_body(pf)
    body["method"] = method
    if warnings:
        body["warnings"] = [*body.get("warnings", []), *warnings]
    if uncertainty is not None:
        body["uncertainty"] = uncertainty
    prov = {**provenance, "method": method, "weights": weights, "band_hz": list(band_hz)}
    prov.update(extra or {})
    return make_artifact("plant-model", body, provenance=prov)


# ---------------------------------------------------------------- typed results


def _is_axes(target: Any) -> bool:
    """True for a Matplotlib Axes (checked without importing Matplotlib)."""
    return hasattr(target, "plot") and hasattr(target, "figure") and hasattr(target, "set_xlabel")


def _finish_plot(fig: Any, target: Any) -> Any:
    """Save ``fig`` to ``target`` when it is a path (PNG, atomic) and return the path,
    else return the figure."""
    if target is None or _is_axes(target):
        return fig
    if not isinstance(target, (str, Path)):
        raise ParameterError(
            f"plot target must be a file path, a Matplotlib Axes or None, got {type(target)!r}"
        )
    import io

    import matplotlib.pyplot as plt

    from piezoid.artifacts import write_atomic

    out = Path(target)
    fmt = out.suffix.lstrip(".").lower() or "png"
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110, metadata={"Software": None} if fmt == "png" else None)
    plt.close(fig)
    write_atomic(out, buf.getvalue())
    return out


@dataclass(repr=False)
class _Result:
    """Shared part: the artifact document and where it lives on disk (if anywhere)."""

    doc: dict[str, Any]
    path: str | None = None

    def _summary(self) -> str:
        """One line that says what the result is (its repr without the class name)."""
        return self.doc.get("piezoid", "")

    def __repr__(self) -> str:
        where = f", path={self.path!r}" if self.path else ""
        return f"<{type(self).__name__} {self._summary()}{where}>"

    def _repr_html_(self) -> str:
        import html

        return (
            f"<div><b>{html.escape(type(self).__name__)}</b> {html.escape(self._summary())}</div>"
        )

    def to_artifact(self) -> dict[str, Any]:
        """The artifact document (a deep copy: editing it leaves the result alone)."""
        return copy.deepcopy(self.doc)

    def save(self, path: str | Path) -> Path:
        """Write the artifact atomically as JSON; returns the path."""
        from piezoid.artifacts import save_artifact

        save_artifact(path, self.doc)
        self.path = str(path)
        return Path(path)

    @property
    def provenance(self) -> dict[str, Any]:
        """Where the artifact came from (input files, hashes, sample period)."""
        return self.doc.get("provenance", {})

    @property
    def name(self) -> str:
        """The file name other artifacts record for this one (empty when never saved)."""
        return Path(self.path).name if self.path else ""

    @property
    def uncertainty(self) -> dict[str, Any] | None:
        """Bootstrap intervals (``bootstrap=N``; ``bootstrap_plant=True`` for a design).

        ``params`` maps each parameter to ``{"low", "high"}`` (in its own unit; vectors
        element by element) at coverage ``level``; ``n`` replicates from ``seed``.
        None when no bootstrap was asked for.
        """
        return self.doc.get("uncertainty")


@dataclass(repr=False)
class HysteresisFit(_Result):
    """A hysteresis model in one direction (a ``hysteresis-model`` artifact).

    ``predict(x)`` runs it on an input sampled at the identification log's period
    unless ``dt`` is given; ``metrics`` holds ``train`` and ``validation`` (RMSE and max
    error in the output's unit and in % of its span, R²).
    """

    predictor: Any = None
    train_log: Any = None
    held_out: list[Any] = field(default_factory=list)
    #: The library fit (:class:`piezoid.hysteresis.fitting.HysteresisFit`) when fresh.
    fit: Any = None

    @property
    def model(self) -> str:
        """``pi``, ``mpi``, ``rdpi`` or ``tdnn``."""
        return self.doc["model"]

    @property
    def direction(self) -> str:
        """``forward`` (voltage -> displacement) or ``inverse`` (displacement -> voltage)."""
        return self.doc["direction"]

    @property
    def params(self) -> dict[str, Any]:
        """The model parameters as stored in the artifact."""
        return self.doc["params"]

    @property
    def metrics(self) -> dict[str, Any]:
        """``{"train": {...}, "validation": [...]}`` (see :func:`piezoid.metrics.fit_metrics`)."""
        return self.doc["metrics"]

    @property
    def units(self) -> dict[str, str]:
        """Units of the model's input and output."""
        return self.doc.get("units", {})

    @property
    def dt(self) -> float | None:
        """Sample period of the identification log [s]."""
        return self.provenance.get("dt_s")

    def _predictor(self) -> Any:
        if self.predictor is None:
            from piezoid.hysteresis.fitting import model_from_artifact

            self.predictor = model_from_artifact(self.doc)
        return self.predictor

    def predict(self, x: Any, dt: float | None = None) -> Any:
        """The model output for input ``x`` (1-D) sampled at ``dt`` [s].

        Parameters
        ----------
        x : array_like
            Voltage [V] for a forward model, displacement [µm] for an inverse one.
        dt : float, optional
            Sample period [s]; default the identification log's (it matters for the
            rate-dependent and neural models only).
        """
        import numpy as np

        from piezoid.data import Log

        if isinstance(x, Log):
            if dt is None:
                dt = x.dt
            x = self._log_input(x)
        step = self.dt if dt is None else dt
        return self._predictor().predict(np.asarray(x, dtype=np.float64), step)

    def _log_input(self, log: Any) -> Any:
        """The model's input column of a one-channel log (u for forward, y for inverse)."""
        if log.n_channels != 1:
            raise ParameterError(
                f"{log.source}: {log.n_channels} channels; select one with log.channel(name)"
            )
        return log.u if self.direction == "forward" else log.y

    def _summary(self) -> str:
        tr = self.metrics.get("train", {})
        unit = self.units.get("output", "")
        fit = f", train RMSE {tr['rmse']:.4g} {unit}" if "rmse" in tr else ", not evaluated"
        return f"{self.model} {self.direction}{fit}"

    def inverse(self) -> HysteresisFit:
        """The model of the other direction, for PI and modified PI (analytic inverse).

        The inverse shares the forward artifact's parameters; its metrics are empty
        because it was not evaluated on data. Rate-dependent and neural models are
        identified per direction: fit the other one with ``direction=``.
        """
        from piezoid.hysteresis.fitting import model_from_artifact
        from piezoid.registry import hysteresis_spec

        if not hysteresis_spec(self.model).analytic_inverse:
            other = "inverse" if self.direction == "forward" else "forward"
            raise ParameterError(
                f"a {self.model} model has no analytic inverse; fit it with direction={other!r}"
            )
        other = "inverse" if self.direction == "forward" else "forward"
        doc = self.to_artifact()
        doc["direction"] = other
        doc["metrics"] = {"train": {}, "validation": []}
        doc["fit"] = {**doc.get("fit", {}), "derived": f"analytic inverse of the {self.direction}"}
        units = doc.get("units")
        if units:
            doc["units"] = {"input": units["output"], "output": units["input"]}
        return HysteresisFit(doc, predictor=model_from_artifact(self.doc, other))

    def plot(self, path_or_ax: Any = None, *, log: Any = None) -> Any:
        """Measured and modelled loop (output against input).

        Parameters
        ----------
        path_or_ax : str, Path, matplotlib Axes or None
            A file to write (PNG unless the suffix names another format), an Axes to
            draw on, or None for a new figure.
        log : Log, optional
            Data to draw; default the log the model was fitted on (only known for a
            fresh fit).

        Returns
        -------
        matplotlib Figure, or the Path written when given a path
        """
        from piezoid.data import Log
        from piezoid.hysteresis.fitting import io_for
        from piezoid.validate.plots import plot_hysteresis_loop

        if isinstance(path_or_ax, Log):  # the former signature plot(log, ax)
            path_or_ax, log = None, path_or_ax
        data = self.train_log if log is None else log
        if data is None:
            raise ParameterError("this model was loaded from a file: pass log= to plot")
        sigma = float(self.doc.get("fit", {}).get("smooth_sigma_samples", 0.0))
        x, target = io_for(data, self.direction, sigma)
        fwd = self.direction == "forward"
        ax = plot_hysteresis_loop(
            x,
            target,
            self._predictor().predict(x, data.dt),
            title=f"{self.model} {self.direction}: {data.source}",
            x_label="voltage [V]" if fwd else "displacement [um]",
            y_label="displacement [um]" if fwd else "voltage [V]",
            ax=path_or_ax if _is_axes(path_or_ax) else None,
        )
        return _finish_plot(ax.figure, path_or_ax)


@dataclass(repr=False)
class PlantFit(_Result):
    """A plant model (a ``plant-model`` artifact): transfer function, FRF, reductions."""

    fit: Any = None

    @property
    def num(self) -> list[float]:
        """Numerator of G(s), descending powers of s (s in rad/s)."""
        return [float(v) for v in self.doc["tf"]["num"]]

    @property
    def den(self) -> list[float]:
        """Denominator of G(s), descending powers of s."""
        return [float(v) for v in self.doc["tf"]["den"]]

    @property
    def reduced(self) -> dict[str, Any]:
        """``third_order``, ``second_order``, ``first_order`` reductions."""
        return self.doc["reduced"]

    @property
    def dt(self) -> float | None:
        """Sample period of the plant log [s] (None for a plant from an FRF file)."""
        return self.provenance.get("dt_s")

    @property
    def frf(self) -> Any:
        """The fitted frequency response (:class:`piezoid.plant.frf.FRF`)."""
        import numpy as np

        from piezoid.plant.frf import FRF

        f = self.doc["frf"]
        coh = f.get("coherence")
        h = np.asarray(f["re"], dtype=np.float64) + 1j * np.asarray(f["im"], dtype=np.float64)
        return FRF(
            np.asarray(f["freq_hz"], dtype=np.float64),
            h,
            None if coh is None else np.asarray(coh, dtype=np.float64),
            str(f.get("method", "file")),
        )

    @property
    def delay_s(self) -> float:
        """Dead time τ of ``B(s)/A(s)·e^(-sτ)`` [s] (0 when none was fitted)."""
        return float(self.doc["tf"].get("delay_s", 0.0) or 0.0)

    def to_control(self, pade_order: int | None = None) -> Any:
        """The plant as a ``control.TransferFunction`` (s in rad/s).

        A plant with a dead time needs ``pade_order``: the delay is then replaced by a
        Padé approximant of that order and folded into the transfer function.
        """
        from piezoid.plant.identify import to_control

        if self.delay_s > 0 and pade_order is None:
            raise ParameterError(
                f"the plant has a {self.delay_s:g} s dead time: pass pade_order= to fold it in"
            )
        tf, _ = to_control(self.doc, pade_order=pade_order)
        return tf

    @property
    def poles(self) -> Any:
        """Poles of G(s) [rad/s]: the roots of the denominator, complex pairs both listed.

        (The artifact's ``poles`` lists one pole of each complex pair, with its natural
        frequency and damping.)
        """
        import numpy as np

        return np.roots(self.den).astype(complex)

    @property
    def zeros(self) -> Any:
        """Zeros of G(s) [rad/s]: the roots of the numerator (numpy array, complex)."""
        import numpy as np

        num = np.trim_zeros(np.asarray(self.num, dtype=np.float64), "f")
        return np.roots(num).astype(complex) if num.size > 1 else np.zeros(0, dtype=complex)

    @property
    def dc_gain(self) -> float | None:
        """G(0) [µm/V]; None for a plant with an integrator (its gain at 0 Hz is infinite)."""
        v = self.doc.get("dc_gain")
        return None if v is None else float(v)

    @property
    def resonances(self) -> list[dict[str, float]]:
        """Lightly damped pole pairs: ``freq_hz`` [Hz], ``zeta`` [-], ``omega_n`` [rad/s]."""
        return [dict(r) for r in self.doc.get("resonances", [])]

    def _summary(self) -> str:
        tf = self.doc["tf"]
        res = ", ".join(f"{r['freq_hz']:.4g} Hz" for r in self.resonances[:2]) or "none"
        delay = f", dead time {self.delay_s * 1e6:.4g} us" if self.delay_s > 0 else ""
        return f"B/A of order {len(tf['num']) - 1}/{len(tf['den']) - 1}, resonances {res}{delay}"

    def plot(self, path_or_ax: Any = None, *, title: str = "") -> Any:
        """Bode plot of the measured FRF and the fitted model (magnitude, phase, coherence).

        Parameters
        ----------
        path_or_ax : str, Path or None
            A file to write (PNG unless the suffix names another format) or None for a
            new figure. The Bode plot has two or three panels, so it does not draw on a
            single Axes.
        title : str
            Title of the top panel.

        Returns
        -------
        matplotlib Figure, or the Path written when given a path
        """
        from piezoid.validate.plots import plot_bode

        if _is_axes(path_or_ax):
            raise ParameterError(
                "a Bode plot draws two or three panels: pass a file path or None, not an Axes"
            )
        if (
            isinstance(path_or_ax, str)
            and title == ""
            and not path_or_ax.lower().endswith((".png", ".pdf", ".svg"))
        ):
            # the former signature plot(title)
            path_or_ax, title = None, path_or_ax
        fig = plot_bode(self.frf, self.num, self.den, title=title, delay_s=self.delay_s)
        return _finish_plot(fig, path_or_ax)


@dataclass(repr=False)
class Design(_Result):
    """A controller design (a ``controller`` artifact)."""

    @property
    def method(self) -> str:
        """The design method (see :data:`piezoid.registry.DESIGN_METHODS`)."""
        return self.doc["method"]

    def _numeric(self) -> dict[str, float]:
        return {
            k: float(v)
            for k, v in self.doc["gains"].items()
            if isinstance(v, (int, float)) and not isinstance(v, bool)
        }

    @property
    def gains(self) -> dict[str, float]:
        """The gains named by the papers' symbols, as plain floats (units: :attr:`gain_units`).

        Figures of merit of the design (:attr:`design_metrics`) and constants of its
        model (:attr:`model_constants`), which the artifact stores beside the gains, are
        left out.
        """
        from piezoid.design.gain_units import DESIGN_CONSTANTS, DESIGN_METRICS

        skip = {**DESIGN_METRICS.get(self.method, {}), **DESIGN_CONSTANTS.get(self.method, {})}
        return {k: v for k, v in self._numeric().items() if k not in skip}

    @property
    def gain_units(self) -> dict[str, str]:
        """The unit of each gain of :attr:`gains` ("" where piezoid does not know it)."""
        from piezoid.design.gain_units import gain_unit

        second = "second_order" in self.doc.get("extra", {})
        return {k: gain_unit(self.method, k, second_order=second) for k in self.gains}

    @property
    def design_metrics(self) -> dict[str, tuple[float, str]]:
        """Figures of merit of the design, ``name -> (value, unit)`` (PID: ``iae_step``)."""
        from piezoid.design.gain_units import DESIGN_METRICS

        units = DESIGN_METRICS.get(self.method, {})
        return {k: (v, units[k]) for k, v in self._numeric().items() if k in units}

    @property
    def model_constants(self) -> dict[str, tuple[float, str]]:
        """Constants of the design model, ``name -> (value, unit)`` (backstepping: m/kd)."""
        from piezoid.design.gain_units import DESIGN_CONSTANTS

        units = DESIGN_CONSTANTS.get(self.method, {})
        return {k: (v, units[k]) for k, v in self._numeric().items() if k in units}

    def to_control(self, discrete: bool = False) -> dict[str, Any]:
        """The controller's blocks as python-control transfer functions, by block name.

        Parameters
        ----------
        discrete : bool
            False: the continuous blocks (s in rad/s); True: their discretised forms at
            the design's sample period ``ts`` [s] (z-domain, dt = ts).

        Returns
        -------
        dict of str to control.TransferFunction
            E.g. ``{"C": ...}`` for PID, ``{"Cd": ..., "Ct": ...}`` for PAVPF. Laws that
            are not linear blocks (sliding mode, backstepping) have none: an empty dict.
        """
        import control

        if discrete:
            d = self.doc["discrete"]
            return {k: control.tf(b["b"], b["a"], d["ts"]) for k, b in d.get("blocks", {}).items()}
        return {
            k: control.tf(b["num"], b["den"]) for k, b in self.doc.get("continuous", {}).items()
        }

    def _summary(self) -> str:
        full = self.doc.get("predicted", {}).get("full", {}) or {}
        bits = [self.method]
        gm, pm = full.get("gain_margin_db"), full.get("phase_margin_deg")
        if isinstance(gm, (int, float)) and isinstance(pm, (int, float)):
            bits.append(f"GM {gm:.3g} dB, PM {pm:.3g} deg")
        stable = self.stable_on_full_plant
        if stable is not None:
            bits.append("stable on the full plant" if stable else "NOT stable on the full plant")
        ts = self.doc.get("discrete", {}).get("ts")
        if ts:
            bits.append(f"Ts {ts:g} s")
        return ", ".join(bits)

    def plot(self, path_or_ax: Any = None) -> Any:
        """Bar chart of the gains' magnitudes (log scale), labelled with their units.

        Parameters
        ----------
        path_or_ax : str, Path, matplotlib Axes or None
            A file to write, an Axes to draw on, or None for a new figure.

        Returns
        -------
        matplotlib Figure, or the Path written when given a path
        """
        import matplotlib.pyplot as plt

        if _is_axes(path_or_ax):
            ax = path_or_ax
        else:
            _, ax = plt.subplots(figsize=(6.0, 3.2))
        g, units = self.gains, self.gain_units
        names = list(g)
        ax.bar(range(len(names)), [abs(g[k]) or float("nan") for k in names], color="C0")
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(
            [f"{k}\n[{units[k]}]" if units[k] else k for k in names], fontsize=7, rotation=0
        )
        ax.set_yscale("log")
        ax.set_ylabel("|gain|")
        ax.set_title(f"{self.method} gains", fontsize=9)
        ax.figure.tight_layout()
        return _finish_plot(ax.figure, path_or_ax)

    @property
    def discrete(self) -> dict[str, Any]:
        """The discretised blocks and their sample period ``ts`` [s]."""
        return self.doc["discrete"]

    @property
    def predicted(self) -> dict[str, Any]:
        """Predicted closed-loop figures on the design ``model`` and on the ``full`` plant."""
        return self.doc["predicted"]

    @property
    def stable_on_full_plant(self) -> bool | None:
        """Closed loop stable on the full identified plant (None when not applicable)."""
        return self.doc.get("stable_on_full_plant")


def report_json_path(html_path: str | Path) -> str:
    """``report.html`` -> ``report.json``: where :meth:`Validation.save` puts the JSON."""
    return str(Path(html_path).with_suffix(".json"))


@dataclass(repr=False)
class Validation(_Result):
    """A validation report (a ``report`` artifact) and its self-contained HTML."""

    html: str = ""

    def _summary(self) -> str:
        s = self.doc.get("summary", {})
        n = sum(len(r) for r in self.doc.get("runs", {}).values())
        verdict = "PASS" if s.get("pass") else "FAIL"
        return f"{verdict}, {len(self.doc.get('runs', {}))} references, {n} runs"

    def _repr_html_(self) -> str:
        return self.html or super()._repr_html_()

    def plot(self, path_or_ax: Any = None, *, reference: str | None = None) -> Any:
        """Tracking RMSE [µm] of every configuration on one reference, as bars.

        Parameters
        ----------
        path_or_ax : str, Path, matplotlib Axes or None
            A file to write, an Axes to draw on, or None for a new figure.
        reference : str, optional
            The reference (a key of :attr:`metrics`); default the first one run.

        Returns
        -------
        matplotlib Figure, or the Path written when given a path
        """
        import matplotlib.pyplot as plt

        runs = self.doc.get("runs", {})
        if not runs:
            raise ParameterError("this validation has no single-axis runs to plot")
        ref = next(iter(runs)) if reference is None else reference
        if ref not in runs:
            raise ParameterError(f"reference {ref!r} not run; run: {', '.join(runs)}")
        rows = {k: m.get("rmse") for k, m in runs[ref].items() if m.get("bounded", True)}
        if _is_axes(path_or_ax):
            ax = path_or_ax
        else:
            _, ax = plt.subplots(figsize=(6.4, 0.3 * len(rows) + 1.2))
        names = list(rows)
        ax.barh(range(len(names)), [rows[k] for k in names], color="C0")
        ax.set_yticks(range(len(names)))
        ax.set_yticklabels(names, fontsize=7)
        ax.set_xscale("log")
        ax.set_xlabel("tracking RMSE [um]")
        ax.set_title(ref, fontsize=9)
        ax.figure.tight_layout()
        return _finish_plot(ax.figure, path_or_ax)

    @property
    def summary(self) -> dict[str, Any]:
        """Headline items, acceptance criteria and ``pass``."""
        return self.doc["summary"]

    @property
    def metrics(self) -> dict[str, Any]:
        """Closed-loop metrics: ``[reference][configuration] -> {rmse, e_ma, e_mr, ...}`` [µm].

        For a multi-axis report: ``[actuator][reference][configuration]``, and the pose
        metrics under ``"pose"``.
        """
        runs = dict(self.doc.get("runs", {}))
        if "pose" in self.doc:
            runs["pose"] = self.doc["pose"]
        return runs

    @property
    def passed(self) -> bool:
        """True when every acceptance criterion holds."""
        return bool(self.summary.get("pass"))

    def save(self, path: str | Path) -> Path:
        """Write ``path`` (HTML) and the JSON report beside it; returns the HTML path."""
        from piezoid.artifacts import save_artifact, write_atomic

        html_path = Path(path)
        json_path = Path(report_json_path(html_path))
        if html_path.suffix == ".json":
            raise ParameterError(f"{path}: give the HTML path; the JSON goes beside it")
        save_artifact(json_path, self.doc)
        write_atomic(html_path, self.html)
        self.path = str(json_path)
        return html_path


@dataclass
class Compensation:
    """Feedforward drive from an inverse hysteresis model (``piezoid compensate``).

    Not an artifact: a CSV log of time [s], reference [µm] and drive [V] columns.
    """

    #: Column name -> samples, in file order (``t_s``, ``ref_um``, ``u_V`` or per actuator).
    columns: dict[str, Any]
    #: Sample counts, clamping counts and, with a stage, the open-loop check.
    summary: dict[str, Any]
    #: The header comment line of the CSV.
    comment: str = ""

    def save(self, path: str | Path) -> Path:
        """Write the CSV atomically (10 significant digits); returns the path."""
        from piezoid.data import write_log

        write_log(
            path,
            self.columns,
            dict.fromkeys(self.columns, "%.10g"),
            comments=[self.comment] if self.comment else [],
        )
        return Path(path)


_KIND_CLASS = {
    "hysteresis-model": HysteresisFit,
    "plant-model": PlantFit,
    "controller": Design,
    "report": Validation,
}


def load(path: str | Path) -> HysteresisFit | PlantFit | Design | Validation:
    """Load any artifact as the typed result of its kind (kind and schema checked)."""
    from piezoid.artifacts import load_artifact

    doc = load_artifact(path)
    cls = _KIND_CLASS[doc["piezoid"]]
    return cls(doc, path=str(path))
