"""Gains chosen by simulated tracking on the full identified plant (SMC, backstepping).

A candidate law closes the loop on the full plant (ZOH at the sample period, the
amplifier's saturation included) around a 5 Hz triangle over 20-80 % of the stroke,
with the static inverse ``r / K`` as its feedforward, while the plant's gain is off by
-20 % and +25 %: a feedforward is never exact (the hysteresis's local slope varies
about that much along a loop), and the feedback has to remove what it leaves, together
with an input offset of 3 % of the drive range (creep and drift the feedforward does not
know), and, at the nominal gain, while the plant's first resonance is 10 % below and
above the identified one (the model-based laws invert the model's resonance, so an
error in it is theirs to survive). The cost is the worst of these RMS errors after the
first period; a candidate
whose loop is unbounded, or diverges when the plant's gain is 1.5 times the model's
(3.5 dB of gain margin, tested by simulation) or when it starts at rest far from the
reference, is refused. The measurement carries 15 nm RMS of white noise, so the tuning
does not buy tracking with noise amplification.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import lru_cache
from typing import Any

import numpy as np

from piezoid.design.discrete_plant import DiscretePlant, run_law_loop

__all__ = ["GAIN_SCALES", "margin_ok", "tracking_cost", "tune_by_tracking"]

#: Plant-gain errors the tuning tracks through, and the one it must stay bounded at.
GAIN_SCALES = (0.8, 1.25)
MARGIN_SCALE = 1.5
#: Errors of the identified resonance frequency the tuning tracks through (the model-based
#: laws invert the model's resonance; a stage warms up, a load shifts it).
RESONANCE_SCALES = (0.9, 1.1)
#: Sensor noise in the tuning runs [µm RMS] (the validation's default, a capacitive sensor's).
NOISE_RMS_UM = 0.015
#: An input offset the feedforward misses, as a fraction of the drive range (creep, drift).
DRIFT = 0.03


def shifted_resonance(
    full: tuple[list[float], list[float]], factor: float
) -> tuple[list[float], list[float]]:
    """The plant with its complex poles' natural frequencies times ``factor``, same DC gain."""
    num, den = np.asarray(full[0], float), np.asarray(full[1], float)
    poles = np.roots(den)
    moved = np.where(np.abs(poles.imag) > 0, poles * factor, poles)
    den2 = np.real(np.poly(moved)) * den[0]
    return (num * den2[-1] / den[-1]).tolist(), den2.tolist()


def _run(
    doc, plant: DiscretePlant, ts, v_range, r, scale: float, from_rest: bool = False, true=None
) -> np.ndarray:
    """Close the loop on ``true`` (default: the plant) with its gain times ``scale``."""
    from piezoid.design.laws import controller_law

    law = controller_law(doc, ts, v_range, with_feedforward=True)
    rdot = np.gradient(r, ts)
    rddot = np.gradient(rdot, ts)
    u_ff = r / plant.dc
    p = plant if true is None else true
    scaled = DiscretePlant(p.a, p.b * scale, p.c, p.d * scale, p.dc * scale)
    u0 = v_range[0] if from_rest else float(u_ff[0]) / scale
    nz = NOISE_RMS_UM * np.random.default_rng(0).standard_normal(r.size)
    # a slow drift the feedforward does not know (creep), against the gain error's sign
    d = DRIFT * (v_range[1] - v_range[0]) * (1.0 if scale < 1 else -1.0)
    ys, _ = run_law_loop(
        scaled, law, r, rdot, rddot, noise=nz, u_ff=u_ff, offset=d, u0=u0 if from_rest else u0 + d
    )
    return ys


@lru_cache(maxsize=16)
def _plants(num: tuple[float, ...], den: tuple[float, ...], ts: float) -> tuple[DiscretePlant, ...]:
    """The plant and its resonance-shifted versions, discretised once per design."""
    full = (list(num), list(den))
    shifted = [DiscretePlant.from_tf(*shifted_resonance(full, f), ts) for f in RESONANCE_SCALES]
    return (DiscretePlant.from_tf(*full, ts), *shifted)


def _key(full) -> tuple[tuple[float, ...], tuple[float, ...]]:
    return tuple(float(v) for v in full[0]), tuple(float(v) for v in full[1])


