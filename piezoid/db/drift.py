"""What changed in a stage's history, and how a fleet is spread (pure functions).

Drift: the newest value of each figure against the previous run that has it. A change
is *significant* when the two runs' bootstrap intervals do not overlap (when only one
run has an interval: the other value lies outside it), or, for a figure without an
interval, when it moved by more than ``threshold_pct`` of the old value.

Fleet: per figure the median and the median absolute deviation (MAD) over the units;
a unit is an outlier when ``|x - median| > k * 1.4826 * MAD``. The factor 1.4826 makes
the scaled MAD estimate the standard deviation of normal data, so ``k = 3.5`` is the
modified z-score limit of Iglewicz and Hoaglin (1993, *How to Detect and Handle
Outliers*, ASQC Quality Press).
"""

from __future__ import annotations

import re
import statistics
from dataclasses import dataclass
from typing import Any

__all__ = [
    "MAD_SCALE",
    "Change",
    "FleetFigure",
    "changes",
    "figure_label",
    "fleet_figures",
]

#: Scale of the MAD to a standard deviation for normal data (1 / Φ⁻¹(3/4)).
MAD_SCALE = 1.4826

_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth")


def figure_label(name: str) -> str:
    """A readable label of a figure name (``plant.resonance_1_hz`` -> ``first resonance``)."""
    m = re.fullmatch(r"(?:(\w+)\.)?plant\.resonance_(\d+)_(hz|zeta)", name)
    if m:
        i = int(m.group(2)) - 1
        ordinal = _ORDINALS[i] if i < len(_ORDINALS) else f"resonance {i + 1}"
        what = "resonance" if m.group(3) == "hz" else "resonance damping"
        return (f"{m.group(1)} " if m.group(1) else "") + f"{ordinal} {what}"
    fixed = {
        "plant.dc_gain": "DC gain",
        "plant.delay_s": "delay",
        "plant.fit_rel_error": "plant fit error",
        "hysteresis.width_pct": "hysteresis width",
        "hysteresis.inverse.width_pct": "inverse hysteresis width",
        "hysteresis.weights_sum": "hysteresis weights (sum)",
        "hysteresis.rmse": "hysteresis RMSE",
        "hysteresis.val_rmse": "hysteresis held-out RMSE",
        "validation.rmse_um": "validation RMSE",
        "validation.max_error_um": "validation max error",
    }
    for key, label in fixed.items():
        if name == key or name.endswith("." + key):
            prefix = name[: -len(key) - 1]
            return f"{prefix} {label}" if prefix else label
    return name


@dataclass(frozen=True)
class Change:
    """A figure's newest value against its previous one."""

    name: str
    unit: str
    old: float
    new: float
    old_time: Any
    new_time: Any
    #: "interval" (outside a bootstrap interval), "relative" (beyond the threshold) or ""
    reason: str
    level: float | None = None
    #: the new value lies outside the previous run's interval
    outside_old: bool = False

    @property
    def significant(self) -> bool:
        """True when the change is beyond the interval or the threshold."""
        return bool(self.reason)

    @property
    def relative_pct(self) -> float | None:
        """(new - old) / |old| [%] (None for old = 0)."""
        return None if self.old == 0 else 100.0 * (self.new - self.old) / abs(self.old)

    def describe(self) -> str:
        """One line, e.g. ``first resonance 205.7 → 198.2 Hz, outside the 90 % interval``."""
        label = figure_label(self.name)
        unit = f" {self.unit}" if self.unit else ""
        rel = self.relative_pct
        if self.reason == "interval":
            lvl = f"{100 * self.level:.0f} % " if self.level else ""
            rel_text = "" if rel is None else f" ({rel:+.1f} %)"
            where = "outside the" if self.outside_old else "beyond its"
            return f"{label} {self.old:.4g} → {self.new:.4g}{unit}{rel_text}, {where} {lvl}interval"
        if rel is None:
            return f"{label} {self.old:.4g} → {self.new:.4g}{unit}"
        return f"{label} {rel:+.0f} % ({self.old:.4g} → {self.new:.4g}{unit})"


