"""Hysteresis operator kernels: play (backlash), rate-dependent play, one-sided dead zone.

Pure numpy, many thresholds at once, no Python loop over samples in the hot path.

Every play-type operator is a sequence of clamps: ``y(k) = clamp(y(k-1), lo(k), hi(k))``
with ``lo = x - r`` and ``hi = x + r`` for the classical play, and
``lo = x - c3 |x'| - r``, ``hi = x + c4 |x'| + r`` for Zhu et al. 2024's rate-dependent play.
Two kernels compute it exactly (they only take maxima and minima of the same
numbers, so they agree bit for bit with the plain loop):

* :func:`clamp_scan` — a composition of clamps is a clamp, so the prefix compositions
  come from a Hillis-Steele scan in ceil(log2 n) vectorised passes; any input.
* :func:`_play_segments` — while ``hi`` does not decrease the upper bound never binds
  again and ``y(k) = max(c, cummax(lo))``; symmetrically while ``lo`` does not
  increase. One vectorised step per monotone run of the input: fast for smooth
  inputs with few reversals.

:func:`play` picks the faster one from the number of input reversals.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "clamp_scan",
    "count_runs",
    "dead_zone",
    "loop_clamp",
    "play",
    "rate_kernel",
    "rate_play",
]


def _as_state(y0: np.ndarray | float | None, m: int) -> np.ndarray:
    if y0 is None:
        return np.zeros(m)
    s = np.broadcast_to(np.asarray(y0, dtype=np.float64), (m,))
    return np.array(s, dtype=np.float64)


def loop_clamp(lo: np.ndarray, hi: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """Reference implementation: the per-sample loop ``y = min(max(y, lo[k]), hi[k])``.

    Slow; kept for tests and benchmarks. ``lo``, ``hi`` have shape (n, m).
    """
    y = np.array(y0, dtype=np.float64)
    out = np.empty_like(lo)
    for k in range(lo.shape[0]):
        y = np.minimum(np.maximum(y, lo[k]), hi[k])
        out[k] = y
    return out


def clamp_scan(lo: np.ndarray, hi: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """All prefix clamps ``y(k) = clamp(y(k-1), lo(k), hi(k))``, ``y(-1) = y0``, blockwise.

    Parameters
    ----------
    lo, hi : ndarray, shape (n, m)
        Lower and upper bounds per sample and operator, ``lo <= hi``.
    y0 : ndarray, shape (m,)
        Initial states.

    Returns
    -------
    ndarray, shape (n, m)
        The operator outputs.

    Notes
    -----
    Applying clamp [a1, b1] and then [a2, b2] is the clamp onto
    [clamp(a1; a2, b2), clamp(b1; a2, b2)]. The samples are cut into about sqrt(n)
    blocks of about sqrt(n) samples: the prefix compositions inside every block are
    built together (one vectorised step per position in a block), the block end
    states are chained (one small step per block), and every output is the clamp of
    its block's start state onto its prefix interval. About 2 sqrt(n) vectorised steps
    in all, with only maxima and minima of the given bounds.
    """
    n, m = lo.shape
    if n == 0:
        return np.empty((0, m))
    blk, nb, pad = _blocks(n)
    a = np.concatenate([lo, np.full((pad, m), -np.inf)]) if pad else np.asarray(lo, float)
    b = np.concatenate([hi, np.full((pad, m), np.inf)]) if pad else np.asarray(hi, float)
    # layout (position in block, block, operator): each position's slice is contiguous
    pa = np.ascontiguousarray(a.reshape(nb, blk, m).transpose(1, 0, 2))
    ph = np.ascontiguousarray(b.reshape(nb, blk, m).transpose(1, 0, 2))
    return _scan_blocks(pa, ph, np.asarray(y0, dtype=np.float64), n)


def _blocks(n: int) -> tuple[int, int, int]:
    """Block length, block count and padding of the blocked scan (about sqrt(n) each)."""
    blk = max(1, int(np.sqrt(n)))
    nb = -(-n // blk)
    return blk, nb, nb * blk - n


def _scan_blocks(pa: np.ndarray, ph: np.ndarray, y0: np.ndarray, n: int) -> np.ndarray:
    """The blocked scan on bounds laid out as (position in block, block, operator).

    ``pa`` is overwritten by the prefix lower bounds; ``ph`` (the upper bounds) is read
    only. Four in-place ufunc calls per position, no temporaries.
    """
    blk, nb, m = pa.shape
    pb = np.empty_like(ph)
    pb[0] = ph[0]
    for j in range(1, blk):
        lo_j, hi_j, b_j = pa[j], ph[j], pb[j]
        # compose: earlier prefix (pa[j-1], pb[j-1]) first, then clamp j
        np.maximum(pb[j - 1], lo_j, out=b_j)
        np.minimum(b_j, hi_j, out=b_j)
        np.maximum(pa[j - 1], lo_j, out=lo_j)
        np.minimum(lo_j, hi_j, out=lo_j)
    starts = np.empty((nb, m))
    y = y0
    last_a, last_b = pa[-1], pb[-1]
    for c in range(nb):
        starts[c] = y
        y = np.minimum(np.maximum(y, last_a[c]), last_b[c])
    out = np.empty((nb, blk, m))
    np.maximum(starts[:, None, :], pa.transpose(1, 0, 2), out=out)
    np.minimum(out, pb.transpose(1, 0, 2), out=out)
    return out.reshape(nb * blk, m)[:n]


def _scan_shifted(lo1: np.ndarray, hi1: np.ndarray, r: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """:func:`clamp_scan` of ``lo = lo1 - r``, ``hi = hi1 + r`` (one threshold per column).

    Builds the blocked layout straight from the 1-D bounds, so the (n, m) bounds are
    never formed in sample order (two passes over n x m fewer than :func:`clamp_scan`).
    """
    n = lo1.size
    blk, nb, pad = _blocks(n)
    if pad:
        lo1 = np.concatenate([lo1, np.full(pad, -np.inf)])
        hi1 = np.concatenate([hi1, np.full(pad, np.inf)])
    lt = np.ascontiguousarray(lo1.reshape(nb, blk).T)
    ht = np.ascontiguousarray(hi1.reshape(nb, blk).T)
    return _scan_blocks(lt[:, :, None] - r, ht[:, :, None] + r, y0, n)


def count_runs(x: np.ndarray) -> int:
    """Number of monotone runs of ``x`` (reversals + 1; flat steps join the current run)."""
    d = np.sign(np.diff(x))
    d = d[d != 0]
    return 1 + int(np.count_nonzero(d[1:] != d[:-1])) if d.size else 1


def _run_starts(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start index and direction (+1 rising, -1 falling) of each monotone run of x."""
    d = np.sign(np.diff(x))
    # a flat step continues the current direction; a leading flat part is "rising"
    nz = np.flatnonzero(d)
    if nz.size == 0:
        return np.array([0]), np.array([1.0])
    idx = np.maximum.accumulate(np.where(d != 0, np.arange(d.size), -1))
    dirs = np.where(idx >= 0, d[np.maximum(idx, 0)], d[nz[0]])
    # sample k (k >= 1) moves in direction dirs[k-1]; sample 0 joins the first run
    step_dir = np.concatenate([[dirs[0]], dirs])
    change = np.flatnonzero(step_dir[1:] != step_dir[:-1]) + 1
    starts = np.concatenate([[0], change])
    return starts, step_dir[starts]


