"""Compiled closed loops: plant, control law and hysteresis model stepped by numba.

Import through :func:`piezoid._jit.kernels` (it sets the cache directory first). Each
component is one flat float64 array that holds its sizes, parameters and state, written
by the Python object it mirrors (``pack()`` of the law, stepper or stage) and updated in
place here; its first element is the kind code. The arithmetic follows the Python
reference step for step (same operations in the same order), so the two agree to
rounding: the plain-Python laws in :mod:`piezoid.design.laws`, :mod:`piezoid.design.pid`,
the steppers of :mod:`piezoid.hysteresis.stepper` and :class:`piezoid.stage.StageStepper`.

Layouts (offsets from the component's start; ``[n]`` a block of n values):

- filter ``a y = b e``: nb, na1, b[nb], a1[na1], e[nb], y[na1]
- law wrapper (a separate array): has_step, step, has_u_prev, u_prev, v_min, v_max, bias,
  has_target, target (slew-limited rails and the bumpless start, :mod:`piezoid.design.bumpless`)
- law PV (1): kind, lo, hi, then the filters Cd and Ct
- law PID (2): kind, kp, ki, kd, kb, tau, ts, lo, hi, i, d, e_prev, has_e_prev, kf, ka,
  has_sensor, has_rc, off_sensor, off_matched, off_rc (then the blocks)
- repetitive block: n, kR, alpha, p, m, size, k, q_ahead, taps[2p+1 or 0], x[size], q[n]
- observer: n1, K, has_xbar, A[n1²], B[n1], C[n1], L[n1], x_rest[n1], xbar[n1], xhat[n1]
- law SMC (3): kind, lam, eta, tau, phi, ki, T, K, ts, lo, hi, ie, ui, psi, a, use_ff,
  has_obs, observer
- law SMC2 (4): kind, lam, eta, tau, phi, a1, a0, delta, ts, lo, hi, a, alpha, y_prev,
  has_prev, xd, ie, psi, use_ff, has_obs, observer
- law backstepping (5): kind, k1, k2, beta, ki, a1, a0, delta, ts, lo, hi, alpha, x_prev,
  has_prev, xd, z, use_ff, has_obs, observer
- plant linear (0): kind, n, delay d, has_delay, A[n²], B0[n], B1[n], C[n], x[n], fifo[d+2]
- plant stage (1): kind, n, m, substeps, d, alpha, beta, gamma, q, kappa, rho, v0, v_min,
  v_max, dt, A[n²], B[n], C[n], gains[m], lags[m], x[n], u, h, z[m]
- plant walking stage (2): kind, n, v_min, v_max, reverse_gain, A[n²], B[n], C[n], x[n]
- creep: nc, started, prev, a[nc], c[nc], z[nc]
- hysteresis PI (1): kind, n, in_off, out_off, has_creep, r[n], w[n], state[n], creep
- hysteresis MPI (2): kind, m, out_min, ws0, wsum, d[m], knots[m], then a PI block
- hysteresis RDPI (3): kind, n, c0, c1, c2, c3, c4, dt, has_max, max_rate, has_prev, prev,
  has_creep, r[n], d[n], state[n], creep
- hysteresis TDNN (4): kind, D, H, nmem, xlo, xhi, ylo, yhi, b2, started, w1[H (D+1+nmem)],
  b1[H], w2[H], thr[nmem], buf[D+1], mem[nmem]
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ---------------------------------------------------------------- building blocks


@njit(cache=True, inline="always")
def _clip(v, lo, hi):
    return min(max(v, lo), hi)


@njit(cache=True, inline="always")
def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


@njit(cache=True)
def filter_step(v, o, e_in):
    nb = int(v[o])
    na1 = int(v[o + 1])
    pb = o + 2
    pa = pb + nb
    pe = pa + na1
    py = pe + nb
    for i in range(nb - 1, 0, -1):
        v[pe + i] = v[pe + i - 1]
    v[pe] = e_in
    s = 0.0
    for i in range(nb):
        s += v[pb + i] * v[pe + i]
    t = 0.0
    for i in range(na1):
        t += v[pa + i] * v[py + i]
    out = s - t
    for i in range(na1 - 1, 0, -1):
        v[py + i] = v[py + i - 1]
    if na1 > 0:
        v[py] = out
    return out


@njit(cache=True)
def filter_size(v, o):
    return 2 + 2 * int(v[o]) + 2 * int(v[o + 1])


@njit(cache=True)
def _rc_ahead(v, o, k):
    n = int(v[o])
    alpha = v[o + 2]
    p = int(v[o + 3])
    m = int(v[o + 4])
    size = int(v[o + 5])
    nt = 2 * p + 1 if p > 0 else 0
    pt = o + 8
    px = pt + nt
    pq = px + size
    j = k + m
    base = j - n
    if nt > 0:
        val = 0.0
        for i in range(nt):
            idx = base - p + i
            if idx >= 0:
                val += v[pt + i] * v[px + idx % size]
        v[o + 7] = val
    else:
        old = v[px + base % size] if base >= 0 else 0.0
        v[o + 7] = alpha * v[o + 7] + (1 - alpha) * old
    v[pq + j % n] = v[o + 7]


@njit(cache=True)
def rc_step(v, o, e):
    n = int(v[o])
    p = int(v[o + 3])
    m = int(v[o + 4])
    size = int(v[o + 5])
    k = int(v[o + 6])
    nt = 2 * p + 1 if p > 0 else 0
    px = o + 8 + nt
    pq = px + size
    if m == 0:
        _rc_ahead(v, o, k)
    v[px + k % size] = v[pq + k % n] + e
    if m > 0:
        _rc_ahead(v, o, k)
    v[o + 6] = k + 1
    return v[o + 1] * v[o + 7]


@njit(cache=True)
def obs_correct(v, o, y):
    n1 = int(v[o])
    pa = o + 3
    pb = pa + n1 * n1
    pc = pb + n1
    pl = pc + n1
    pr = pl + n1
    pxb = pr + n1
    pxh = pxb + n1
    if v[o + 2] == 0.0:
        for i in range(n1):
            v[pxb + i] = v[pr + i] * y
        v[o + 2] = 1.0
    cx = 0.0
    for i in range(n1):
        cx += v[pc + i] * v[pxb + i]
    inn = y - cx
    for i in range(n1):
        v[pxh + i] = v[pxb + i] + v[pl + i] * inn
    return v[pxh + n1 - 1]


@njit(cache=True)
def obs_start(v, o, y, p0):
    """At rest at y under the model input p0: the disturbance estimate ``y / K - p0``."""
    n1 = int(v[o])
    pr = o + 3 + n1 * n1 + 3 * n1
    pxb = pr + n1
    for i in range(n1):
        v[pxb + i] = v[pr + i] * y
    v[pxb + n1 - 1] = y / v[o + 1] - p0
    v[o + 2] = 1.0


@njit(cache=True)
def obs_shift(v, o, off):
    """``xhat[-1] -= off`` (a bumpless start moves the disturbance estimate)."""
    n1 = int(v[o])
    pxh = o + 3 + n1 * n1 + 5 * n1
    v[pxh + n1 - 1] -= off


@njit(cache=True)
def _biased(w, v):
    """The bumpless start's bias: at the first sample it makes v the present drive."""
    if w[7] != 0.0:
        w[6] = w[8] - v
        w[7] = 0.0
    return v + w[6]


