"""Hysteresis operator kernels: play (backlash), rate-dependent play, one-sided dead zone.

Pure numpy, many thresholds at once, no Python loop over samples in the hot path; where
numba is available (:mod:`piezoid._jit`) the default is a compiled per-sample loop that
takes the same maxima and minima.

Every play-type operator is a sequence of clamps: ``y(k) = clamp(y(k-1), lo(k), hi(k))``
with ``lo = x - r`` and ``hi = x + r`` for the classical play, and
``lo = x - c3 |x'| - r``, ``hi = x + c4 |x'| + r`` for Zhu et al. 2024's rate-dependent play.
Two kernels compute it exactly (they only take maxima and minima of the same
numbers, so they agree bit for bit with the plain loop):

* :func:`clamp_scan` — a composition of clamps is a clamp, so the input is cut into
  short blocks whose compositions are built and chained for all blocks and operators at
  once (a few vectorised steps per sample of a block); any input, noisy ones included.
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
    [clamp(a1; a2, b2), clamp(b1; a2, b2)]. The samples are cut into blocks of
    :data:`SCAN_BLOCK` samples, and every step below works on all blocks and operators
    at once: (1) the clamp each block composes to, one vectorised step per position in
    a block; (2) the compositions of all earlier blocks, by a Hillis-Steele scan in
    ceil(log2(blocks)) steps, which give each block's start state; (3) the plain
    recurrence replayed inside every block from its start state, again one step per
    position. Only maxima and minima of the given bounds are taken, so the outputs equal
    the per-sample loop's bit for bit.
    """
    n, m = lo.shape
    if n == 0:
        return np.empty((0, m))
    blk, nb, pad = _blocks(n)
    a = np.concatenate([lo, np.full((pad, m), -np.inf)]) if pad else np.asarray(lo, float)
    b = np.concatenate([hi, np.full((pad, m), np.inf)]) if pad else np.asarray(hi, float)
    # layout (position in block, operator, block): each position's slice is contiguous
    pa = np.ascontiguousarray(a.reshape(nb, blk, m).transpose(1, 2, 0))
    ph = np.ascontiguousarray(b.reshape(nb, blk, m).transpose(1, 2, 0))
    y = _scan_blocks(pa, ph, np.asarray(y0, dtype=np.float64))
    return _to_samples(y, n)


#: Samples per block of the blocked scan. Each position in a block costs one vectorised
#: step over all blocks and operators, and the blocks are chained by a log-depth scan:
#: short blocks (few steps over wide arrays) are the fast choice.
SCAN_BLOCK = 32


