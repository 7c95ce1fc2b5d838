"""Checks of meaning: option values, physical magnitudes, fit quality, artifact contents.

The artifact loader (:mod:`piezoid.artifacts`) checks structure: kind, schema, fixed
fields, finite numbers. This module checks what the numbers mean, so that a log, a
command line or a hand-edited artifact that makes no physical sense is refused with
one line naming the file and the field, the row and column, or the option.

Thresholds (stated in ``--help`` and the README):

* a drive beyond :data:`MAX_ABS_VOLTAGE_V` (1e6 V) or a displacement beyond
  :data:`MAX_ABS_DISPLACEMENT_UM` (1e9 µm = 1 km), after unit conversion, is not a
  measurement;
* a plant fit explains nothing when its relative error exceeds
  :data:`MAX_PLANT_REL_ERROR` (0.5), or when the coherence (broadband estimate) is
  below :data:`MIN_COHERENCE` (0.5) at 90 % or more of the frequencies (no usable
  excitation);
* a hysteresis fit explains nothing when its training R² is below
  :data:`MIN_HYSTERESIS_R2` (0.5), and is written with a warning when its R² is below
  :data:`WEAK_HYSTERESIS_R2` (0.9) or its RMSE above :data:`WEAK_HYSTERESIS_RMSE_PCT`
  (10 % of the output span).

Library module: no click, no printing.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

from piezoid.errors import ArtifactError, ArtifactFieldError, DataError, OptionError

__all__ = [
    "COHERENCE_LOW_FRACTION",
    "MAX_ABS_DISPLACEMENT_UM",
    "MAX_ABS_VOLTAGE_V",
    "MAX_DELAY_S",
    "MAX_PLANT_REL_ERROR",
    "MAX_Q_ORDER",
    "MAX_RC_N",
    "MAX_SAMPLES",
    "MIN_COHERENCE",
    "MIN_HYSTERESIS_R2",
    "WEAK_HYSTERESIS_R2",
    "WEAK_HYSTERESIS_RMSE_PCT",
    "check_artifact",
    "check_log_magnitudes",
    "check_positive",
    "check_range_order",
    "check_rc_period",
    "check_samples",
    "hysteresis_fit_problems",
    "hysteresis_fit_warnings",
    "loop_verdict",
    "plant_fit_problems",
    "plant_order_problem",
    "unbounded_verdict",
]

#: Largest |drive| [V] accepted in a log; piezo amplifiers stay below a few kV.
MAX_ABS_VOLTAGE_V = 1e6
#: Largest |displacement| [µm] accepted in a log (1 km).
MAX_ABS_DISPLACEMENT_UM = 1e9
#: A plant fit with a larger relative error ``||H - G|| / ||H||`` explains nothing.
MAX_PLANT_REL_ERROR = 0.5
#: With a coherence estimate, some frequency must reach at least this coherence.
MIN_COHERENCE = 0.5
#: No usable excitation when at least this fraction of the frequencies is below MIN_COHERENCE.
COHERENCE_LOW_FRACTION = 0.9
#: A hysteresis fit with a lower R² on its training data explains nothing.
MIN_HYSTERESIS_R2 = 0.5
#: Below this training R² a hysteresis fit is kept with a warning (the sample stage's
#: fits reach 0.99 and more; one branch of a butterfly loop fitted by MPI gave 0.59).
WEAK_HYSTERESIS_R2 = 0.9
#: Above this training RMSE [% of the output span] a fit is kept with a warning.
WEAK_HYSTERESIS_RMSE_PCT = 10.0

#: Factor from a column unit to V (input) or µm (output).
_VOLT = {"V": 1.0, "kV": 1e3, "mV": 1e-3}
_MICRON = {"um": 1.0, "nm": 1e-3, "mm": 1e3, "m": 1e6}


# ---------------------------------------------------------------- option values


def check_positive(value: float | int | None, option: str, *, allow_zero: bool = False) -> None:
    """Refuse ``option`` <= 0 (or < 0 with ``allow_zero``); None means not given."""
    if value is None:
        return
    bad = value < 0 if allow_zero else value <= 0
    if bad or (isinstance(value, float) and not math.isfinite(value)):
        need = ">= 0" if allow_zero else "> 0"
        raise OptionError(f"{option} must be {need}, got {value:g}")


def check_range_order(lo: float | None, hi: float | None, lo_name: str, hi_name: str) -> None:
    """Refuse ``lo >= hi`` (e.g. ``--vmin`` and ``--vmax``)."""
    if lo is None or hi is None:
        return
    for v, name in ((lo, lo_name), (hi, hi_name)):
        if not math.isfinite(v):
            raise OptionError(f"{name} must be finite, got {v:g}")
    if not lo < hi:
        raise OptionError(f"{lo_name} {lo:g} must be below {hi_name} {hi:g}")


#: Most samples one signal may hold: 5e7 (400 MB as float64; 2.8 h at 5 kHz). Larger
#: requests are refused before anything is allocated, with the estimate in the message.
MAX_SAMPLES = 50_000_000
#: Longest repetitive-control memory N [samples] (Li et al. 2019 use 4000; 1e6 is 200 s at
#: 5 kHz): a design option and an artifact field share this bound.
MAX_RC_N = 1_000_000
#: Highest order p of the zero-phase RC filter ((z^-1 + 2 + z)/4)^p (default 4).
MAX_Q_ORDER = 64
#: Longest plant dead time [s] a plant-model artifact may carry (a piezo stage's is µs-ms).
MAX_DELAY_S = 1.0


def _bytes(n: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def check_samples(n: float, what: str) -> None:
    """Refuse a signal of more than :data:`MAX_SAMPLES` samples, before it is allocated.

    Parameters
    ----------
    n : float
        The estimated number of samples.
    what : str
        What asked for them, for the message (e.g. ``--duration 1e7 at 5000 Hz``).

    Raises
    ------
    OptionError
        ``"--duration 1e7 s at 5000 Hz is 5e+10 samples, 400 GB; ..."`` (exit 2).
    """
    if n <= MAX_SAMPLES:
        return
    raise OptionError(
        f"{what} is {n:.3g} samples, {_bytes(8.0 * n)} as float64; piezoid holds at most "
        f"{MAX_SAMPLES:.3g} samples ({_bytes(8.0 * MAX_SAMPLES)}) in one signal"
    )


def check_rc_period(period_s: float, ts: float, what: str = "--period") -> int:
    """The repetitive-control memory ``N = period / ts`` [samples], refused above MAX_RC_N.

    Raises
    ------
    OptionError
        Naming ``what``, the period, the sample period and N (exit 2).
    """
    n = period_s / ts
    if not n <= MAX_RC_N:
        raise OptionError(
            f"{what} {period_s:g} s at Ts {ts:g} s is N = {n:.3g} samples of repetitive-control "
            f"memory; at most {MAX_RC_N:g} (a shorter period or a longer Ts)"
        )
    return round(n)


def plant_order_problem(nb: int, na: int) -> str | None:
    """Why ``B(s)/A(s)`` degrees cannot be fitted (None when they can).

    The fit needs ``na >= 1`` and ``0 <= nb <= na`` (a proper transfer function).
    """
    if nb < 0:
        return f"--nb must be >= 0, got {nb}"
    if na < 1:
        return f"--na must be >= 1, got {na}"
    if nb > na:
        return f"--nb {nb} exceeds --na {na}: the fit needs a proper model (nb <= na)"
    return None


def check_band_in_log(band: tuple[float | None, float | None], fs: float, duration: float) -> None:
    """Refuse a ``--band`` that holds no frequency the log can resolve.

    Resolvable: from ``1 / duration`` up to the Nyquist frequency ``fs / 2`` [Hz].
    """
    lo, hi = band
    nyq = fs / 2.0
    f_min = 1.0 / duration if duration > 0 else 0.0
    if lo is not None and lo >= nyq:
        raise OptionError(
            f"--band {lo:g}:{'' if hi is None else f'{hi:g}'} Hz is empty: it starts at or above "
            f"the Nyquist frequency {nyq:.6g} Hz of the log"
        )
    if hi is not None and hi <= f_min:
        raise OptionError(
            f"--band {'' if lo is None else f'{lo:g}'}:{hi:g} Hz is empty: it ends at or below "
            f"{f_min:.6g} Hz, the lowest frequency a {duration:.6g} s log resolves"
        )


# ---------------------------------------------------------------- log magnitudes


def _first_beyond(values: Any, limit: float) -> tuple[int, int] | None:
    import numpy as np

    a = np.abs(np.asarray(values, dtype=np.float64))
    a2 = a.reshape(a.shape[0], -1)
    bad = np.argwhere(a2 > limit)
    if bad.size == 0:
        return None
    return int(bad[0][0]), int(bad[0][1])


def _column(cols: Any, k: int) -> str:
    if isinstance(cols, str) or cols is None:
        return str(cols)
    return str(cols[k])


_UNIT_IN_NAME = re.compile(r"[\[(]\s*(?P<unit>[^\])]*?)\s*[\])]\s*$")


def _unit_problem(role: str, unit: str) -> str | None:
    known = _VOLT if role == "input" else _MICRON
    canon = {k.lower(): k for k in known}
    canon["µm"] = "um"
    if unit.lower() in canon:
        return None
    what = "drive" if role == "input" else "displacement"
    return f"unknown {what} unit {unit!r}; piezoid reads {', '.join(known)}"


def check_column_units(
    input_col: str | None,
    output_col: str | None,
    input_unit: str | None = None,
    output_unit: str | None = None,
) -> None:
    """Refuse ``--input-col``/``--output-col`` names whose bracketed unit piezoid cannot convert.

    A column whose unit an ``--input-unit``/``--output-unit`` names is not judged.

    Raises
    ------
    OptionError
        Naming the option and the unit (exit 2, before the log is read).
    """
    for option, role, value, override in (
        ("--input-col", "input", input_col, input_unit),
        ("--output-col", "output", output_col, output_unit),
    ):
        if override is not None:
            continue
        for name in (value or "").split(","):
            m = _UNIT_IN_NAME.search(name.strip())
            if m and m.group("unit"):
                problem = _unit_problem(role, m.group("unit"))
                if problem:
                    raise OptionError(f"{option} {name.strip()!r}: {problem}")


def check_log_magnitudes(log: Any) -> None:
    """Refuse drives beyond 1e6 V and displacements beyond 1e9 µm, after unit conversion.

    Parameters
    ----------
    log : piezoid.data.Log
        A log as read (before channel selection), its signals already converted to V
        and µm. A signal kept in another unit (``--input-unit``/``--output-unit`` with a
        unit piezoid does not convert) is not judged.

    Raises
    ------
    DataError
        Naming the file, the row (1 = first data row) and the column.
    """
    where = "sample" if getattr(log, "resampled", False) else "row"
    for role, arr, limit, unit in (
        ("input", log.u, MAX_ABS_VOLTAGE_V, "V"),
        ("output", log.y, MAX_ABS_DISPLACEMENT_UM, "um"),
    ):
        if log.units.get(role, unit) != unit:
            continue
        hit = _first_beyond(arr, limit)
        if hit is None:
            continue
        k, c = hit
        value = float(arr.reshape(arr.shape[0], -1)[k, c])
        what = "drive" if role == "input" else "displacement"
        raise DataError(
            f"{log.source}: {where} {k + 1}: column {_column(log.columns.get(role), c)!r}: "
            f"{what} {value:.6g} {unit} is beyond physical sense "
            f"(|{'u' if role == 'input' else 'y'}| > {limit:g} {unit})"
        )


# ---------------------------------------------------------------- fit quality


def plant_fit_problems(rel_error: float, coherence: Any = None) -> list[str]:
    """Reasons a plant fit explains nothing (empty when it is usable).

    Parameters
    ----------
    rel_error : float
        Relative fit error ``||H - G|| / ||H||`` over the fitted points.
    coherence : array_like, optional
        Coherence of the FRF estimate per frequency (broadband H1 only).
    """
    problems = []
    if coherence is not None:
        import numpy as np

        c = np.asarray(coherence, dtype=np.float64)
        c = c[np.isfinite(c)]
        # uncorrelated signals give a coherence near 1/(segments averaged) with scattered
        # peaks above 0.5, so "below 0.5 almost everywhere" is the test, not "everywhere"
        low = float(np.mean(c < MIN_COHERENCE)) if c.size else 1.0
        if low >= COHERENCE_LOW_FRACTION:
            where = "every frequency" if low == 1.0 else f"{100 * low:.0f} % of the frequencies"
            problems.append(
                f"no usable excitation: coherence below {MIN_COHERENCE:g} at {where} "
                f"(median {float(np.median(c)) if c.size else 0.0:.2g}); "
                "the output does not follow the input"
            )
    if not (math.isfinite(rel_error) and rel_error <= MAX_PLANT_REL_ERROR):
        problems.append(
            f"the fit explains too little: relative error {rel_error:.3g} > {MAX_PLANT_REL_ERROR:g}"
        )
    return problems


def hysteresis_fit_problems(
    train_metrics: Mapping[str, Any], *, data: str = "training"
) -> list[str]:
    """Reasons a hysteresis fit explains nothing: R² below 0.5 (or undefined).

    ``data`` names the log the metrics are of in the message (``training``, ``held-out``).
    """
    r2 = train_metrics.get("r2")
    if r2 is None or not isinstance(r2, (int, float)) or not math.isfinite(r2):
        return [f"the fit explains nothing: {data} R² is undefined ({r2!r})"]
    if r2 < MIN_HYSTERESIS_R2:
        return [
            f"the fit explains too little: {data} R² {r2:.4g} < {MIN_HYSTERESIS_R2:g} "
            "(check the column roles, the sign and the units of the data)"
        ]
    return []


def hysteresis_fit_warnings(
    train_metrics: Mapping[str, Any], *, data: str = "training"
) -> list[str]:
    """Reasons to distrust a usable hysteresis fit: R² below 0.9 or RMSE above 10 % of span.

    Empty for a fit that :func:`hysteresis_fit_problems` refuses (it says more).
    """
    if hysteresis_fit_problems(train_metrics, data=data):
        return []
    r2 = float(train_metrics["r2"])
    pct = train_metrics.get("rmse_pct")
    pct = float(pct) if isinstance(pct, (int, float)) and math.isfinite(pct) else None
    if r2 >= WEAK_HYSTERESIS_R2 and (pct is None or pct <= WEAK_HYSTERESIS_RMSE_PCT):
        return []
    what = f"{data} R² {r2:.3g}" + ("" if pct is None else f", RMSE {pct:.3g} % of the span")
    return [
        f"a weak fit: {what} (below R² {WEAK_HYSTERESIS_R2:g} or above "
        f"{WEAK_HYSTERESIS_RMSE_PCT:g} % RMSE); the model misses part of the loop (a branch "
        "it cannot represent, such as one side of a butterfly loop, or the wrong model)"
    ]


# ---------------------------------------------------------------- validation verdict


#: Why a validation without a feedback controller fails (its verdict line).
NO_CONTROLLER_LINE = (
    "controller given: FAIL (no feedback controller: nothing closed a loop to validate; "
    "give --controller, feedforward-only runs are reported but not accepted)"
)
#: Why a validation without any loop fails.
NO_LOOP_LINE = "loops run: FAIL (no loop was run: the controllers given close no loop)"


def loop_verdict(
    passed: bool,
    checks: list[str],
    runs: Mapping[str, Mapping[str, Mapping[str, Any]]],
    reference_rms: Mapping[str, float] | None = None,
    *,
    n_controllers: int | None = None,
) -> tuple[bool, list[str]]:
    """The verdict of a validation: its criteria, and conditions no criterion overrides.

    A validation fails, with one FAIL line each, when

    * no feedback controller was given (``n_controllers`` 0), or no loop was run at all;
    * a loop is unbounded (:func:`unbounded_verdict`);
    * on some reference even its best bounded configuration does not track: its RMSE is
      not below the reference's RMS about its own mean over the scored window
      (``reference_rms`` [µm]), i.e. holding the reference's mean would do as well.

    Parameters
    ----------
    passed : bool
        The verdict of the acceptance criteria.
    checks : list of str
        Their lines; "no acceptance criteria given" is dropped when a condition fails.
    runs : mapping
        Reference name -> configuration -> metrics with ``bounded`` and ``rmse`` [µm].
    reference_rms : mapping, optional
        Reference name -> RMS of the reference about its mean [µm]; references not
        named are not judged for tracking.

    Returns
    -------
    (bool, list of str)
    """

    def without_default(lines: list[str]) -> list[str]:
        return [c for c in lines if c != "no acceptance criteria given"]

    if n_controllers == 0:
        return False, [*without_default(checks), NO_CONTROLLER_LINE]
    if not any(len(cfgs) for cfgs in runs.values()):
        return False, [*without_default(checks), NO_LOOP_LINE]
    passed, checks = unbounded_verdict(passed, checks, runs)
    bad = []
    for ref, cfgs in runs.items():
        size = (reference_rms or {}).get(ref)
        ok = {c: m for c, m in cfgs.items() if m.get("bounded") and "rmse" in m}
        if size is None or not ok:
            continue
        best = min(ok, key=lambda c: float(ok[c]["rmse"]))
        rmse = float(ok[best]["rmse"])
        if not rmse < size:
            bad.append(f"{ref}: best '{best}' RMSE {rmse:.4g} um >= {size:.4g} um")
    if not bad:
        return passed, checks
    more = (
        f"; and {len(bad) - 3} more reference{'s' if len(bad) > 4 else ''}" if len(bad) > 3 else ""
    )
    line = (
        "tracking error below the reference's RMS about its mean: FAIL ("
        + "; ".join(bad[:3])
        + more
        + "; holding the reference's mean would track as well)"
    )
    return False, [*without_default(checks), line]


def unbounded_verdict(
    passed: bool, checks: list[str], runs: Mapping[str, Mapping[str, Mapping[str, Any]]]
) -> tuple[bool, list[str]]:
    """A validation with an unbounded loop does not pass, whatever the criteria say.

    Parameters
    ----------
    passed : bool
        The verdict of the acceptance criteria.
    checks : list of str
        Their lines; "no acceptance criteria given" is dropped when a loop failed.
    runs : mapping
        Reference name -> configuration -> metrics with a ``bounded`` flag.

    Returns
    -------
    (bool, list of str)
        The verdict and the criteria lines with one FAIL line naming the unbounded loops.
    """
    bad = sorted(
        {cfg for ref in runs.values() for cfg, m in ref.items() if not m.get("bounded", False)}
    )
    if not bad:
        return passed, checks
    lines = [c for c in checks if c != "no acceptance criteria given"]
    lines.append(f"every loop bounded: FAIL (unbounded: {', '.join(bad)})")
    return False, lines


# ---------------------------------------------------------------- artifacts


#: Largest |coefficient| of a monic-normalised transfer function that is still physical.
_MAX_COEF = 1e120


def _numbers(node: Any, field: str, source: str) -> list[float]:
    if not isinstance(node, Sequence) or isinstance(node, str):
        raise ArtifactError(f"{source}: {field} must be a list of numbers")
    out = []
    for i, v in enumerate(node):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ArtifactError(f"{source}: {field}[{i}] must be a number, got {v!r}")
        out.append(float(v))
    return out


def _check_tf(num: list[float], den: list[float], field: str, source: str) -> None:
    if not den:
        raise ArtifactError(f"{source}: {field}.den is empty")
    if not any(den):
        raise ArtifactError(f"{source}: {field}.den is all zero")
    if den[0] == 0:
        raise ArtifactError(
            f"{source}: {field}.den[0] is 0: the leading denominator coefficient must be nonzero"
        )
    if not num:
        raise ArtifactError(f"{source}: {field}.num is empty")
    if not any(num):
        raise ArtifactError(f"{source}: {field}.num is all zero: the plant has no gain")
    if len(num) > len(den):
        raise ArtifactError(
            f"{source}: {field} is improper: numerator degree {len(num) - 1} "
            f"> denominator degree {len(den) - 1}"
        )
    lead = den[0]
    for part, coefs in (("num", num), ("den", den)):
        for i, c in enumerate(coefs):
            if not math.isfinite(c / lead) or abs(c / lead) > _MAX_COEF:
                raise ArtifactError(
                    f"{source}: {field}.{part}[{i}] = {c:.6g} is absurd "
                    f"(|{part}[{i}] / den[0]| > {_MAX_COEF:g})"
                )


def _close(a: Any, b: Any, rtol: float = 1e-6) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return abs(float(a) - float(b)) <= rtol * max(abs(float(a)), abs(float(b)), 1e-300)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_close(x, y, rtol) for x, y in zip(a, b, strict=True))
    return a == b


def _check_plant(doc: Mapping[str, Any], source: str) -> None:
    import numpy as np

    from piezoid.errors import FitError
    from piezoid.plant import reduce as red

    tf = doc["tf"]
    if not isinstance(tf, Mapping):
        raise ArtifactError(f"{source}: tf must be an object with num and den")
    num = _numbers(tf["num"], "tf.num", source)
    den = _numbers(tf["den"], "tf.den", source)
    _check_tf(num, den, "tf", source)
    tau = tf.get("delay_s", 0.0)
    if tau is not None and not (
        isinstance(tau, (int, float)) and not isinstance(tau, bool) and 0 <= tau <= MAX_DELAY_S
    ):
        raise ArtifactFieldError(
            f"{source}: tf.delay_s must be a dead time of 0..{MAX_DELAY_S:g} s, got {tau!r}"
        )
    frf = doc["frf"]
    if isinstance(frf, Mapping):
        lens = {k: len(frf[k]) for k in ("freq_hz", "re", "im") if isinstance(frf[k], list)}
        if len(lens) < 3 or len(set(lens.values())) != 1:
            raise ArtifactError(
                f"{source}: frf.freq_hz, frf.re and frf.im must be equal-length lists"
            )
    reduced = doc["reduced"]
    if not isinstance(reduced, Mapping):
        raise ArtifactError(f"{source}: reduced must be an object")
    n, d = np.asarray(num), np.asarray(den)
    # the stored reductions are derived from tf: recompute them and compare (rtol 1e-6
    # leaves room for a hand-rounded value but not for a different model)
    for name, f in (
        ("third_order", red.third_order),
        ("second_order", red.second_order),
        ("first_order", red.first_order),
    ):
        stored = reduced[name]
        if not isinstance(stored, Mapping):
            raise ArtifactError(f"{source}: reduced.{name} must be an object")
        if "error" in stored:
            continue
        try:
            fresh = f(n, d)
        except (FitError, ValueError, ZeroDivisionError, np.linalg.LinAlgError) as exc:
            raise ArtifactError(
                f"{source}: reduced.{name} is stored, but tf has no {name.replace('_', '-')} "
                f"reduction ({exc})"
            ) from None
        for key, value in fresh.items():
            if key not in stored:
                raise ArtifactError(f"{source}: reduced.{name} is missing field {key!r}")
            if not _close(stored[key], value):
                raise ArtifactError(
                    f"{source}: reduced.{name}.{key} = {stored[key]!r} disagrees with tf "
                    f"(recomputed {value!r}); the file was edited inconsistently"
                )


#: Gains each controller method's law and report need.
_NEEDED_GAINS: dict[str, tuple[str, ...]] = {
    "pavpf": ("omega_b",),
    "pvpf": ("omega_b",),
    "pid": ("kp", "ki", "kd", "kb", "tau_f"),
    "multirate": ("kp", "ki", "kd", "kb", "tau_f"),
    "rc": ("N", "m1", "kR", "alpha"),
    "smc": ("lam", "eta", "tau"),
    "backstepping": ("k1", "k2", "beta"),
}


def _check_controller(doc: Mapping[str, Any], source: str) -> None:
    method = doc["method"]
    if not isinstance(method, str):
        raise ArtifactError(f"{source}: method must be a string, got {method!r}")
    gains = doc["gains"]
    if not isinstance(gains, Mapping):
        raise ArtifactError(f"{source}: gains must be an object")
    for key in _NEEDED_GAINS.get(method, ()):
        if key not in gains:
            raise ArtifactError(f"{source}: a {method} controller needs gains.{key}, it is missing")
        v = gains[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ArtifactError(f"{source}: gains.{key} must be a number, got {v!r}")
    ts = doc["discrete"]["ts"]
    if isinstance(ts, bool) or not isinstance(ts, (int, float)) or not ts > 0:
        raise ArtifactError(
            f"{source}: discrete.ts must be a positive sample period [s], got {ts!r}"
        )
    blocks = doc["discrete"].get("blocks") if isinstance(doc["discrete"], Mapping) else None
    if isinstance(blocks, Mapping):
        for name, blk in blocks.items():
            if not isinstance(blk, Mapping) or "a" not in blk or "b" not in blk:
                raise ArtifactError(f"{source}: discrete.blocks.{name} needs a and b")
            a = _numbers(blk["a"], f"discrete.blocks.{name}.a", source)
            _numbers(blk["b"], f"discrete.blocks.{name}.b", source)
            if not a or a[0] == 0:
                raise ArtifactError(
                    f"{source}: discrete.blocks.{name}.a[0] is 0: the difference equation "
                    "a[0] y[k] = ... cannot be solved for y[k]"
                )
    if method in ("pavpf", "pvpf") and not (isinstance(blocks, Mapping) and len(blocks) >= 2):
        raise ArtifactError(f"{source}: a {method} controller needs two discrete.blocks")
    _check_gain_ranges(method, gains, source)
    if method == "rc":
        n, m1 = gains["N"], gains["m1"]
        if not (int(n) == n and int(m1) == m1 and 0 <= m1 < n):
            raise ArtifactError(
                f"{source}: gains.N = {n!r} and gains.m1 = {m1!r} must be integers, 0 <= m1 < N"
            )
    _trial(doc, source, "controller")


#: Most feedforward updates per feedback sample of a multirate controller (gains.N).
MAX_MULTIRATE_N = 1000

#: Integer gains that size buffers or loops: method -> gain -> (lowest, highest).
_INTEGER_GAINS: dict[str, dict[str, tuple[int, int]]] = {
    "rc": {"N": (4, MAX_RC_N), "q_order": (0, MAX_Q_ORDER)},
    "multirate": {"N": (1, MAX_MULTIRATE_N)},
}


def _check_gain_ranges(method: str, gains: Mapping[str, Any], source: str) -> None:
    """Refuse integer gains that would size a buffer or a loop beyond reason (exit 2)."""
    for key, (lo, hi) in _INTEGER_GAINS.get(method, {}).items():
        if key not in gains:
            continue
        v = gains[key]
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not (ok and int(v) == v and lo <= v <= hi):
            raise ArtifactFieldError(
                f"{source}: gains.{key} ({method} controller) must be an integer "
                f"{lo}..{hi:g}, got {v!r}"
            )


def _check_hysteresis(doc: Mapping[str, Any], source: str) -> None:
    _trial(doc, source, "hysteresis-model")


def _trial(doc: Mapping[str, Any], source: str, kind: str) -> None:
    """Build the object the artifact describes; any failure names the file (no internal error)."""
    from piezoid.errors import PiezoidError

    try:
        if kind == "hysteresis-model":
            from piezoid.hysteresis.fitting import model_from_artifact

            model_from_artifact(dict(doc))
        else:
            if doc["method"] == "fhan":
                return
            from piezoid.design.laws import controller_law

            ts = float(doc["discrete"]["ts"])
            v_range = tuple(doc.get("extra", {}).get("v_range", (0.0, 150.0)))
            law = controller_law(dict(doc), ts, (float(v_range[0]), float(v_range[1])))
            law(1.0, 0.0, 0.0, 0.0, 0.0)
    except ArtifactError:
        raise
    except PiezoidError as exc:
        raise ArtifactError(f"{source}: {exc}") from None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, ZeroDivisionError) as exc:
        what = f"missing field {exc.args[0]!r}" if isinstance(exc, KeyError) else str(exc)
        raise ArtifactError(f"{source}: malformed {kind}: {what}") from None


#: Fields that, when present, must be JSON objects (commands look keys up in them).
_OBJECT_FIELDS: dict[str, tuple[str, ...]] = {
    "plant-model": ("tf", "frf", "reduced", "diagnostics"),
    "controller": ("gains", "continuous", "discrete", "extra", "predicted", "simulation"),
    "hysteresis-model": ("params", "metrics", "fit", "units"),
    "report": ("summary", "sections"),
}


def check_artifact(doc: Mapping[str, Any], kind: str, source: str) -> None:
    """Check an artifact's meaning after its structure (see the module docstring).

    Raises
    ------
    ArtifactError
        One line naming the file and the field.
    """
    for name in ("provenance", *_OBJECT_FIELDS.get(kind, ())):
        if name in doc and not isinstance(doc[name], Mapping):
            raise ArtifactError(
                f"{source}: field {name!r} must be an object, got {type(doc[name]).__name__}"
            )
    if kind == "plant-model":
        _check_plant(doc, source)
    elif kind == "controller":
        _check_controller(doc, source)
    elif kind == "hysteresis-model":
        _check_hysteresis(doc, source)


def require_usable_fit(problems: list[str], what: str) -> None:
    """Raise :class:`~piezoid.errors.PoorFitError` naming ``what`` when a fit explains nothing.

    For callers with no ``--accept-poor-fit`` (the pipeline): a fit of garbage stops the
    run before its artifact is written.
    """
    if problems:
        from piezoid.errors import PoorFitError

        raise PoorFitError(f"{what}: {'; '.join(problems)}; nothing written")