@njit(cache=True)
def _bumpless(v, w, o_obs, has_obs, u):
    """The model-based laws' start: with an observer the difference goes into its estimate."""
    if w[7] != 0.0 and has_obs:
        off = w[8] - u
        obs_shift(v, o_obs, off)
        w[7] = 0.0
        return u + off
    return _biased(w, u)


@njit(cache=True)
def _start_observer(v, w, o_obs, has_obs, r, y, u_ff, use_ff):
    if w[7] == 0.0 or not has_obs:
        return
    u0 = w[8]
    obs_start(v, o_obs, y, u0 - u_ff + r / v[o_obs + 1] if use_ff else u0)


@njit(cache=True)
def obs_predict(v, o, p):
    n1 = int(v[o])
    pa = o + 3
    pb = pa + n1 * n1
    pxb = pb + 4 * n1
    pxh = pxb + n1
    for i in range(n1):
        s = 0.0
        for j in range(n1):
            s += v[pa + i * n1 + j] * v[pxh + j]
        v[pxb + i] = s + v[pb + i] * p


# ---------------------------------------------------------------- control laws


@njit(cache=True)
def _pid_core(v, w, r, y, u_ff):
    kp, ki, kd, kb, tau, ts, lo, hi = v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]
    e = r - y
    de = 0.0 if v[12] == 0.0 else e - v[11]
    v[11] = e
    v[12] = 1.0
    v[10] = (tau * v[10] + kd * de) / (tau + ts)
    vv = _biased(w, u_ff + kp * e + v[9] + v[10])
    u = _clip(vv, lo, hi)
    v[9] += ts * (ki * e + kb * (u - vv))
    return u


