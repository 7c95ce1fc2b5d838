"""Frequency responses as CSV: ``freq_hz, re, im, mag_db, phase_deg[, coherence]``.

Reading also accepts ``w_rad_s`` (or ``omega``) instead of ``freq_hz`` and files with
only ``re`` and ``im`` (the ``frf-cases`` layout); ``coherence`` is optional. A MATLAB
``.mat`` file with a frequency vector and a complex (or re/im) response is read too
(:func:`piezoid.data.matio.read_mat_frf`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from piezoid.data import numeric_column, read_table, write_log
from piezoid.data.csvio import _sniff as sniff_delimiter
from piezoid.errors import DataError
from piezoid.plant.frf import FRF

__all__ = ["frf_summary", "is_frf_csv", "is_frf_file", "read_frf", "write_frf"]


def is_frf_csv(path: str | Path) -> bool:
    """Whether a CSV's header names an FRF (re and im, and a frequency column)."""
    from piezoid.inputs import input_head

    try:
        head = input_head(path).decode("utf-8-sig", errors="replace")
        for line in head.splitlines():
            if line.strip() and not line.lstrip().startswith("#"):
                sep, _ = sniff_delimiter(line)  # the delimiter the log reader would split on
                names = {c.strip().strip('"').lower() for c in line.split(sep)}
                return {"re", "im"} <= names and bool(names & {"freq_hz", "w_rad_s", "omega"})
    except (OSError, UnicodeDecodeError):  # the log reader names the problem
        return False
    return False


def is_frf_file(path: str | Path) -> bool:
    """Whether a CSV or ``.mat`` file holds an FRF rather than a log."""
    if Path(path).suffix.lower() == ".mat":
        from piezoid.data.matio import is_frf_mat

        return is_frf_mat(path)
    return is_frf_csv(path)


def _checked(f: np.ndarray, h: np.ndarray, coh: np.ndarray | None, source: str) -> FRF:
    if f.size == 0:
        raise DataError(f"{source}: no frequency points")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(h))):
        raise DataError(f"{source}: the FRF holds NaN or infinite values")
    if (f <= 0).any():
        k = int(np.flatnonzero(f <= 0)[0])
        raise DataError(f"{source}: row {k + 1}: frequency must be positive, got {f[k]:g}")
    order = np.argsort(f)
    if np.any(np.diff(f[order]) == 0):
        raise DataError(f"{source}: a frequency appears twice")
    return FRF(f[order], h[order], None if coh is None else coh[order], "file")


def frf_summary(frf: FRF) -> dict[str, float | int]:
    """Points, band [Hz] and the magnitude peak (value and frequency [Hz]) of an FRF."""
    mag = np.abs(frf.h)
    k = int(np.argmax(mag))
    return {
        "points": int(frf.freq_hz.size),
        "f_min_hz": float(frf.freq_hz[0]),
        "f_max_hz": float(frf.freq_hz[-1]),
        "peak_magnitude": float(mag[k]),
        "peak_magnitude_db": float(20 * np.log10(mag[k])) if mag[k] > 0 else float("-inf"),
        "peak_freq_hz": float(frf.freq_hz[k]),
    }


def read_frf(path: str | Path) -> FRF:
    """Read an FRF CSV or ``.mat`` (see the module docstring); frequencies positive, distinct."""
    if Path(path).suffix.lower() == ".mat":
        from piezoid.data.matio import read_mat_frf

        f, h, source = read_mat_frf(path)
        return _checked(f, h, None, source)
    frame, source, _ = read_table(path)
    cols = {c.lower(): c for c in frame.columns}
    if "re" not in cols or "im" not in cols:
        raise DataError(f"{source}: an FRF file needs columns re and im")
    if "freq_hz" in cols:
        f = numeric_column(frame[cols["freq_hz"]].to_numpy(), cols["freq_hz"], source)
    elif "w_rad_s" in cols or "omega" in cols:
        c = cols.get("w_rad_s", cols.get("omega"))
        f = numeric_column(frame[c].to_numpy(), c, source) / (2 * np.pi)
    else:
        raise DataError(f"{source}: an FRF file needs a freq_hz (or w_rad_s) column")
    re = numeric_column(frame[cols["re"]].to_numpy(), cols["re"], source)
    im = numeric_column(frame[cols["im"]].to_numpy(), cols["im"], source)
    coh = None
    if "coherence" in cols:
        coh = numeric_column(frame[cols["coherence"]].to_numpy(), cols["coherence"], source)
    return _checked(f, re + 1j * im, coh, source)


def write_frf(path: str | Path, frf: FRF, comments: list[str] | None = None) -> None:
    """Write an FRF CSV atomically."""
    cols = {
        "freq_hz": frf.freq_hz,
        "re": frf.h.real,
        "im": frf.h.imag,
        "mag_db": frf.mag_db,
        "phase_deg": frf.phase_deg,
    }
    if frf.coherence is not None:  # only estimators that measure it (H1) write the column
        cols["coherence"] = frf.coherence
    fmt = dict.fromkeys(cols, "%.12g")
    write_log(path, cols, fmt, comments=[*(comments or []), *frf.notes])