def _blocks(n: int) -> tuple[int, int, int]:
    """Block length, block count and padding of the blocked scan."""
    blk = max(1, min(n, SCAN_BLOCK))
    nb = -(-n // blk)
    return blk, nb, nb * blk - n


def _compose_prefix(a: np.ndarray, b: np.ndarray) -> None:
    """In place: the clamps ``[a[:, c], b[:, c]]`` become their compositions over 0..c.

    Hillis-Steele doubling over the last axis: after the step with shift d, column c
    holds the composition of columns c-2d+1..c (the earlier ones applied first).
    """
    nb = a.shape[1]
    d = 1
    while d < nb:
        lo, hi = a[:, d:], b[:, d:]
        # the earlier interval [a[:, :-d], b[:, :-d]] first, then [lo, hi]
        new_a = np.maximum(a[:, :-d], lo)
        np.minimum(new_a, hi, out=new_a)
        new_b = np.maximum(b[:, :-d], lo)
        np.minimum(new_b, hi, out=new_b)
        a[:, d:] = new_a
        b[:, d:] = new_b
        d *= 2


def _scan_blocks(lo: np.ndarray, hi: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """The blocked scan on bounds laid out as (position in block, operator, block).

    ``lo`` is overwritten by the outputs in the same layout and returned; ``hi`` is
    read only. All ufunc calls write in place (no temporaries of the bounds' size).
    """
    blk, m, nb = lo.shape
    # 1. the clamp [a, b] each block composes to, per operator and block
    a = lo[0].copy()
    b = hi[0].copy()
    for j in range(1, blk):
        lo_j, hi_j = lo[j], hi[j]
        np.maximum(a, lo_j, out=a)
        np.minimum(a, hi_j, out=a)
        np.maximum(b, lo_j, out=b)
        np.minimum(b, hi_j, out=b)
    # 2. each block starts from y0 passed through the composition of the blocks before it
    _compose_prefix(a, b)
    start = np.empty((m, nb))
    start[:, 0] = y0
    if nb > 1:
        np.maximum(y0[:, None], a[:, :-1], out=start[:, 1:])
        np.minimum(start[:, 1:], b[:, :-1], out=start[:, 1:])
    # 3. the recurrence itself inside every block, from its start state
    np.maximum(start, lo[0], out=lo[0])
    np.minimum(lo[0], hi[0], out=lo[0])
    for j in range(1, blk):
        lo_j = lo[j]
        np.maximum(lo[j - 1], lo_j, out=lo_j)
        np.minimum(lo_j, hi[j], out=lo_j)
    return lo


def _to_samples(y: np.ndarray, n: int, out: np.ndarray | None = None) -> np.ndarray:
    """The first ``n`` samples of the blocked layout (blk, m, nb) in sample order (n, m).

    Sample ``c * blk + j`` of operator i is ``y[j, i, c]``: one 2-D transpose of the
    (blk * m, nb) view, written into ``out`` when given.
    """
    blk, m, nb = y.shape
    src = y.reshape(blk * m, nb).T  # (nb, blk * m): block c, then position and operator
    if out is None:
        full = np.empty((nb, blk * m))
        np.copyto(full, src)
        return full.reshape(nb * blk, m)[:n]
    whole = n // blk
    if whole:
        np.copyto(out[: whole * blk].reshape(whole, blk * m), src[:whole])
    if whole * blk < n:
        out[whole * blk : n] = src[whole].reshape(blk, m)[: n - whole * blk]
    return out


def _scan_shifted(
    lo1: np.ndarray,
    hi1: np.ndarray,
    r: np.ndarray,
    y0: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`clamp_scan` of ``lo = lo1 - r``, ``hi = hi1 + r`` (one threshold per column).

    Builds the blocked layout straight from the 1-D bounds (the (n, m) bounds are never
    formed in sample order) and writes the result into ``out`` (shape (n, m)) when given.
    """
    n = lo1.size
    blk, nb, pad = _blocks(n)
    if pad:
        lo1 = np.concatenate([lo1, np.full(pad, -np.inf)])
        hi1 = np.concatenate([hi1, np.full(pad, np.inf)])
    lt = np.ascontiguousarray(lo1.reshape(nb, blk).T)
    ht = lt if hi1 is lo1 else np.ascontiguousarray(hi1.reshape(nb, blk).T)
    # (position, threshold, block): the long block axis innermost; one scalar
    # subtraction per threshold is faster than one broadcast over all of them
    lo = np.empty((blk, r.size, nb))
    hi = np.empty((blk, r.size, nb))
    for i, ri in enumerate(r.tolist()):
        np.subtract(lt, ri, out=lo[:, i, :])
        np.add(ht, ri, out=hi[:, i, :])
    return _to_samples(_scan_blocks(lo, hi, y0), n, out)


def count_runs(x: np.ndarray) -> int:
    """Number of monotone runs of ``x`` (reversals + 1; flat steps join the current run)."""
    return _count_runs(np.sign(np.diff(x)))


def _count_runs(d: np.ndarray) -> int:
    d = d[d != 0]
    return 1 + int(np.count_nonzero(d[1:] != d[:-1])) if d.size else 1


def _run_starts(x: np.ndarray, d: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Start index and direction (+1 rising, -1 falling) of each monotone run of x.

    ``d``: ``sign(diff(x))`` when the caller has it already.
    """
    d = np.sign(np.diff(x)) if d is None else d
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


#: :func:`play` runs the segment kernel when there is at most one monotone run of the
#: input per this many samples (each run costs a few vectorised calls, about 3 µs at 10
#: operators; the blocked scan costs the same per sample whatever the input, about
#: 0.12 µs; measured crossing near 35 samples per run).
SEGMENT_RATIO = 32
#: The same for :func:`rate_kernel`, whose runs cost about twice as much (two bounds).
RATE_SEGMENT_RATIO = 64
#: Samples per chunk of the scans: bounds the temporaries to a few x CHUNK x m floats,
#: which then stay in the processor's cache (about 1.3 MB each at 10 operators): the
#: blocked scan on 16 k-sample chunks ran about 1.3x faster than on 64 k-sample ones.
CHUNK = 1 << 14


def _chunked(lo1: np.ndarray, hi1: np.ndarray, r: np.ndarray, y0: np.ndarray, kernel) -> np.ndarray:
    """Run ``kernel(lo1, hi1, r, y0, out)`` chunk by chunk, carrying the operator states."""
    n = lo1.size
    out = np.empty((n, r.size))
    y = y0
    for s in range(0, n, CHUNK):
        e = min(s + CHUNK, n)
        kernel(lo1[s:e], hi1[s:e], r, y, out[s:e])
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


def rate_kernel(
    lo1: np.ndarray,
    hi1: np.ndarray,
    r: np.ndarray,
    y0: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Prefix clamps ``y(k) = clamp(y(k-1), lo1(k) - r, hi1(k) + r)`` from ``y(-1) = y0``.

    The kernel of :func:`rate_play` for one chunk (``lo1 = s1``, ``hi1 = s2``): monotone
    segments when the bounds have few reversals, else the blocked scan. Shapes: ``lo1``,
    ``hi1`` (n,), ``r`` and ``y0`` (m,); returns (n, m), written into ``out`` when given.
    """
    n = lo1.size
    limit = n // RATE_SEGMENT_RATIO
    # a step where the upper bound falls and the lower bound rises starts a new run
    forced = int(np.count_nonzero((np.diff(hi1) < 0) & (np.diff(lo1) > 0)))
    segs = _monotone_segments(lo1, hi1, limit) if forced < limit else None
    if segs is None:
        return _scan_shifted(lo1, hi1, r, y0, out)
    if out is None:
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


def _compiled(lo1: np.ndarray, hi1: np.ndarray, r: np.ndarray, y0: np.ndarray):
    """The clamps by the compiled loop (:func:`piezoid.kernels.play_clamp`), or None.

    None when the compiled kernels are off or absent (:mod:`piezoid._jit`); the numpy
    kernels below then run, with the same numbers (max and min only: bit for bit).
    """
    from piezoid import _jit

    if not _jit.enabled():
        return None
    out = np.empty((lo1.size, r.size))
    _jit.kernels().play_clamp(lo1, hi1, r, y0, out)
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
        Kernel; ``auto`` runs the compiled loop (:mod:`piezoid.kernels`) where numba is
        available, else segments when the input has few reversals and the scan otherwise.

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
    out = _compiled(x, x, r, state) if method == "auto" else None
    if out is not None:
        return out, out[-1].copy()
    d = None
    if method == "auto":
        # counting the runs is cheaper than locating them: a noisy input goes to the scan
        # without building the run table
        d = np.sign(np.diff(x))
        method = "segments" if _count_runs(d) * SEGMENT_RATIO < x.size else "scan"
    if method == "segments":
        starts, dirs = _run_starts(x, d)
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
    out = _compiled(s1, s2, r, state)
    if out is None:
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