@njit(cache=True)
def _law_pid(v, w, r, rdot, rddot, y, u_ff):
    if v[15] != 0.0:
        y = filter_step(v, int(v[17]), y)
        r = filter_step(v, int(v[18]), r)
    extra = rc_step(v, int(v[19]), r - y) if v[16] != 0.0 else 0.0
    return _pid_core(v, w, r + extra, y, u_ff + v[13] * rdot + v[14] * rddot)


@njit(cache=True)
def _law_pv(v, w, r, y, u_ff):
    o_cd = 3
    o_ct = o_cd + filter_size(v, o_cd)
    ct = filter_step(v, o_ct, r - y)
    return _clip(_biased(w, u_ff + ct + filter_step(v, o_cd, y)), v[1], v[2])


@njit(cache=True)
def _law_smc(v, w, r, rdot, y, u_ff):
    lam, eta, phi, ki, tt, kk, ts, lo, hi, a = (
        v[1],
        v[2],
        v[4],
        v[5],
        v[6],
        v[7],
        v[8],
        v[9],
        v[10],
        v[14],
    )
    use_ff = v[15] != 0.0
    has_obs = v[16] != 0.0
    e = r - y
    ie_prev = v[11]
    s = e + lam * (ie_prev + ts * e)
    if abs(s) <= max(phi, abs(e + lam * ie_prev)):
        v[11] = ie_prev + ts * e
    else:
        s = e + lam * ie_prev
    sw = _sign(s) if s * s >= phi * phi else s / phi
    v[13] = a * v[13] + (1 - a) * eta * sw
    ui_prev = v[12]
    v[12] = ui_prev + ts * ki * e
    u_fb = tt * (rdot + lam * e + v[13]) / kk + v[12]
    _start_observer(v, w, 17, has_obs, r, y, u_ff, use_ff)
    dh = obs_correct(v, 17, y) if has_obs else 0.0
    u = _bumpless(v, w, 17, has_obs, (u_ff if use_ff else r / kk) - dh + u_fb)
    sat = _clip(u, lo, hi)
    if sat != u:
        v[11] = ie_prev
        v[12] = ui_prev
    if has_obs:
        obs_predict(v, 17, sat - u_ff + r / v[18] if use_ff else sat)
    return sat


@njit(cache=True)
def _law_smc2(v, w, r, rdot, rddot, y, u_ff):
    lam, eta, phi = v[1], v[2], v[4]
    a1, a0, delta, ts, lo, hi, a, alpha = v[5], v[6], v[7], v[8], v[9], v[10], v[11], v[12]
    use_ff = v[18] != 0.0
    has_obs = v[19] != 0.0
    raw = 0.0 if v[14] == 0.0 else (y - v[13]) / ts
    v[13] = y
    v[14] = 1.0
    v[15] = alpha * v[15] + (1 - alpha) * raw
    xd = v[15]
    e = r - y
    edot = rdot - xd
    lam2 = lam * lam
    ie_prev = v[16]
    s = edot + 2 * lam * e + lam2 * (ie_prev + ts * e)
    if abs(s) <= max(phi, abs(edot + 2 * lam * e + lam2 * ie_prev)):
        v[16] = ie_prev + ts * e
    else:
        s = edot + 2 * lam * e + lam2 * ie_prev
    sw = _sign(s) if s * s >= phi * phi else s / phi
    v[17] = a * v[17] + (1 - a) * eta * sw
    ww = (rddot + a1 * xd + a0 * y + 2 * lam * edot + lam2 * e + v[17]) / delta
    u = ww - r * a0 / delta + u_ff if use_ff else ww
    _start_observer(v, w, 20, has_obs, r, y, u_ff, use_ff)
    if has_obs:
        u -= obs_correct(v, 20, y)
    u = _bumpless(v, w, 20, has_obs, u)
    sat = _clip(u, lo, hi)
    if sat != u:
        v[16] = ie_prev
    if has_obs:
        obs_predict(v, 20, sat - u_ff + r / v[21] if use_ff else sat)
    return sat


