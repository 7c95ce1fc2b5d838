"""How sensitive are the gains: one design per bootstrap plant.

A plant fitted with ``fit-plant --bootstrap N`` carries N replicate transfer functions
(residual bootstrap on its FRF, :mod:`piezoid.plant.bootstrap`). Designing the same
method on each replicate, with the same options, gives the spread of the gains, the
closed-loop bandwidth and the margins that the measurement noise alone allows: a
narrow spread says the data pin the design down, a wide one that the design rests on a
lucky fit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from piezoid.design.prediction import Prediction
from piezoid.errors import FitError, ParameterError
from piezoid.hysteresis.bootstrap import percentile_intervals
from piezoid.plant.reduce import first_order, second_order, third_order

__all__ = ["bootstrap_designs", "replicate_plant_doc"]

#: Closed-loop figures given intervals, from ``predicted.full`` of each design.
FIGURES = ("bandwidth_hz", "gain_margin_db", "phase_margin_deg")


def replicate_plant_doc(
    doc: dict[str, Any], num: list[float], den: list[float], delay_s: float | None = None
) -> dict[str, Any]:
    """A plant-model document for one replicate: its TF, delay and reductions, else ``doc``."""
    reduced: dict[str, dict[str, Any]] = {}
    for name, f in (
        ("third_order", third_order),
        ("second_order", second_order),
        ("first_order", first_order),
    ):
        try:
            reduced[name] = f(np.asarray(num, float), np.asarray(den, float))
        except FitError as exc:
            reduced[name] = {"error": str(exc)}
    out = dict(doc)
    out["tf"] = {**doc.get("tf", {}), "num": list(num), "den": list(den)}
    if delay_s is not None:
        out["tf"]["delay_s"] = float(delay_s)
    out["reduced"] = reduced
    out.pop("uncertainty", None)
    return out


def bootstrap_designs(
    doc: dict[str, Any],
    method: str,
    ts: float,
    discretisation: str,
    *,
    level: float | None = None,
    design_options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Design ``method`` on every bootstrap replicate of a plant and summarise the spread.

    Parameters
    ----------
    doc : dict
        A ``plant-model`` artifact with ``uncertainty.replicates``.
    method : str
        Design method (see :func:`piezoid.design.api.design_method`).
    ts : float
        Sample period [s].
    discretisation : {"tustin", "zoh"}
    level : float, optional
        Interval coverage; default the plant's bootstrap level.
    design_options : dict, optional
        Keyword options of :func:`~piezoid.design.api.design_method`.

    Returns
    -------
    dict
        ``{method, n, level, seed, n_failed, n_unstable, params: {NAME: {low, high}}}``
        with NAME ``gains.<symbol>``, ``bandwidth_hz``, ``gain_margin_db`` or
        ``phase_margin_deg``.

    Raises
    ------
    ParameterError
        When the plant has no bootstrap replicates.
    """
    from piezoid.design.api import controller_body, design_method

    unc = doc.get("uncertainty") or {}
    reps = unc.get("replicates") or []
    if not reps:
        raise ParameterError(
            "the plant has no bootstrap replicates; fit it with fit-plant --bootstrap N"
        )
    lvl = float(unc.get("level", 0.9)) if level is None else level
    samples: dict[str, list[float]] = {}
    failed = unstable = 0
    for rep in reps:
        rdoc = replicate_plant_doc(doc, rep["num"], rep["den"], rep.get("delay_s"))
        try:
            design = design_method(rdoc, method, ts, **(design_options or {}))
            body = controller_body(design, rdoc, ts, discretisation)
        except (FitError, ParameterError, np.linalg.LinAlgError, ValueError):
            failed += 1
            continue
        if body["stable_on_full_plant"] is False:
            unstable += 1
        for g, v in body["gains"].items():
            if isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v):
                samples.setdefault(f"gains.{g}", []).append(float(v))
        full = Prediction.of(body).full
        for k in FIGURES:
            v = full.get(k)
            if isinstance(v, int | float) and np.isfinite(v):
                samples.setdefault(k, []).append(float(v))
    if failed == len(reps):
        raise FitError(f"{method}: the design failed on every one of the {len(reps)} plants")
    arrays = {k: np.asarray(v) for k, v in samples.items()}
    return {
        "method": "plant-bootstrap",
        "n": len(reps),
        "level": lvl,
        "seed": unc.get("seed"),
        "n_failed": failed,
        "n_unstable": unstable,
        "params": percentile_intervals(arrays, lvl),
    }
