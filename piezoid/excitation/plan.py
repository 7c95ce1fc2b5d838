"""Identification plans: the set of drives a whole pipeline run needs, and plan.json."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from piezoid.errors import DataError, ParameterError
from piezoid.excitation.limits import BenchLimits, Drive, SignalSpec, max_slew, resolve_freqs

__all__ = [
    "PLANS",
    "PlanItem",
    "dense_grid",
    "identification_plan",
    "load_plan",
    "plan_document",
    "plan_logs",
]

#: Plan names accepted by :func:`identification_plan` (and ``excitation --plan``).
PLANS = ("identification",)


@dataclass(frozen=True)
class PlanItem:
    """One file of an excitation plan.

    Attributes
    ----------
    stem : str
        File stem: the drive is ``<stem>.drive.csv``, the recorded log ``<stem>.csv``.
    role : str
        What the pipeline uses it for: ``identification`` (rate-dependent hysteresis),
        ``identification-quasi-static``, ``plant``, ``plant-broadband`` or ``validation``.
    purpose : str
        One line for the summary.
    models : tuple of str
        The models the log serves (``pi``, ``mpi``, ``rdpi``, ``tdnn``, ``plant``,
        ``time-domain``).
    options : dict
        The ``piezoid excitation`` options that make this file (option name without
        dashes to value).
    spec : SignalSpec
    """

    stem: str
    role: str
    purpose: str
    models: tuple[str, ...]
    options: dict[str, Any]
    spec: SignalSpec


def dense_grid(freq_hz: float, fs_hz: float) -> tuple[float, float, float]:
    """A linear grid ``(f0, f1, step)`` over ±20 % of a resonance at ``freq_hz`` [Hz].

    The step is about 1 % of the resonance (rounded to 1, 2 or 5 times a power of ten),
    fine enough to resolve a peak of damping ratio down to about 0.01; the grid stays
    below 0.4 fs.
    """
    raw = 0.01 * freq_hz
    p = 10.0 ** math.floor(math.log10(raw))
    step = min((m * p for m in (1, 2, 5, 10)), key=lambda s: abs(math.log(s / raw)))
    f0 = max(step, math.floor(0.8 * freq_hz / step) * step)
    f1 = min(math.ceil(1.2 * freq_hz / step) * step, 0.4 * fs_hz)
    if not f1 > f0:
        raise ParameterError(f"resonance at {freq_hz:g} Hz is too close to fs/2 for a dense grid")
    return (round(f0, 10), round(f1, 10), round(step, 10))


def identification_plan(
    fs_hz: float,
    limits: BenchLimits,
    *,
    quick: bool = False,
    dense: Sequence[tuple[float, float, float]] = (),
) -> list[PlanItem]:
    """The drives a whole identification needs, with the pipeline's file names.

    Slow two-tone (creep, static hysteresis; Zhu et al., Actuators 2024), full-range
    multi-rate bursts (rate dependence), a small-amplitude stepped sine around mid-range
    and band-limited noise (plant), nested minor loops, sines from 1 to 100 Hz and steps
    (validation). At the default 0-150 V and 5 kHz these are the signals of the sample
    dataset ``datasets/stack-a``. ``quick`` shortens every signal and coarsens the grid (a
    first look, e.g. to find the resonances for ``dense`` grids: ``(f0, f1, step)`` [Hz]
    added to the stepped sine).
    """
    lo, hi = limits.v_min, limits.v_max
    span = hi - lo
    f_top = min(1000.0, 0.4 * fs_hz)
    if f_top <= 5.0:
        raise ParameterError(f"fs {fs_hz:g} Hz is too low for an identification plan")

    def mid(a: float, b: float) -> tuple[float, float]:
        return round(lo + a * span, 10), round(lo + b * span, 10)

    items: list[PlanItem] = []

    def add(stem: str, role: str, purpose: str, models: tuple[str, ...], **opts: Any) -> None:
        opts = {"signal": opts.pop("signal"), **opts}
        band = tuple(opts.get("band", (0.0, 1000.0)))
        freqs = opts.get("freqs")
        spec = SignalSpec(
            name=opts["signal"],
            fs_hz=fs_hz,
            low=opts.get("low", lo),
            high=opts.get("high", hi),
            duration_s=opts.get("duration", 2.0),
            freq_hz=opts.get("freq", 1.0),
            freqs_hz=resolve_freqs(
                opts["signal"],
                freqs,
                grid=opts.get("grid"),
                band_hz=band,  # type: ignore[arg-type]
                n_freqs=opts.get("n", 40),
                dense=dense if opts["signal"] == "stepped-sine" else (),
            ),
            decay=opts.get("decay", 0.8),
            band_hz=band,  # type: ignore[arg-type]
            hold_s=opts.get("hold", 0.2),
            seed=opts.get("seed", 0),
        )
        if dense and opts["signal"] == "stepped-sine":
            opts["dense"] = [tuple(d) for d in dense]
        items.append(PlanItem(stem, role, purpose, models, opts, spec))

    q = 0.5 if quick else 1.0
    add(
        "ident_two_tone",
        "identification-quasi-static",
        "slow two-tone (0.5 + 1.5 Hz): static hysteresis, major and minor loops, creep",
        ("pi", "mpi"),
        signal="two-tone",
        duration=4.0 * q,
    )
    add(
        "ident_multirate",
        "identification",
        "full-range bursts at 2, 8, 30, 80 Hz: rate-dependent hysteresis",
        ("rdpi", "tdnn"),
        signal="bursts",
        freqs=(2.0, 8.0, 30.0, 80.0),
        duration=4.0 * q,
    )
    s_lo, s_hi = mid(0.4, 0.6)
    add(
        "stepped_sine",
        "plant",
        "small-amplitude stepped sine about mid-range: frequency response (lock-in)",
        ("plant",),
        signal="stepped-sine",
        grid="log",
        band=(5.0, f_top),
        n=12 if quick else 40,
        low=s_lo,
        high=s_hi,
    )
    n_lo, n_hi = mid(0.3, 0.7)
    add(
        "noise",
        "plant-broadband",
        "band-limited noise about mid-range: broadband frequency response (H1, coherence)",
        ("plant",),
        signal="noise",
        band=(0.0, f_top),
        low=n_lo,
        high=n_hi,
        duration=1.0 if quick else 4.0,
        seed=1,
    )
    add(
        "minor_loops",
        "validation",
        "nested minor loops (1 Hz, decay 0.75): held-out hysteresis validation",
        ("pi", "mpi", "rdpi", "tdnn"),
        signal="minor-loop",
        freq=1.0,
        decay=0.75,
        duration=3.0 if quick else 6.0,
    )
    sines = (1.0, 10.0, 50.0) if quick else (1.0, 5.0, 10.0, 20.0, 50.0, 100.0)
    for f in sines:
        if f > 0.4 * fs_hz:
            continue
        dur = (1.0 if quick else 2.0) if f == 1.0 else (0.5 if quick else 1.0)
        add(
            f"sine_{f:g}hz",
            "validation",
            f"full-range {f:g} Hz sine: held-out validation of the rate dependence",
            ("pi", "mpi", "rdpi", "tdnn"),
            signal="sine",
            freq=f,
            duration=dur,
        )
    add(
        "steps",
        "validation",
        "steps 0 -> 50 -> 25 -> 75 -> 0 % of the range: step response, creep, time constants",
        ("time-domain",),
        signal="steps",
        hold=0.2,
        duration=1.0,
    )
    return items


def plan_document(
    name: str,
    items: Sequence[PlanItem],
    drives: Sequence[Drive],
    *,
    limits: BenchLimits,
    rest_v: float,
    ramp_s: float,
    commands: Sequence[str],
    refine: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``plan.json`` document: each file's purpose, duration and the models it serves."""
    from piezoid import __version__

    files = []
    for it, dr, cmd in zip(items, drives, commands, strict=True):
        files.append(
            {
                "drive": f"{it.stem}.drive.csv",
                "log": f"{it.stem}.csv",
                "signal": it.spec.name,
                "role": it.role,
                "purpose": it.purpose,
                "models": list(it.models),
                "duration_s": round(dr.duration_s, 9),
                "n": int(dr.t.size),
                "max_slew_v_per_s": max_slew(dr.u, dr.fs_hz),
                "range_v": [float(np.min(dr.u)), float(np.max(dr.u))],
                "starts_v": float(dr.u.reshape(dr.t.size, -1)[0, 0]),
                "command": cmd,
                "adjustments": list(dr.adjustments),
            }
        )
    doc: dict[str, Any] = {
        "piezoid": "excitation-plan",
        "schema": 1,
        "version": __version__,
        "plan": name,
        "fs_hz": drives[0].fs_hz if drives else None,
        "limits": {
            "v_min": limits.v_min,
            "v_max": limits.v_max,
            "max_slew_v_per_s": limits.max_slew_v_per_s,
            "max_freq_hz": limits.max_freq_hz,
        },
        "rest_v": rest_v,
        "ramp_s": ramp_s,
        "total_duration_s": round(sum(d.duration_s for d in drives), 9),
        "files": files,
    }
    if refine:
        doc["refine"] = dict(refine)
    return doc