@njit(cache=True)
def _law_bs(v, w, xr, xr_dot, xr_ddot, x, u_ff):
    k1, k2, beta, ki = v[1], v[2], v[3], v[4]
    a1, a0, delta, ts, lo, hi, alpha = v[5], v[6], v[7], v[8], v[9], v[10], v[11]
    use_ff = v[16] != 0.0
    has_obs = v[17] != 0.0
    raw = 0.0 if v[13] == 0.0 else (x - v[12]) / ts
    v[12] = x
    v[13] = 1.0
    v[14] = alpha * v[14] + (1 - alpha) * raw
    xd = v[14]
    e1 = x - xr
    v[15] += ts * e1
    vv = xr_dot - k1 * e1 - ki * v[15]
    e2 = xd - vv
    v_dot = xr_ddot - k1 * (xd - xr_dot) - ki * e1
    ww = (a1 * xd + a0 * x + v_dot - k2 * e2 - beta * _sign(e2)) / delta
    u = ww - xr * a0 / delta + u_ff if use_ff else ww
    _start_observer(v, w, 18, has_obs, xr, x, u_ff, use_ff)
    if has_obs:
        u -= obs_correct(v, 18, x)
    u = _bumpless(v, w, 18, has_obs, u)
    sat = _clip(u, lo, hi)
    if sat != u:
        v[15] -= ts * e1
    if has_obs:
        obs_predict(v, 18, sat - u_ff + xr / v[19] if use_ff else sat)
    return sat


@njit(cache=True)
def _core_step(v, w, r, rdot, rddot, y, u_ff):
    kind = int(v[0])
    if kind == 1:
        return _law_pv(v, w, r, y, u_ff)
    if kind == 2:
        return _law_pid(v, w, r, rdot, rddot, y, u_ff)
    if kind == 3:
        return _law_smc(v, w, r, rdot, y, u_ff)
    if kind == 4:
        return _law_smc2(v, w, r, rdot, rddot, y, u_ff)
    return _law_bs(v, w, r, rdot, rddot, y, u_ff)


@njit(cache=True)
def law_step(v, w, r, rdot, rddot, y, u_ff):
    """One sample of the law ``v`` in its wrapper ``w``: the saturated drive [V].

    Under a slew limit the rails are the amplifier range within ``step`` of the last
    output (:func:`piezoid.design.bumpless.slew_rails`), written into the law's own.
    """
    if w[0] != 0.0 and w[2] != 0.0:
        lo = max(w[4], min(w[3] - w[1], w[5]))
        hi = min(w[5], max(w[3] + w[1], w[4]))
        kind = int(v[0])
        at = 1 if kind == 1 else (7 if kind == 2 else 9)
        v[at] = lo
        v[at + 1] = hi
    u = _core_step(v, w, r, rdot, rddot, y, u_ff)
    w[3] = u
    w[2] = 1.0
    return u


# ---------------------------------------------------------------- hysteresis steppers


@njit(cache=True)
def creep_step(v, o, x):
    nc = int(v[o])
    pa = o + 3
    pc = pa + nc
    pz = pc + nc
    if v[o + 1] == 0.0:
        for i in range(nc):
            v[pz + i] = x
        v[o + 1] = 1.0
    else:
        prev = v[o + 2]
        for i in range(nc):
            v[pz + i] = v[pa + i] * v[pz + i] + (1.0 - v[pa + i]) * prev
    v[o + 2] = x
    s = 0.0
    for i in range(nc):
        s += v[pc + i] * v[pz + i]
    return s


@njit(cache=True)
def _pi_hyst(v, o, x):
    n = int(v[o + 1])
    pr = o + 5
    pw = pr + n
    ps = pw + n
    xi = x - v[o + 2]
    out = 0.0
    for i in range(n):
        s = min(max(v[ps + i], xi - v[pr + i]), xi + v[pr + i])
        v[ps + i] = s
        out += s * v[pw + i]
    out = out + v[o + 3]
    if v[o + 4] != 0.0:
        return out + creep_step(v, ps + n, x)
    return out


