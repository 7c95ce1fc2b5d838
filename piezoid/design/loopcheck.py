"""One acceptance test for a linear design: the full plant with its delay, sampled, and the data.

A design is accepted when, on the full identified plant with its dead time,
the continuous closed loop (delay by its Padé form, as the artifact's
``stable_on_full_plant``) and the sampled loop are stable, the sampled loop meets the
margin criteria, and — when the plant carries its measured FRF — so does the loop on the
measured points (:mod:`piezoid.design.measured`). The ωb searches of pavpf / pvpf and
the PID tuning use this same test, so a design note never claims what the artifact
denies.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piezoid.design.measured import MeasuredCheck, MeasuredLoop
from piezoid.design.sampled import LoopFigures, MarginCriteria, ModelLoop

__all__ = ["LoopCheck", "Verdict", "continuous_stable"]


def continuous_stable(
    loop: str,
    blocks: dict[str, tuple[list[float], list[float]]],
    plant: tuple[list[float], list[float]],
) -> bool:
    """Closed-loop poles of a loop around ``plant`` all in Re s < 0 (characteristic polynomial)."""
    ng, dg = (np.asarray(v, dtype=float) for v in plant)
    pm = np.polymul
    if loop == "unity":
        nc, dc = blocks["C"]
        char = np.polyadd(pm(dg, dc), pm(ng, nc))
    elif loop == "filtered":
        (nc, dc), (nh, dh) = blocks["C"], blocks["H"]
        char = np.polyadd(pm(pm(dg, dc), dh), pm(pm(ng, nc), nh))
    else:
        cd_name, ct_name = list(blocks)[:2]
        (nd, dd), (nt, dt) = blocks[cd_name], blocks[ct_name]
        char = np.polyadd(pm(pm(dg, dt), dd), pm(ng, np.polysub(pm(nt, dd), pm(nd, dt))))
    char = np.trim_zeros(np.asarray(char, dtype=float), "f")
    return bool(char.size <= 1 or np.all(np.roots(char).real < 0))


@dataclass(frozen=True)
class Verdict:
    """The outcome of :meth:`LoopCheck.verdict`.

    Attributes
    ----------
    ok : bool
        Accepted.
    continuous_stable : bool
        The continuous loop with the Padé delay is stable.
    model : LoopFigures
        The sampled loop on the model.
    measured : MeasuredCheck or None
        The loop on the measured points.
    reasons : list of str
        Why it is not accepted.
    """

    ok: bool
    continuous_stable: bool
    model: LoopFigures
    measured: MeasuredCheck | None
    reasons: list[str] = field(default_factory=list)


class LoopCheck:
    """The acceptance test of designs on one plant at one sample period.

    Parameters
    ----------
    plant : (num, den)
    delay_s : float
        The plant's dead time [s].
    ts : float
        Sample period [s].
    method : {"tustin", "zoh"}
        Discretisation of the controller blocks.
    criteria : MarginCriteria
    frf : (freq_hz, h), optional
        Measured points to check on.
    carries : str
        What those points carry of the sampled loop (:data:`piezoid.design.measured.CARRIES`).
    allow_short : bool
        A search that finds nothing meeting the margins returns its best stable design
        instead of raising (``--allow-low-margins``, ``--allow-unstable``).
    """

    def __init__(
        self,
        plant: tuple[list[float], list[float]],
        delay_s: float,
        ts: float,
        *,
        method: str = "tustin",
        criteria: MarginCriteria | None = None,
        frf: tuple[np.ndarray, np.ndarray] | None = None,
        carries: str = "both",
        allow_short: bool = False,
    ) -> None:
        from piezoid.design.common import with_pade

        self.allow_short = bool(allow_short)
        self.plant = plant
        self.delay_s = float(delay_s)
        self.ts = float(ts)
        self.method = method
        self.criteria = criteria or MarginCriteria()
        self.pade = with_pade(plant, delay_s)
        self.model = ModelLoop(plant, delay_s, ts)
        self.measured = (
            None
            if frf is None
            else MeasuredLoop(plant, delay_s, frf[0], frf[1], ts, carries=carries)
        )
        # what the test depends on, as plain values (a design tuned against one check is
        # reused for an equal one: piezoid.design.pid keeps its tunings by this key)
        self._key = (
            tuple(float(v) for v in plant[0]),
            tuple(float(v) for v in plant[1]),
            self.delay_s,
            self.ts,
            str(method),
            float(self.criteria.min_gain_margin_db),
            float(self.criteria.min_phase_margin_deg),
            None
            if frf is None
            else (
                np.asarray(frf[0], dtype=np.float64).tobytes(),
                np.asarray(frf[1], dtype=np.complex128).tobytes(),
            ),
            str(carries),
            self.allow_short,
        )

    def cache_key(self) -> tuple:
        """The check's inputs as a hashable tuple (equal checks, equal keys)."""
        return self._key

    def where(self) -> str:
        """What the test runs on, for notes: 'the sampled loop with the 208 µs delay and ...'."""
        text = "the sampled loop"
        if self.delay_s:
            text += f" with the {1e6 * self.delay_s:.4g} µs delay"
        if self.measured is not None:
            text += f" and on the {self.measured.points.size} measured points"
        return text

    def criteria_text(self) -> str:
        """'GM >= 6 dB and PM >= 45 deg'."""
        c = self.criteria
        return f"GM >= {c.min_gain_margin_db:g} dB and PM >= {c.min_phase_margin_deg:g} deg"

    def verdict(self, design: Any) -> Verdict:
        """Accept or refuse a design (:class:`~piezoid.design.common.Design`)."""
        cont = continuous_stable(design.loop, design.blocks, self.pade)
        fig = self.model.figures(design.loop, design.blocks, self.method)
        meas = (
            None
            if self.measured is None
            else self.measured.check(design.loop, design.blocks, self.method)
        )
        reasons = []
        if not cont:
            reasons.append("the continuous loop (Padé delay) is unstable")
        reasons += [f"model: {r}" for r in fig.shortfalls(self.criteria)]
        if meas is not None:
            reasons += [f"measured: {r}" for r in meas.figures.shortfalls(self.criteria)]
        return Verdict(not reasons, cont, fig, meas, reasons)

    def penalty(self, design: Any) -> float:
        """0 when accepted; else how far short, in dB and tens of degrees (1e3: unstable)."""
        v = self.verdict(design)
        if not (v.continuous_stable and v.model.stable):
            return 1e3
        figs = [v.model] + ([v.measured.figures] if v.measured is not None else [])
        if any(not f.stable for f in figs):
            return 1e3
        c = self.criteria
        pen = 0.0
        for f in figs:
            pen += max(0.0, c.min_gain_margin_db - f.gain_margin_db)
            pen += max(0.0, c.min_phase_margin_deg - f.phase_margin_deg) / 5.0
        return pen