def _setup(full, ts, v_range, duration_s):
    plant = _plants(*_key(full), float(ts))[0]
    stroke = plant.dc * (v_range[1] - v_range[0])
    t = np.arange(round(duration_s / ts)) * ts
    r = stroke * (0.2 + 0.6 * (1 - np.abs(2 * ((5 * t) % 1) - 1)))
    return plant, stroke, t, r


def tracking_cost(
    doc: dict[str, Any],
    full: tuple[list[float], list[float]],
    ts: float,
    v_range: tuple[float, float],
    *,
    duration_s: float = 0.4,
    stop_above: float = float("inf"),
) -> float:
    """Worst RMS error [µm] after the first 0.2 s (inf: unbounded).

    Over :data:`GAIN_SCALES` and, at the nominal gain, :data:`RESONANCE_SCALES`. Once the
    worst so far reaches ``stop_above`` [µm] the rest is not run and that (a lower bound of
    the cost) is returned: enough to know the candidate loses.
    """
    plant, stroke, t, r = _setup(full, ts, v_range, duration_s)
    keep = t >= 0.2
    worst = 0.0
    shifted = _plants(*_key(full), float(ts))[1:]
    cases = [(s, None) for s in GAIN_SCALES] + [(1.0, p) for p in shifted]
    for s, true in cases:
        ys = _run(doc, plant, ts, v_range, r, s, true=true)
        if not np.all(np.isfinite(ys)) or np.max(np.abs(ys)) > 10 * stroke:
            return float("inf")
        worst = max(worst, float(np.sqrt(np.mean((r[keep] - ys[keep]) ** 2))))
        if worst >= stop_above:
            break
    return worst


def margin_ok(
    doc: dict[str, Any],
    full: tuple[list[float], list[float]],
    ts: float,
    v_range: tuple[float, float],
    *,
    duration_s: float = 0.4,
) -> bool:
    """The loop follows the triangle with the plant's gain x 1.5, and from rest.

    Two runs: the plant's gain times :data:`MARGIN_SCALE`, and the nominal plant started
    at rest at the amplifier's minimum (a large first error that drives the law into
    saturation, where high-gain laws can lock into a limit cycle). Each must stay within
    half the stroke of the reference after the first 0.2 s (no divergence, no limit cycle).
    """
    plant, stroke, t, r = _setup(full, ts, v_range, duration_s)
    keep = t >= 0.2
    for scale, rest in ((MARGIN_SCALE, False), (1.0, True)):
        ys = _run(doc, plant, ts, v_range, r, scale, from_rest=rest)
        if not (np.all(np.isfinite(ys)) and np.max(np.abs(ys - r)[keep]) < 0.5 * stroke):
            return False
    return True


def tune_by_tracking(
    make_doc: Callable[[dict[str, float]], dict[str, Any]],
    candidates: Iterable[dict[str, float]],
    full: tuple[list[float], list[float]],
    ts: float,
    v_range: tuple[float, float],
) -> tuple[dict[str, float] | None, float, int]:
    """The candidate with the lowest :func:`tracking_cost` that passes :func:`margin_ok`.

    Returns (gains or None, its cost [µm], number of candidates evaluated).
    """
    best, best_cost, n = None, float("inf"), 0
    for g in candidates:
        n += 1
        doc = make_doc(g)
        c = tracking_cost(doc, full, ts, v_range, stop_above=best_cost)
        if c < best_cost and margin_ok(doc, full, ts, v_range):
            best, best_cost = g, c
    return best, best_cost, n


def tune_with_observer(
    make_doc: Callable[[dict[str, float]], dict[str, Any]],
    candidates_at: Callable[[float], list[dict[str, float]]],
    fractions: Iterable[float],
    full: tuple[list[float], list[float]],
    ts: float,
    v_range: tuple[float, float],
) -> tuple[dict[str, float] | None, float, int]:
    """:func:`tune_by_tracking` over ``candidates_at(f)`` for each observer bandwidth in turn.

    ``fractions`` are omega_o / omega_m, widest first; the first that yields a candidate
    passing :func:`margin_ok` is kept (a narrower observer is the fallback, not a rival).
    Returns (gains or None, cost [µm], number of candidates evaluated over all).
    """
    total = 0
    for f in fractions:
        g, cost, n = tune_by_tracking(make_doc, candidates_at(f), full, ts, v_range)
        total += n
        if g is not None:
            return g, cost, total
    return None, float("inf"), total