@njit(cache=True)
def _interp(x, xp, fp):
    """``np.interp`` at one point inside [xp[0], xp[-1]], the same arithmetic."""
    n = xp.size
    if x == xp[n - 1]:
        return fp[n - 1]
    j = 0
    while j + 1 < n and xp[j + 1] <= x:
        j += 1
    if j >= n - 1:
        return fp[n - 1]
    if xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    res = slope * (x - xp[j]) + fp[j]
    if math.isnan(res):
        res = slope * (x - xp[j + 1]) + fp[j + 1]
        if math.isnan(res) and fp[j] == fp[j + 1]:
            res = fp[j]
    return res


@njit(cache=True)
def _mpi_hyst(v, o, x):
    m = int(v[o + 1])
    pd = o + 5
    pk = pd + m
    h = _pi_hyst(v, pk + m, x)
    d = v[pd : pd + m]
    if h < d[0]:
        z = v[o + 3] * h
    elif h > d[m - 1]:
        z = v[pk + m - 1] + v[o + 4] * (h - d[m - 1])
    else:
        z = _interp(h, d, v[pk : pk + m])
    return v[o + 2] + z


@njit(cache=True)
def _rdpi_hyst(v, o, x):
    n = int(v[o + 1])
    c0, c1, c2, c3, c4 = v[o + 2], v[o + 3], v[o + 4], v[o + 5], v[o + 6]
    rate = abs(x - v[o + 11]) / v[o + 7] if v[o + 10] != 0.0 else 0.0
    if v[o + 8] != 0.0:
        rate = min(rate, v[o + 9])
    v[o + 10] = 1.0
    v[o + 11] = x
    pr = o + 13
    pd = pr + n
    ps = pd + n
    lo0 = x - c3 * rate
    hi0 = x + c4 * rate
    acc = 0.0
    for i in range(n):
        s = min(max(v[ps + i], lo0 - v[pr + i]), hi0 + v[pr + i])
        v[ps + i] = s
        acc += s * v[pd + i]
    out = c1 * math.pow(x, 3.0) + c2 * x + acc + c0
    if v[o + 12] != 0.0:
        return out + creep_step(v, ps + n, x)
    return out


@njit(cache=True)
def _tdnn_hyst(v, o, x):
    nd = int(v[o + 1])
    nh = int(v[o + 2])
    nm = int(v[o + 3])
    xlo, xhi, ylo, yhi, b2 = v[o + 4], v[o + 5], v[o + 6], v[o + 7], v[o + 8]
    ni = nd + 1 + nm
    pw1 = o + 10
    pb1 = pw1 + nh * ni
    pw2 = pb1 + nh
    pt = pw2 + nh
    pbuf = pt + nm
    pmem = pbuf + nd + 1
    xs = 2.0 * (x - xlo) / (xhi - xlo) - 1.0
    if v[o + 9] == 0.0:
        for i in range(nd + 1):
            v[pbuf + i] = xs
        for i in range(nm):
            v[pmem + i] = xs
        v[o + 9] = 1.0
    for i in range(nd, 0, -1):
        v[pbuf + i] = v[pbuf + i - 1]
    v[pbuf] = xs
    for i in range(nm):
        v[pmem + i] = min(max(v[pmem + i], xs - v[pt + i]), xs + v[pt + i])
    out = 0.0
    for h in range(nh):
        s = 0.0
        for i in range(nd + 1 + nm):
            s += v[pw1 + h * ni + i] * v[pbuf + i]  # buf and mem are contiguous
        out += math.tanh(s + v[pb1 + h]) * v[pw2 + h]
    out = out + b2
    return (out + 1.0) * 0.5 * (yhi - ylo) + ylo


@njit(cache=True)
def hyst_step(v, x):
    """One sample of the forward hysteresis model in ``v`` (kind 0: none)."""
    kind = int(v[0])
    if kind == 0:
        return x
    if kind == 1:
        return _pi_hyst(v, 0, x)
    if kind == 2:
        return _mpi_hyst(v, 0, x)
    if kind == 3:
        return _rdpi_hyst(v, 0, x)
    return _tdnn_hyst(v, 0, x)


# ---------------------------------------------------------------- plants