def sampled_exact_stable(check: LoopCheck, design: Any) -> bool:
    """The sampled loop's stability from its closed-loop poles (the artifact's test)."""
    from piezoid.design.common import discrete_stable

    return discrete_stable(design, check.plant, check.ts, check.method, check.delay_s)


def scan_radius(
    build: Any, check: LoopCheck, lo: float, hi: float, steps: int = 200
) -> list[tuple[float, Verdict | None]]:
    """Verdicts of ``build(ωb)`` for ωb from ``hi`` down to ``lo`` (None: infeasible)."""
    from piezoid.errors import FitError

    out: list[tuple[float, Verdict | None]] = []
    for wb in np.linspace(hi, lo, steps):
        try:
            d = build(float(wb))
        except FitError:
            out.append((float(wb), None))
            continue
        out.append((float(wb), check.verdict(d)))
    return out


def largest_radius(
    build: Any, check: LoopCheck, lo: float, hi: float, steps: int = 200
) -> tuple[float, Verdict]:
    """The largest ωb in [lo, hi] whose design ``build(ωb)`` the check accepts.

    Raises
    ------
    FitError
        None is accepted: the message says what the scan found (:func:`radius_summary`).
        With ``check.allow_short``, the largest ωb whose loops are stable is returned
        instead (its verdict says what it lacks), and only a scan without one raises.
    """
    from piezoid.errors import FitError

    for wb in np.linspace(hi, lo, steps):
        try:
            d = build(float(wb))
        except FitError:
            continue
        v = check.verdict(d)
        if v.ok and sampled_exact_stable(check, d):
            return float(wb), v
    scan = scan_radius(build, check, lo, hi, steps)
    if check.allow_short:
        for wb, v in scan:
            if v is not None and v.continuous_stable and v.model.stable:
                if sampled_exact_stable(check, build(wb)):
                    return wb, v
    raise FitError(
        f"{radius_summary(scan, check)}: pass a smaller --min-gm / --min-pm, or --wb with "
        "--allow-low-margins"
    )


def radius_summary(scan: list[tuple[float, Verdict | None]], check: LoopCheck) -> str:
    """The feasible range of a scan, as a user reads it: 'omega_b <= 3520 rad/s keeps ...'."""
    ok = [wb for wb, v in scan if v is not None and v.ok]
    what = f"keeps {check.criteria_text()} on {check.where()}"
    if ok:
        lo, hi = min(ok), max(ok)
        ends = [wb for wb, _ in scan]
        if abs(lo - min(ends)) <= 1e-9 * hi:
            return f"omega_b <= {hi:.4g} rad/s {what}"
        return f"omega_b from {lo:.4g} to {hi:.4g} rad/s {what}"
    stable = [wb for wb, v in scan if v is not None and v.continuous_stable and v.model.stable]
    scored = [(wb, v) for wb, v in scan if v is not None and v.model.stable]
    text = f"no omega_b from {min(w for w, _ in scan):.4g} to {max(w for w, _ in scan):.4g} "
    text += f"rad/s {what}"
    if scored:

        def worst_gm(v: Verdict) -> float:
            gms = [v.model.gain_margin_db]
            if v.measured is not None:
                gms.append(v.measured.figures.gain_margin_db)
            return min(min(gms), 1e3)

        wb, v = max(scored, key=lambda item: worst_gm(item[1]))
        mf = v.model
        where = f"GM {mf.gain_margin_db:.3g} dB, PM {mf.phase_margin_deg:.3g} deg on the model"
        if v.measured is not None:
            m = v.measured.figures
            where += (
                f", GM {m.gain_margin_db:.3g} dB, PM {m.phase_margin_deg:.3g} deg on the data"
                + ("" if m.stable else " (unstable)")
            )
        text += f" (best: {where} at omega_b = {wb:.4g} rad/s)"
    if stable:
        text += (
            f"; the sampled loop on the model is stable for omega_b up to {max(stable):.4g} rad/s"
        )
    return text
