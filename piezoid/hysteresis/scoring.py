"""Where to start scoring a hysteresis model on a log whose initial state is unknown.

A held-out log usually starts wherever the operator left the actuator: mid-loop, with
a state the model cannot know. Play-operator models (PI, MPI, rate-dependent PI) have
the *wiping-out* property (Mayergoyz, *Mathematical Models of Hysteresis*): once the
input has swept a range R (from its lowest to its highest value so far, or back), every
play operator with a threshold up to R/2 has been driven into contact on both sides, so
its state, and the model output, no longer depend on the initial state. Scoring starts
where the input has covered its whole range to within :data:`RANGE_TOLERANCE` (2 %): a
measured input creeps and carries noise, so its exact extremes may come only at the end
of the log. Scoring from that sample compares the model with the data where the
comparison is fair.

Operators with thresholds above half the input range are never fully driven over such
a log; their state still carries the initial condition, so a score from that sample is
still affected by the unknown start (the note says how many of the model's thresholds
are above half the range). A TDNN has no such state but a delay line: its first
``delays`` samples are skipped (and, with memory operators, the wipe-out start too).
Creep lags are linear filters, not play operators: nothing wipes their state out, so
with creep the note says the score depends on the start until it has decayed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["RANGE_TOLERANCE", "predict_after", "score_start", "wipeout_start"]


#: The wipe-out start is where the input has covered all but this fraction of its range.
RANGE_TOLERANCE = 0.02


def wipeout_start(x: np.ndarray, tolerance: float = RANGE_TOLERANCE) -> int:
    """First sample [index] by which the input has covered its range to within ``tolerance``.

    The range covered by sample k is ``max(x[:k+1]) - min(x[:k+1])``; the start is the first
    k at which it reaches ``(1 - tolerance)`` of the whole log's. A measured periodic input
    creeps or carries noise, so its exact extremes fall anywhere over the log (often near its
    end); waiting for them would score only a few samples. Every play operator with a
    threshold up to half the covered range is wiped out by then.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    if x.size == 0:
        return 0
    covered = np.maximum.accumulate(x) - np.minimum.accumulate(x)
    return int(np.argmax(covered >= (1.0 - tolerance) * covered[-1]))


def _thresholds(model: str, direction: str, params: dict[str, Any]) -> np.ndarray | None:
    try:
        if model == "pi" and direction == "inverse":
            # the analytic inverse's thresholds are in µm; a PI with creep has none (its
            # inverse is solved per sample on the forward operators, thresholds in V)
            p = params.get("inverse")
            if p is None:
                return None
            return np.abs(np.asarray(p["thresholds"], dtype=np.float64))
        if model in ("pi", "rdpi"):
            # a rate-dependent PI is identified in its own direction: thresholds in its input unit
            return np.abs(np.asarray(params["thresholds"], dtype=np.float64))
        if model == "mpi" and direction == "forward":
            return np.abs(np.asarray(params["play"]["thresholds"], dtype=np.float64))
    except (KeyError, TypeError, ValueError):
        return None
    return None


def _slowest_creep_s(params: dict[str, Any]) -> float:
    """Slowest creep lag with a nonzero weight [s] (0 without creep)."""
    creep = params.get("creep")
    if creep is None and isinstance(params.get("play"), dict):
        creep = params["play"].get("creep")  # a modified PI's creep sits on its play part
    try:
        tau = np.asarray(creep["time_constants_s"], dtype=np.float64)
        w = np.asarray(creep["weights"], dtype=np.float64)
        return float(np.max(tau[w != 0], initial=0.0))
    except (KeyError, TypeError, ValueError, IndexError):
        return 0.0