@njit(cache=True)
def plant_output(v):
    kind = int(v[0])
    n = int(v[1])
    if kind == 0:
        pc = 4 + n * n + 2 * n
        px = pc + n
    elif kind == 1:
        pc = 15 + n * n + n
        px = pc + n + 2 * int(v[2])
    else:
        pc = 5 + n * n + n
        px = pc + n
    s = 0.0
    for i in range(n):
        s += v[pc + i] * v[px + i]
    return s


@njit(cache=True)
def _matvec_into(v, pa, px, n, tmp):
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += v[pa + i * n + j] * v[px + j]
        tmp[i] = s


@njit(cache=True)
def _bw_substeps(h, s, adk, c, b, g, m):
    a_s = abs(s)
    for _ in range(m):
        h += c * (adk * s - b * a_s * h - g * s * abs(h))
    return h


@njit(cache=True)
def plant_advance(v, hv, drive_in, tmp):
    """Apply one sample's drive [V] (through the hysteresis ``hv`` on a linear plant)."""
    kind = int(v[0])
    n = int(v[1])
    if kind == 0:
        drive = hyst_step(hv, drive_in)
        d = int(v[2])
        pa = 4
        pb0 = pa + n * n
        pb1 = pb0 + n
        px = pb1 + 2 * n
        _matvec_into(v, pa, px, n, tmp)
        if v[3] != 0.0:
            pf = px + n
            for i in range(d + 1):
                v[pf + i] = v[pf + i + 1]
            v[pf + d + 1] = drive
            u_d = v[pf + d + 1 - d]
            u_dd = v[pf]
            for i in range(n):
                v[px + i] = tmp[i] + v[pb0 + i] * u_d + v[pb1 + i] * u_dd
        else:
            for i in range(n):
                v[px + i] = tmp[i] + v[pb0 + i] * drive
        return
    if kind == 1:
        m = int(v[2])
        sub = int(v[3])
        dd, alpha, beta, gamma, q, kappa, rho, v0 = (
            v[4],
            v[5],
            v[6],
            v[7],
            v[8],
            v[9],
            v[10],
            v[11],
        )
        vmin, vmax, dt = v[12], v[13], v[14]
        pa = 15
        pb = pa + n * n
        pg = pb + 2 * n
        pl = pg + m
        px = pl + m
        pu = px + n
        pz = pu + 2
        u = min(max(drive_in, vmin), vmax)
        du = u - v[pu]
        if du != 0.0:
            adk = (alpha * dd) * (1.0 + rho * math.tanh(abs(du) / dt / v0))
            c = 1.0 + kappa * (u - 0.5 * du)
            v[pu + 1] = _bw_substeps(v[pu + 1], du / sub, adk, c, beta, gamma, sub)
        v[pu] = u
        xh = dd * (u + q * u * u) - v[pu + 1]
        w = xh
        for i in range(m):
            a = v[pl + i]
            v[pz + i] = a * v[pz + i] + (1 - a) * xh
            w += v[pg + i] * v[pz + i]
        _matvec_into(v, pa, px, n, tmp)
        for i in range(n):
            v[px + i] = tmp[i] + v[pb + i] * w
        return
    vmin, vmax, rg = v[2], v[3], v[4]
    pa = 5
    pb = pa + n * n
    px = pb + 2 * n
    u = min(max(drive_in, vmin), vmax)
    drive = rg * u if (rg != 1.0 and u < 0) else u
    _matvec_into(v, pa, px, n, tmp)
    for i in range(n):
        v[px + i] = tmp[i] + v[pb + i] * drive


@njit(cache=True)
def stage_run(pv, u, y):
    """Open loop on a stage or plant: y[k] = output, then apply u[k]."""
    n = int(pv[1])
    tmp = np.empty(n)
    hv = np.zeros(1)
    for k in range(u.size):
        y[k] = plant_output(pv)
        plant_advance(pv, hv, u[k], tmp)


# ---------------------------------------------------------------- loops


