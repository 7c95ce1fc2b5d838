"""MATLAB ``.mat`` files as logs and FRFs (v4 to v7 through :func:`scipy.io.loadmat`).

A log's signals are numeric variables: a vector (MATLAB stores 1×N or N×1; both are
one signal) or an N×k matrix with k <= 16, which becomes k channels named
``name_1 .. name_k`` (a k×N matrix with k <= 16 < N is read the same way,
transposed). Variables are matched to roles as CSV columns are (``t``, ``u``/``voltage``,
``y``/``disp`` ...) or chosen by ``--input-col``/``--output-col``/``--time-col``;
without a time variable ``--fs`` gives the sample rate. v7.3 files are HDF5, which
scipy does not read: re-save them with ``save(..., '-v7')``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from piezoid.errors import DataError

__all__ = ["is_frf_mat", "mat_variables", "read_mat_frf", "read_mat_table"]

#: Widest matrix read as channels of one signal.
MAX_CHANNELS = 16

_FREQ_HZ = ("freq_hz", "f_hz", "freq", "frequency", "f")
_FREQ_RAD = ("w_rad_s", "omega", "w")
_RESPONSE = ("h", "frf", "g", "resp", "response", "tf")


def mat_variables(path: str | Path) -> dict[str, np.ndarray]:
    """The numeric variables of a ``.mat`` file (name -> array as stored).

    Raises
    ------
    DataError
        A v7.3 (HDF5) file, or a file scipy cannot read as MATLAB data.
    """
    from scipy.io import loadmat

    path = Path(path)
    source = path.name
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    with path.open("rb") as fh:
        head = fh.read(128)
    if b"MATLAB 7.3" in head or head[:8] == b"\x89HDF\r\n\x1a\n":
        raise DataError(
            f"{source}: a MATLAB v7.3 (HDF5) file, which piezoid cannot read; "
            "re-save it in MATLAB with save(FILE, VARS..., '-v7')"
        )
    try:
        raw = loadmat(str(path), squeeze_me=False, struct_as_record=True)
    except NotImplementedError:
        raise DataError(
            f"{source}: a MATLAB v7.3 (HDF5) file, which piezoid cannot read; "
            "re-save it in MATLAB with save(FILE, VARS..., '-v7')"
        ) from None
    except Exception:  # scipy raises several types for a file that is not MAT data
        raise DataError(f"{source}: not a MATLAB .mat file that scipy reads (v4 to v7)") from None
    out = {}
    for name, value in raw.items():
        if name.startswith("__"):
            continue
        arr = np.asarray(value)
        if arr.dtype.kind in "fiucb" and arr.ndim <= 2 and arr.size > 0:
            out[name] = arr
    return out


def _describe(variables: dict[str, np.ndarray]) -> str:
    if not variables:
        return "it has no numeric variables"
    parts = [f"{n} ({'x'.join(map(str, a.shape))})" for n, a in variables.items()]
    return "it has " + ", ".join(parts)


def _as_columns(arr: np.ndarray) -> np.ndarray | None:
    """A signal variable as (samples, channels), or None when it is not one."""
    if arr.ndim < 2:
        arr = arr.reshape(-1, 1)
    rows, cols = arr.shape
    if rows == 1 or cols == 1:
        return arr.reshape(-1, 1)
    if cols <= MAX_CHANNELS:
        return arr
    if rows <= MAX_CHANNELS:
        return arr.T
    return None


def read_mat_table(
    path: str | Path,
    *,
    time_col: str | None = None,
    input_col: str | tuple[str, ...] | None = None,
    output_col: str | tuple[str, ...] | None = None,
    frequency_col: str | None = None,
) -> tuple[Any, str, str, dict[str, Any]]:
    """The signals of a ``.mat`` log as a table, ready for the log checks.

    Returns
    -------
    (DataFrame, str, str, dict)
        The chosen signals as columns (an N×k variable ``y`` gives ``y_1 .. y_k``), the
        file name, its SHA-256, and the column choices translated to those names.

    Raises
    ------
    DataError
        Named variables missing (the message lists what the file has), complex
        signals, signals of different lengths, or an unreadable file.
    """
    import hashlib

    import pandas as pd

    from piezoid.data.columns import detect_columns

    path = Path(path)
    source = path.name
    variables = mat_variables(path)
    signals: dict[str, np.ndarray] = {}
    names_of: dict[str, tuple[str, ...]] = {}
    for name, arr in variables.items():
        cols = _as_columns(arr)
        if cols is None or cols.shape[0] < 2:
            continue
        if cols.shape[1] == 1:
            names_of[name] = (name,)
            signals[name] = cols[:, 0]
        else:
            names_of[name] = tuple(f"{name}_{k + 1}" for k in range(cols.shape[1]))
            for k, col in enumerate(names_of[name]):
                signals[col] = cols[:, k]

    def expand(choice: Any, opt: str) -> Any:
        if choice is None:
            return None
        items = (choice,) if isinstance(choice, str) else tuple(choice)
        out: list[str] = []
        for item in items:
            if item in names_of:
                out.extend(names_of[item])
            elif item in signals:
                out.append(item)
            else:
                raise DataError(
                    f"{source}: no variable {item!r} (from {opt}); {_describe(variables)}"
                )
        return out[0] if len(out) == 1 else tuple(out)

    select = {
        "time_col": expand(time_col, "--time-col"),
        "input_col": expand(input_col, "--input-col"),
        "output_col": expand(output_col, "--output-col"),
        "frequency_col": expand(frequency_col, "--frequency-col"),
    }
    try:
        chosen = detect_columns(list(signals), source=source, **select)
    except DataError as exc:
        raise DataError(f"{exc}; {_describe(variables)}") from None
    used = [
        c for v in chosen.values() if v is not None for c in ((v,) if isinstance(v, str) else v)
    ]
    for c in used:
        if signals[c].dtype.kind == "c":
            if np.any(signals[c].imag != 0):
                raise DataError(f"{source}: variable {c!r} is complex; a log needs real signals")
            signals[c] = signals[c].real
    lengths = {c: signals[c].size for c in used}
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{c} ({n} samples)" for c, n in lengths.items())
        raise DataError(f"{source}: signals of different lengths: {listed}")
    frame = pd.DataFrame({c: np.asarray(signals[c], dtype=np.float64) for c in used})
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    final = {
        "time_col": chosen["time"],
        "input_col": chosen["input"],
        "output_col": chosen["output"],
        "frequency_col": chosen["frequency"],
    }
    return frame, source, sha, final


def _pick(variables: dict[str, np.ndarray], names: tuple[str, ...]) -> str | None:
    low = {k.lower(): k for k in variables}
    return next((low[n] for n in names if n in low), None)


def is_frf_mat(path: str | Path) -> bool:
    """Whether a ``.mat`` file holds an FRF (a frequency vector and a response)."""
    from scipy.io import whosmat

    try:
        names = {n.lower() for n, _, _ in whosmat(str(path))}
    except Exception:  # not readable as MAT: not an FRF either
        return False
    has_f = bool(names & set(_FREQ_HZ + _FREQ_RAD))
    return has_f and (bool(names & set(_RESPONSE)) or {"re", "im"} <= names)


def read_mat_frf(path: str | Path) -> tuple[np.ndarray, np.ndarray, str]:
    """Frequency [Hz] and complex response of an FRF ``.mat`` file, and the file name.

    The frequency is ``freq_hz``/``f``/``freq`` [Hz] or ``w_rad_s``/``omega``/``w``
    [rad/s]; the response a complex ``h``/``frf``/``G`` or real ``re`` and ``im``.

    Raises
    ------
    DataError
        Missing variables (the message lists what the file has) or lengths that differ.
    """
    path = Path(path)
    source = path.name
    variables = mat_variables(path)
    fname = _pick(variables, _FREQ_HZ)
    scale = 1.0
    if fname is None:
        fname = _pick(variables, _FREQ_RAD)
        scale = 1.0 / (2 * np.pi)
    if fname is None:
        raise DataError(
            f"{source}: an FRF .mat needs a frequency vector (freq_hz or w_rad_s); "
            f"{_describe(variables)}"
        )
    f = np.asarray(variables[fname], dtype=np.float64).ravel() * scale
    hname = _pick(variables, _RESPONSE)
    if hname is not None:
        h = np.asarray(variables[hname]).ravel().astype(np.complex128)
    else:
        re, im = _pick(variables, ("re",)), _pick(variables, ("im",))
        if re is None or im is None:
            raise DataError(
                f"{source}: an FRF .mat needs a complex response h (or re and im); "
                f"{_describe(variables)}"
            )
        h = np.asarray(variables[re], float).ravel() + 1j * np.asarray(variables[im], float).ravel()
    if f.size != h.size:
        raise DataError(f"{source}: {fname} has {f.size} points but the response has {h.size}")
    return f, h, source