def _play_segments(
    x: np.ndarray, r: np.ndarray, y0: np.ndarray, starts: np.ndarray, dirs: np.ndarray
) -> np.ndarray:
    n = x.size
    out = np.empty((n, r.size))
    y = y0.copy()
    ends = np.concatenate([starts[1:], [n]])
    for s, e, up in zip(starts.tolist(), ends.tolist(), (dirs > 0).tolist(), strict=True):
        seg = x[s:e, None]
        if up:
            c = np.minimum(y, x[s] + r)
            block = np.maximum(c, seg - r)
        else:
            c = np.maximum(y, x[s] - r)
            block = np.minimum(c, seg + r)
        out[s:e] = block
        y = block[-1]
    return out


#: Samples per chunk of the scans: bounds the temporaries to a few x CHUNK x m floats.
CHUNK = 1 << 16


def _chunked(lo1: np.ndarray, hi1: np.ndarray, r: np.ndarray, y0: np.ndarray, kernel) -> np.ndarray:
    """Run ``kernel(lo1, hi1, r, y0)`` chunk by chunk, carrying the operator states."""
    n = lo1.size
    if n <= CHUNK:
        return kernel(lo1, hi1, r, y0)
    out = np.empty((n, r.size))
    y = y0
    for s in range(0, n, CHUNK):
        e = min(s + CHUNK, n)
        out[s:e] = kernel(lo1[s:e], hi1[s:e], r, y)
        y = out[e - 1]
    return out