@njit(cache=True)
def simulate_loop(r, rdot, rddot, noise, u_ff, u_ff_fast, nf, lo, hi, pv, hv, lv, wv, stroke, y, u):
    """The loop of :func:`piezoid.validate.loop.simulate_loop`; returns 1 when bounded."""
    n = int(pv[1])
    tmp = np.empty(max(n, 1))
    has_law = lv.size > 0
    for k in range(r.size):
        yk = plant_output(pv)
        y[k] = yk
        if has_law:
            uk = law_step(lv, wv, r[k], rdot[k], rddot[k], yk + noise[k], u_ff[k])
        else:
            uk = u_ff[k]
        u[k] = uk
        u_fb = uk - u_ff[k]
        for j in range(k * nf, (k + 1) * nf):
            uj = uk if nf == 1 else min(max(u_ff_fast[j] + u_fb, lo), hi)
            plant_advance(pv, hv, uj, tmp)
        if not math.isfinite(yk) or abs(yk) > stroke:
            for i in range(k, r.size):
                y[i] = np.nan
                u[i] = np.nan
            return 0
    return 1


@njit(cache=True)
def run_loop(pv, d_feed, lv, wv, r, rdot, rddot, noise, u_ff, offset, ys, us):
    """The loop of :func:`piezoid.design.discrete_plant.run_loop` with a packed law.

    At sample k: ``u = offset + law(r, rdot, rddot, y + noise, u_ff)``, then the plant.
    """
    n = int(pv[1])
    tmp = np.empty(max(n, 1))
    hv = np.zeros(1)
    nk = r.size
    for k in range(nk):
        yk = plant_output(pv)
        uk = offset + law_step(lv, wv, r[k], rdot[k], rddot[k], yk + noise[k], u_ff[k])
        yk += d_feed * uk
        ys[k] = yk
        us[k] = uk
        plant_advance(pv, hv, uk, tmp)
        if not math.isfinite(yk) or abs(yk) > 1e12:
            for i in range(k, nk):
                ys[i] = np.inf
                us[i] = np.inf
            break


@njit(cache=True)
def law_run(lv, wv, r, rdot, rddot, y, u_ff, out):
    """The law alone over given signals: ``out[k] = law(r, rdot, rddot, y, u_ff)[k]``."""
    for k in range(r.size):
        out[k] = law_step(lv, wv, r[k], rdot[k], rddot[k], y[k], u_ff[k])


@njit(cache=True)
def hyst_run(hv, x, out):
    """A hysteresis stepper over a given input: ``out[k] = step(x[k])``."""
    for k in range(x.size):
        out[k] = hyst_step(hv, x[k])


# ---------------------------------------------------------------- play operators


@njit(cache=True)
def play_clamp(lo1, hi1, r, y0, out):
    """``out[k, i] = min(max(y_i, lo1[k] - r_i), hi1[k] + r_i)``, ``y_i`` the previous.

    The classical play with ``lo1 = hi1 = x``; the rate-dependent play with
    ``lo1 = x - c3 |x'|``, ``hi1 = x + c4 |x'|``. Only maxima and minima of the same
    numbers as :func:`piezoid.hysteresis.operators.loop_clamp`: equal bit for bit.
    """
    m = r.size
    y = y0.copy()
    for k in range(lo1.size):
        a = lo1[k]
        b = hi1[k]
        for i in range(m):
            v = max(y[i], a - r[i])
            v = min(v, b + r[i])
            y[i] = v
            out[k, i] = v


@njit(cache=True)
def _round_half_even(x):
    """Python's ``round(x)`` of a float (ties to even), as a float."""
    f = math.floor(x)
    d = x - f
    if d > 0.5 or (d == 0.5 and f % 2.0 != 0.0):
        return f + 1.0
    return f


@njit(cache=True)
def hybrid_loop(pv, lv, wv, r, rdot, rddot, noise, quantum, limit, y, u):
    """The loop of :func:`piezoid.design.velocity_ff.run_hybrid`; returns 1 when bounded."""
    n = int(pv[1])
    tmp = np.empty(max(n, 1))
    hv = np.zeros(1)
    for k in range(r.size):
        yk = plant_output(pv)
        ym = yk + noise[k]
        if quantum != 0.0:
            ym = _round_half_even(ym / quantum) * quantum
        uk = law_step(lv, wv, r[k], rdot[k], rddot[k], ym, 0.0)
        y[k] = yk
        u[k] = uk
        plant_advance(pv, hv, uk, tmp)
        if not math.isfinite(yk) or abs(yk) > limit:
            for i in range(k, r.size):
                y[i] = np.nan
                u[i] = np.nan
            return 0
    return 1