def score_start(
    model: str,
    direction: str,
    x: np.ndarray,
    params: dict[str, Any],
    *,
    score_all: bool = False,
    warm: bool = False,
    min_scored: int = 16,
) -> tuple[int, list[str]]:
    """First sample to score and notes that say why.

    Parameters
    ----------
    model : str
        ``pi``, ``mpi``, ``rdpi`` or ``tdnn``.
    direction : str
        ``forward`` or ``inverse`` (which thresholds apply).
    x : ndarray
        The model's input over the log (V forward, µm inverse).
    params : dict
        The model's ``params`` (thresholds, TDNN delays).
    score_all : bool
        Score every sample (the caller knows the initial state, or wants it all); a
        TDNN's delay line still is not, unless ``warm``.
    warm : bool
        The model ran on input before ``x`` (a history, or ``x`` itself once): a TDNN's
        delay line holds real samples from the start.
    min_scored : int
        Fewest samples left to score; below that every sample is scored, with a note.

    Returns
    -------
    (int, list of str)
        Index of the first scored sample and the notes.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    if score_all:
        if model == "tdnn" and not warm:
            # the delay line starts filled with the first input: its outputs are a warm-up
            # (a network trained on real histories gives anything there), not a prediction
            d = min(int(params.get("delays", 0)), max(x.size - 1, 0))
            return d, [f"the first {d} samples (the TDNN delay line filling) are not scored"]
        return 0, []
    notes: list[str] = []
    start = 0
    uses_plays = model != "tdnn" or int(params.get("memory_operators", 0) or 0) > 0
    if model == "tdnn":
        start = int(params.get("delays", 0))
        notes.append(f"the first {start} samples (the TDNN delay line) are not scored")
    if uses_plays:
        k = wipeout_start(x)
        if x.size - k < min_scored or np.ptp(x[k:]) < 0.5 * np.ptp(x):
            notes.append(
                "the input does not sweep its range after visiting both extremes (a step, "
                "a ramp, or an extreme at the end), so the initial state is never wiped "
                "out: scored from the start, and the score depends on it"
            )
        else:
            if k > start:
                start = k
            half = 0.5 * float(np.ptp(x[: k + 1]))  # thresholds up to this are wiped out
            r = _thresholds(model, direction, params)
            above = 0 if r is None else int(np.sum(r > half))
            note = (
                "scored from the sample by which the input has covered its range to within "
                f"{100 * RANGE_TOLERANCE:g} % (wiping-out: independent of the unknown initial "
                f"state for thresholds up to half the range covered, {half:.4g})"
            )
            if above:
                note += (
                    f"; {above} of the model's thresholds are larger: their state still "
                    "depends on the start, so the score does too"
                )
            notes.append(note)
    tau = _slowest_creep_s(params)
    if tau > 0:
        notes.append(
            f"the creep lags (slowest {tau:.3g} s) start at rest at the first sample and are "
            "not wiped out: until a few of that time constant have passed the score still "
            "depends on the unknown start"
        )
    return min(start, max(x.size - 1, 0)), notes


def predict_after(
    predictor: Any,
    x: np.ndarray,
    dt: float,
    *,
    history: np.ndarray | None = None,
    periodic: bool = False,
) -> np.ndarray:
    """The model's output for ``x`` after a given past, which sets the operators' state.

    Parameters
    ----------
    predictor : object with ``predict(x, dt)``
        A hysteresis model (either direction).
    x : ndarray, shape (n,)
        Model input (drive [V] forward, displacement [µm] inverse).
    dt : float
        Sample period [s].
    history : ndarray, optional
        Input that came before ``x`` (an earlier log); run first, its output dropped.
    periodic : bool
        Run ``x`` once more before everything (the state of a periodic excitation).

    Returns
    -------
    ndarray, shape (n,)
        The output over ``x`` only.
    """
    parts = [np.asarray(x, dtype=np.float64)] if periodic else []
    if history is not None:
        parts.append(np.asarray(history, dtype=np.float64))
    n_prefix = sum(p.size for p in parts)
    return predictor.predict(np.concatenate([*parts, x]), dt)[n_prefix:]