def _outside(f_ref: Any, value: float) -> bool:
    return f_ref.lo is not None and f_ref.hi is not None and not (f_ref.lo <= value <= f_ref.hi)


def changes(
    history: list[Any], threshold_pct: float = 10.0, against: str = "previous"
) -> list[Change]:
    """Newest value of each figure against the previous (or the first) run that has it.

    Parameters
    ----------
    history : list of RunSummary
        Oldest first (:func:`piezoid.db.queries.stage_history`).
    threshold_pct : float
        Relative change [%] that counts for a figure without an interval.
    against : {"previous", "first"}
        Compare with the run before the newest, or with the oldest run.

    Returns
    -------
    list of Change
        One per figure present in at least two runs, significant ones first.
    """
    newest: dict[str, tuple[Any, Any]] = {}
    previous: dict[str, tuple[Any, Any]] = {}
    for run in history:
        for name, fig in run.figures.items():
            if fig.value is None:
                continue
            if name in newest and (against == "previous" or name not in previous):
                previous[name] = newest[name]
            newest[name] = (fig, run)
    if against not in ("previous", "first"):
        raise ValueError(f"against must be previous or first, got {against!r}")
    out = []
    for name, (old, old_run) in previous.items():
        new, new_run = newest[name]
        reason = ""
        level = old.level or new.level
        has_interval = old.lo is not None or new.lo is not None
        both = old.lo is not None and new.lo is not None
        if both:
            # two intervals: they must not overlap (robust to an interval that, as a
            # percentile interval may, does not contain its own estimate)
            if new.lo > old.hi or new.hi < old.lo:
                reason = "interval"
        elif _outside(old, new.value) or _outside(new, old.value):
            reason = "interval"
        elif (
            not has_interval
            and old.value != 0
            and abs(new.value - old.value) > threshold_pct / 100 * abs(old.value)
        ):
            reason = "relative"
        out.append(
            Change(
                name,
                new.unit,
                old.value,
                new.value,
                old_run.data_time,
                new_run.data_time,
                reason,
                level,
                _outside(old, new.value),
            )
        )
    out.sort(key=lambda c: (not c.significant, c.name))
    return out


@dataclass(frozen=True)
class FleetFigure:
    """One figure over the fleet: robust centre, spread, limits and the units outside."""

    name: str
    unit: str
    n: int
    median: float
    mad: float
    lo: float
    hi: float
    minimum: float
    maximum: float
    outliers: tuple[tuple[str, float], ...]


def fleet_figures(runs: list[Any], k: float = 3.5) -> list[FleetFigure]:
    """Median ± k·1.4826·MAD limits of every figure over the units (one run per stage).

    A figure with MAD = 0 (every unit equal) flags only units that differ from the
    median by more than 1e-9 of it. Figures held by fewer than three units are left out
    (no spread to judge by).
    """
    values: dict[str, list[tuple[str, float]]] = {}
    units: dict[str, str] = {}
    for run in runs:
        for name, fig in run.figures.items():
            if fig.value is not None:
                values.setdefault(name, []).append((run.stage, float(fig.value)))
                units[name] = fig.unit
    out = []
    for name in sorted(values):
        pairs = values[name]
        if len(pairs) < 3:
            continue
        xs = [v for _, v in pairs]
        med = statistics.median(xs)
        mad = statistics.median(abs(x - med) for x in xs)
        half = k * MAD_SCALE * mad if mad > 0 else 1e-9 * abs(med)
        lo, hi = med - half, med + half
        outl = tuple((st, v) for st, v in pairs if not lo <= v <= hi)
        out.append(
            FleetFigure(name, units[name], len(xs), med, mad, lo, hi, min(xs), max(xs), outl)
        )
    return out