#: Pipeline roles of a plan's files, the preferred one first.
_IDENT_ROLES = ("identification", "identification-quasi-static")
_PLANT_ROLES = ("plant", "plant-broadband")


def load_plan(path: str | Path) -> dict[str, Any]:
    """Read and check a ``plan.json`` written by :func:`plan_document`.

    Raises
    ------
    DataError
        Not JSON, not an excitation plan of schema 1, or files without ``log`` and ``role``.
    """
    import json

    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DataError(f"{p}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataError(f"{p.name}: not a JSON plan ({exc})") from None
    if not isinstance(doc, dict) or doc.get("piezoid") != "excitation-plan":
        raise DataError(f'{p.name}: not an excitation plan (no "piezoid": "excitation-plan")')
    if doc.get("schema") != 1:
        raise DataError(f"{p.name}: plan schema {doc.get('schema')!r} is not supported (1)")
    files = doc.get("files")
    if not isinstance(files, list) or not files:
        raise DataError(f"{p.name}: 'files' must be a non-empty list")
    for i, f in enumerate(files):
        if not (isinstance(f, dict) and isinstance(f.get("log"), str) and "role" in f):
            raise DataError(f"{p.name}: files[{i}] needs a 'log' file name and a 'role'")
        if Path(f["log"]).name != f["log"]:
            raise DataError(f"{p.name}: files[{i}]: log {f['log']!r} must be a plain file name")
    return doc


def plan_logs(directory: str | Path) -> tuple[Path, list[Path], Path]:
    """The recorded logs of a plan directory, by pipeline role (file names from plan.json).

    Returns the identification log (rate-dependent if recorded, else quasi-static), the
    recorded validation logs in plan order, and the plant log (stepped sine if recorded,
    else noise).

    Raises
    ------
    DataError
        When no identification or no plant log of the plan has been recorded yet.
    """
    d = Path(directory)
    files = load_plan(d / "plan.json")["files"]

    def first(roles: tuple[str, ...], what: str) -> Path:
        for role in roles:
            for f in files:
                if f["role"] == role and (d / f["log"]).is_file():
                    return d / f["log"]
        wanted = [f["log"] for f in files if f["role"] in roles]
        raise DataError(
            f"{d}/plan.json: no {what} log recorded yet (expected one of "
            f"{', '.join(wanted) or 'none listed'})"
        )

    ident = first(_IDENT_ROLES, "identification")
    plant = first(_PLANT_ROLES, "plant")
    held = [d / f["log"] for f in files if f["role"] == "validation" and (d / f["log"]).is_file()]
    return ident, held, plant