def _monotone_segments(
    lo1: np.ndarray, hi1: np.ndarray, limit: int
) -> list[tuple[int, int, bool]] | None:
    """Greedy split into runs where ``hi1`` never falls (up) or ``lo1`` never rises (down).

    In an up run the upper bounds cannot bind after the first sample (every earlier
    lower bound lies below the current upper one), so the run is a running maximum;
    symmetrically for a down run. Returns ``(start, end, up)`` triples, or None when
    more than ``limit`` runs would be needed.
    """
    n = lo1.size
    up_bad = np.flatnonzero(np.diff(hi1) < 0) + 1
    dn_bad = np.flatnonzero(np.diff(lo1) > 0) + 1
    segs: list[tuple[int, int, bool]] = []
    s = 0
    while s < n:
        i = int(np.searchsorted(up_bad, s, side="right"))
        j = int(np.searchsorted(dn_bad, s, side="right"))
        e_up = int(up_bad[i]) if i < up_bad.size else n
        e_dn = int(dn_bad[j]) if j < dn_bad.size else n
        up = e_up >= e_dn
        e = e_up if up else e_dn
        segs.append((s, e, up))
        if len(segs) > limit:
            return None
        s = e
    return segs


def rate_kernel(lo1: np.ndarray, hi1: np.ndarray, r: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """Prefix clamps ``y(k) = clamp(y(k-1), lo1(k) - r, hi1(k) + r)`` from ``y(-1) = y0``.

    The kernel of :func:`rate_play` for one chunk (``lo1 = s1``, ``hi1 = s2``): monotone
    segments when the bounds have few reversals, else the blocked scan. Shapes: ``lo1``,
    ``hi1`` (n,), ``r`` and ``y0`` (m,); returns (n, m).
    """
    n = lo1.size
    limit = n // 16
    # a step where the upper bound falls and the lower bound rises starts a new run
    forced = int(np.count_nonzero((np.diff(hi1) < 0) & (np.diff(lo1) > 0)))
    segs = _monotone_segments(lo1, hi1, limit) if forced < limit else None
    if segs is None:
        return _scan_shifted(lo1, hi1, r, y0)
    out = np.empty((n, r.size))
    y = y0
    for s, e, up in segs:
        if up:
            c = np.minimum(y, hi1[s] + r)
            block = np.maximum(c, np.maximum.accumulate(lo1[s:e])[:, None] - r)
        else:
            c = np.maximum(y, lo1[s] - r)
            block = np.minimum(c, np.minimum.accumulate(hi1[s:e])[:, None] + r)
        out[s:e] = block
        y = block[-1]
    return out


def play(
    x: np.ndarray,
    thresholds: np.ndarray,
    y0: np.ndarray | float | None = None,
    *,
    method: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """Play (backlash) operators ``F_r[x](k) = max(x(k) - r, min(x(k) + r, F_r[x](k-1)))``.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Input (unit of the signal, e.g. V).
    thresholds : ndarray, shape (m,)
        Thresholds r >= 0 (unit of x).
    y0 : ndarray, shape (m,), or float, optional
        Initial states ``F_r[x](-1)`` (default 0).
    method : {"auto", "segments", "scan"}
        Kernel; ``auto`` uses segments when the input has few reversals.

    Returns
    -------
    outputs : ndarray, shape (n, m)
    final_state : ndarray, shape (m,)
        The state after the last sample, to continue with the next chunk of a long log.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    r = np.asarray(thresholds, dtype=np.float64).ravel()
    if (r < 0).any():
        raise ValueError("play thresholds must be >= 0")
    state = _as_state(y0, r.size)
    if x.size == 0:
        return np.empty((0, r.size)), state
    starts = dirs = None
    if method in ("auto", "segments"):
        starts, dirs = _run_starts(x)
        if method == "auto":
            method = "segments" if starts.size * 16 < x.size else "scan"
    if method == "segments":
        out = _play_segments(x, r, state, starts, dirs)
    elif method == "scan":
        out = _chunked(x, x, r, state, _scan_shifted)
    else:
        raise ValueError(f"method must be auto, segments or scan, got {method!r}")
    return out, out[-1].copy()


def rate_play(
    x: np.ndarray,
    thresholds: np.ndarray,
    c3: float,
    c4: float,
    dt: float,
    y0: np.ndarray | float | None = None,
    x_prev: float | None = None,
    max_rate: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Zhu et al. 2024's rate-dependent play: ``max(s1 - r, min(s2 + r, F(k-1)))``.

    ``s1 = x - c3 |x'|`` and ``s2 = x + c4 |x'|`` with ``x'(k) = (x(k) - x(k-1)) / dt``
    (``x'(0)`` uses ``x_prev``, or is 0 when not given).

    Parameters
    ----------
    x : ndarray, shape (n,)
    thresholds : ndarray, shape (m,)
    c3, c4 : float
        Rate coefficients >= 0 [s] (unit of x per unit of x').
    dt : float
        Sample period [s].
    y0 : ndarray, shape (m,), or float, optional
        Initial states (default 0).
    x_prev : float, optional
        The input sample before ``x[0]`` (for chunked processing).
    max_rate : float, optional
        Clamp |x'| to this (unit of x per s) in the rate terms.

    Returns
    -------
    outputs : ndarray, shape (n, m)
    final_state : ndarray, shape (m,)
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    r = np.asarray(thresholds, dtype=np.float64).ravel()
    if c3 < 0 or c4 < 0:
        raise ValueError(f"c3 and c4 must be >= 0, got {c3}, {c4}")
    state = _as_state(y0, r.size)
    if x.size == 0:
        return np.empty((0, r.size)), state
    rate = np.abs(np.diff(x, prepend=x[0] if x_prev is None else x_prev)) / dt
    if max_rate is not None:
        rate = np.minimum(rate, max_rate)
    s1 = x - c3 * rate
    s2 = x + c4 * rate
    out = _chunked(s1, s2, r, state, rate_kernel)
    return out, out[-1].copy()


def dead_zone(z: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """One-sided dead zones ``S_d[z] = max(z - d, 0)`` for d > 0 and ``S_0[z] = z``.

    Memoryless (no state). ``z`` has shape (n,), ``thresholds`` (m,) with d >= 0;
    returns shape (n, m).
    """
    z = np.asarray(z, dtype=np.float64).ravel()
    d = np.asarray(thresholds, dtype=np.float64).ravel()
    if (d < 0).any():
        raise ValueError("dead-zone thresholds must be >= 0")
    out = np.maximum(z[:, None] - d, 0.0)
    zero = d == 0
    if zero.any():
        out[:, zero] = z[:, None]
    return out
