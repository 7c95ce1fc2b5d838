"""C fragments of the feedback laws and the hysteresis inverses.

Each emitter reads its numbers from the same objects piezoid's per-sample laws run
(:mod:`piezoid.design.laws`, :mod:`piezoid.design.pid`, :mod:`piezoid.design.smc`,
:mod:`piezoid.design.backstepping`, :mod:`piezoid.hysteresis`) and writes the same
arithmetic, in the same order, as C99. A fragment is a :class:`Part`: file-scope
constants, state-struct members, reset statements and static functions. Inside the
generated code ``real`` stands for the arithmetic type (``double``, or ``float`` with
``--float``) and ``s`` for the state pointer; :mod:`piezoid.export.cgen` puts the
fragments together.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piezoid.errors import ParameterError

__all__ = ["Part", "feedback_part", "inverse_part"]

#: Largest finite IEEE 754 binary32 value (C's FLT_MAX).
FLT_MAX = float(np.finfo(np.float32).max)
#: Smallest positive binary32 value, subnormal (C's FLT_TRUE_MIN).
FLT_TRUE_MIN = float(np.finfo(np.float32).smallest_subnormal)


@dataclass
class Part:
    """One piece of generated C (see the module docstring)."""

    consts: list[str] = field(default_factory=list)
    fields: list[str] = field(default_factory=list)
    reset: list[str] = field(default_factory=list)
    funcs: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: Reset statements after ``reset`` that start states at the measured ``y_um``.
    start: list[str] = field(default_factory=list)

    def add(self, other: Part) -> None:
        """Append another part's pieces to this one."""
        for name in ("consts", "fields", "reset", "funcs", "notes", "start"):
            getattr(self, name).extend(getattr(other, name))


class Lit:
    """Formats numbers as C literals: 17 significant digits, ``f`` suffix in single precision."""

    def __init__(self, single: bool) -> None:
        self.single = single
        self.real = "float" if single else "double"

    def __call__(self, v: float, what: str = "constant") -> str:
        v = float(v)
        if not math.isfinite(v):
            raise ParameterError(f"{what} is {v}; a C constant must be finite")
        if self.single:
            f32 = float(np.float32(v)) if abs(v) <= FLT_MAX else math.inf
            if not math.isfinite(f32):
                raise ParameterError(
                    f"{what} is {v:.6g}, beyond the largest float ({FLT_MAX:.6g}); "
                    "it does not fit single precision: export without --float"
                )
            if v != 0 and f32 == 0:
                raise ParameterError(
                    f"{what} is {v:.6g}, below the smallest float ({FLT_TRUE_MIN:.3g}) and "
                    "would become 0 in single precision: export without --float"
                )
        text = f"{v:.17g}"
        if not any(c in text for c in ".eEn"):
            text += ".0"
        return text + ("f" if self.single else "")

    def const(self, name: str, v: float) -> str:
        """``static const real NAME = v;``."""
        return f"static const {self.real} {name} = {self(v, name)};"

    def array(self, name: str, values: Sequence[float] | np.ndarray) -> str:
        """``static const real NAME[n] = {...};`` wrapped at about 100 columns."""
        vals = [self(v, f"{name}[{i}]") for i, v in enumerate(np.ravel(values))]
        if not vals:
            raise ParameterError(f"{name} is empty; C arrays need at least one element")
        return f"static const {self.real} {name}[{len(vals)}] = {{\n{_wrap(vals)}\n}};"

    def matrix(self, name: str, m: np.ndarray) -> str:
        """``static const real NAME[r][c] = {{...}, ...};``."""
        rows, cols = m.shape
        body = ",\n".join(
            "    {" + ", ".join(self(v, f"{name}[{i}][{j}]") for j, v in enumerate(row)) + "}"
            for i, row in enumerate(m)
        )
        return f"static const {self.real} {name}[{rows}][{cols}] = {{\n{body}\n}};"


def _wrap(vals: list[str], width: int = 96) -> str:
    lines, cur = [], "   "
    for v in vals:
        if len(cur) + len(v) + 2 > width:
            lines.append(cur.rstrip())
            cur = "   "
        cur += f" {v},"
    lines.append(cur.rstrip().rstrip(","))
    return "\n".join(lines)


SAT = """static real sat(real v)
{
    /* min(max(v, VMIN), VMAX) */
    real u = v < VMIN ? VMIN : v;
    return u > VMAX ? VMAX : u;
}"""

#: The rails of the drive at this sample (the amplifier range, narrowed by a slew limit).
SAT_DRIVE = """static real sat_drive(piezoid_ctl_state *s, real v)
{
    real u = v < s->rail_lo ? s->rail_lo : v;
    return u > s->rail_hi ? s->rail_hi : u;
}"""

#: Bumpless start: at the first sample after reset the bias makes the value the present drive.
BUMPLESS = """static real bumpless(piezoid_ctl_state *s, real v)
{
    if (s->bl_pending) {
        s->bl_bias = s->bl_target - v;
        s->bl_pending = 0;
    }
    return v + s->bl_bias;
}"""

SIGN = """static real sign_of(real v)
{
    return (real)((v > 0) - (v < 0));
}"""


# ---------------------------------------------------------------- feedback laws


def _filter(tag: str, b: np.ndarray, a: np.ndarray, lit: Lit, prime: bool = False) -> Part:
    """Direct form I ``a y = b e`` in powers of z^-1 (a[0] taken as 1), as design/laws.py.

    ``prime``: reset starts it at rest under the measured position ``y_um``, as
    ``_Filter.prime`` does.
    """
    from piezoid.design.laws import _Filter

    nb, ny = b.size, a.size - 1
    up = tag.upper()
    p = Part()
    if prime:
        p.start.append(f"for (i = 0; i < {nb}; ++i) s->{tag}_e[i] = y_um;")
        if ny:
            p.consts.append(lit.const(f"{up}_DC", _Filter(list(b), list(a)).dc_gain()))
            p.start.append(f"for (i = 0; i < {ny}; ++i) s->{tag}_y[i] = y_um * {up}_DC;")
    p.consts.append(lit.array(f"{up}_B", b))
    p.fields.append(f"real {tag}_e[{nb}];")
    p.reset.append(f"for (i = 0; i < {nb}; ++i) s->{tag}_e[i] = 0;")
    fb = "0"
    shift_y = ""
    if ny:
        p.consts.append(lit.array(f"{up}_A", a))
        p.fields.append(f"real {tag}_y[{ny}];")
        p.reset.append(f"for (i = 0; i < {ny}; ++i) s->{tag}_y[i] = 0;")
        fb = "fb"
        shift_y = (
            f"    for (i = 0; i < {ny}; ++i) fb += {up}_A[i + 1] * s->{tag}_y[i];\n"
            f"    out = acc - fb;\n"
            f"    for (i = {ny} - 1; i > 0; --i) s->{tag}_y[i] = s->{tag}_y[i - 1];\n"
            f"    s->{tag}_y[0] = out;\n"
        )
    else:
        shift_y = "    out = acc;\n"
    p.funcs.append(
        f"/* {tag}: a y = b e, {nb} b and {ny + 1} a coefficients */\n"
        f"static real {tag}_step(piezoid_ctl_state *s, real x)\n{{\n"
        f"    int i;\n    real acc = 0, out;\n"
        + ("    real fb = 0;\n" if fb == "fb" else "")
        + f"    for (i = {nb} - 1; i > 0; --i) s->{tag}_e[i] = s->{tag}_e[i - 1];\n"
        f"    s->{tag}_e[0] = x;\n"
        f"    for (i = 0; i < {nb}; ++i) acc += {up}_B[i] * s->{tag}_e[i];\n"
        + shift_y
        + "    return out;\n}"
    )
    return p


def _pid(gains: dict[str, float], ts: float, v_range: tuple[float, float], lit: Lit) -> Part:
    from piezoid.design.pid import PIDLaw

    law = PIDLaw(gains, ts, v_range, 0.0)
    p = Part()
    p.consts += [
        lit.const("PID_KP", law.kp),
        lit.const("PID_KI", law.ki),
        lit.const("PID_KD", law.kd),
        lit.const("PID_KB", law.kb),
        lit.const("PID_TAU", law.tau),
    ]
    p.fields += ["real pid_i;", "real pid_d;", "real pid_e_prev;", "int pid_started;"]
    p.reset += [
        f"s->pid_i = {lit(law.i)};",
        "s->pid_d = 0;",
        "s->pid_e_prev = 0;",
        "s->pid_started = 0;",
    ]
    p.funcs.append(
        """/* PID with back-calculation: v = u_ff + Kp e + I + D + bias, u = sat(v),
   D filtered by Kd s / (tau s + 1) (backward Euler), I += Ts (Ki e + Kb (u - v)) */
static real pid_step(piezoid_ctl_state *s, real r, real y, real u_ff)
{
    real e = r - y;
    real de = s->pid_started ? e - s->pid_e_prev : 0;
    real v, u;
    s->pid_started = 1;
    s->pid_e_prev = e;
    s->pid_d = (PID_TAU * s->pid_d + PID_KD * de) / (PID_TAU + TS);
    v = bumpless(s, u_ff + PID_KP * e + s->pid_i + s->pid_d);
    u = sat_drive(s, v);
    s->pid_i += TS * (PID_KI * e + PID_KB * (u - v));
    return u;
}"""
    )
    return p


def _repetitive(gains: dict[str, float], lit: Lit) -> Part:
    from piezoid.design.laws import _Repetitive

    rc = _Repetitive(gains)
    n, m, p_ord, size = rc.n, rc.m, rc.p, rc.size
    ntap = len(rc.taps)
    part = Part()
    part.consts += [lit.const("RC_KR", rc.kr)]
    if ntap:
        part.consts.append(lit.array("RC_TAPS", rc.taps))
        q_code = f"""        int i, idx = s->rc_ib;
        real val = 0;
        for (i = 0; i < {ntap}; ++i) {{
            if (s->rc_k + {m - n - p_ord} + i >= 0) val += RC_TAPS[i] * s->rc_x[idx];
            idx = idx + 1 == {size} ? 0 : idx + 1;
        }}
        s->rc_qa = val;"""
        what = f"zero-phase binomial low-pass of order {p_ord}"
    else:
        part.consts.append(lit.const("RC_ALPHA", rc.alpha))
        q_code = f"""        real old = s->rc_k + {m - n} >= 0 ? s->rc_x[s->rc_ib] : 0;
        s->rc_qa = RC_ALPHA * s->rc_qa + (1 - RC_ALPHA) * old;"""
        what = "first-order filter Gf = (1-alpha) / (1 - alpha z^-1)"
    part.fields += [
        f"real rc_x[{size}];",
        f"real rc_q[{n}];",
        "real rc_qa;",
        "int rc_k;",
        "int rc_ix;",
        "int rc_iq;",
        "int rc_ij;",
        "int rc_ib;",
    ]
    part.reset += [
        f"for (i = 0; i < {size}; ++i) s->rc_x[i] = 0;",
        f"for (i = 0; i < {n}; ++i) s->rc_q[i] = 0;",
        "s->rc_qa = 0;",
        "s->rc_k = 0;",
        "s->rc_ix = 0;",
        "s->rc_iq = 0;",
        f"s->rc_ij = {m % n};",
        f"s->rc_ib = {(m - n - p_ord) % size};",
    ]
    before = "    rc_ahead(s);\n" if m == 0 else ""
    after = "    rc_ahead(s);\n" if m > 0 else ""
    part.funcs.append(
        f"""/* repetitive control: internal model of period N = {n} with lead m = {m} and a
   {what}; ring buffers of the memory input x = q + e ({size} samples) and of q ({n}) */
static void rc_ahead(piezoid_ctl_state *s)
{{
    {{
{q_code}
    }}
    s->rc_q[s->rc_ij] = s->rc_qa;
}}

static real rc_step(piezoid_ctl_state *s, real e)
{{
{before}    s->rc_x[s->rc_ix] = s->rc_q[s->rc_iq] + e;
{after}    if (s->rc_k < {size}) ++s->rc_k;
    s->rc_ix = s->rc_ix + 1 == {size} ? 0 : s->rc_ix + 1;
    s->rc_iq = s->rc_iq + 1 == {n} ? 0 : s->rc_iq + 1;
    s->rc_ij = s->rc_ij + 1 == {n} ? 0 : s->rc_ij + 1;
    s->rc_ib = s->rc_ib + 1 == {size} ? 0 : s->rc_ib + 1;
    return RC_KR * s->rc_qa;
}}"""
    )
    part.notes.append(f"repetitive ring buffers of {size} and {n} samples (N = {n}, lead {m})")
    return part


def _observer(doc: dict[str, Any], ts: float, lit: Lit, with_ff: bool) -> Part:
    """The disturbance observer of :func:`piezoid.design.laws.observer_matrices` (omega_o > 0).

    ``obs_correct(s, y)`` returns the disturbance estimate [V], ``obs_predict(s, p)`` moves
    it one sample on under the model input p [V], as
    :class:`piezoid.design.laws.DisturbanceObserver`.
    """
    from piezoid.design.laws import law_observer

    ob = law_observer(doc, ts)
    p = Part()
    if ob is None:
        return p
    n = ob.a.shape[0]
    p.consts += [
        lit.matrix("OBS_A", ob.a),
        lit.array("OBS_B", ob.b),
        lit.array("OBS_C", ob.c),
        lit.array("OBS_L", ob.gain),
        lit.array("OBS_XREST", ob.x_rest),
    ]
    p.consts.append(lit.const("OBS_K", ob.K))
    p.fields += [f"real obs_xbar[{n}];", f"real obs_xhat[{n}];", "int obs_started;"]
    p.reset += [
        f"for (i = 0; i < {n}; i++) s->obs_xbar[i] = s->obs_xhat[i] = 0;",
        "s->obs_started = 0;",
    ]
    p.funcs.append(
        """/* disturbance observer on the full identified plant: state extended by a constant
   input disturbance d [V]; current estimate xhat = xbar + L (y - C xbar), d = xhat[N-1];
   xbar+ = A xhat + B p; it starts at rest at the first measurement */
static void obs_start(piezoid_ctl_state *s, real y, real p0)
{
    /* bumpless start: at rest at y, the disturbance estimate what holds the model there
       under the model input p0 */
    for (int i = 0; i < OBS_N; i++) s->obs_xbar[i] = OBS_XREST[i] * y;
    s->obs_xbar[OBS_N - 1] = y / OBS_K - p0;
    s->obs_started = 1;
}

/* bumpless start: the difference to the present drive goes into the disturbance estimate */
static real bumpless_obs(piezoid_ctl_state *s, real v)
{
    if (s->bl_pending) {
        real off = s->bl_target - v;
        s->obs_xhat[OBS_N - 1] -= off;
        s->bl_pending = 0;
        return v + off;
    }
    return v + s->bl_bias;
}

static real obs_correct(piezoid_ctl_state *s, real y)
{
    real innov = y;
    if (!s->obs_started) {
        for (int i = 0; i < OBS_N; i++) s->obs_xbar[i] = OBS_XREST[i] * y;
        s->obs_started = 1;
    }
    for (int i = 0; i < OBS_N; i++) innov -= OBS_C[i] * s->obs_xbar[i];
    for (int i = 0; i < OBS_N; i++) s->obs_xhat[i] = s->obs_xbar[i] + OBS_L[i] * innov;
    return s->obs_xhat[OBS_N - 1];
}

static void obs_predict(piezoid_ctl_state *s, real p)
{
    for (int i = 0; i < OBS_N; i++) {
        real v = OBS_B[i] * p;
        for (int j = 0; j < OBS_N; j++) v += OBS_A[i][j] * s->obs_xhat[j];
        s->obs_xbar[i] = v;
    }
}""".replace("OBS_N", str(n))
    )
    p.notes.append(
        f"disturbance observer of {n} states (omega_o = {doc['gains']['omega_o']:.6g} rad/s)"
    )
    return p


def _smc2(
    doc: dict[str, Any], ts: float, v_range: tuple[float, float], lit: Lit, with_ff: bool
) -> Part:
    from piezoid.design.laws import SMC2Law

    law = SMC2Law(doc["gains"], doc["extra"]["second_order"], ts, v_range)
    p = _observer(doc, ts, lit, with_ff)
    dh, pred = _observer_terms(bool(p.funcs), with_ff)
    start, bl = _observer_start(bool(p.funcs), with_ff)
    p.consts += [
        lit.const("SMC_LAM", law.lam),
        lit.const("SMC_ETA", law.eta),
        lit.const("SMC_PHI", law.phi),
        lit.const("SMC_A", law.a),
        lit.const("SMC_A1", law.a1),
        lit.const("SMC_A0", law.a0),
        lit.const("SMC_DELTA", law.delta),
        lit.const("SMC_ALPHA", law.alpha),
    ]
    p.fields += ["real smc_y_prev;", "real smc_xd;", "real smc_ie;", "real smc_psi;"]
    p.fields += ["int smc_started;"]
    p.reset += ["s->smc_y_prev = 0;", "s->smc_xd = 0;", "s->smc_ie = 0;", "s->smc_psi = 0;"]
    p.reset += ["s->smc_started = 0;"]
    u = "w - r * SMC_A0 / SMC_DELTA + u_ff" if with_ff else "w"
    unused = "" if with_ff else "\n    (void)u_ff;"
    fabs = "fabsf" if lit.single else "fabs"
    p.funcs.append(
        f"""/* integral sliding mode on x'' + a1 x' + a0 x = delta u: velocity by a low-passed
   difference, e = r - y, S = e' + 2 lam e + lam^2 int(e), psi low-passed eta sat(S / phi),
   w = (r'' + a1 x' + a0 y + 2 lam e' + lam^2 e + psi) / delta, u = sat({u}{dh});
   int(e) holds while the output saturates or while integrating would push a saturated
   switch further out */
static real law_step(piezoid_ctl_state *s, real r, real rdot, real rddot, real y, real u_ff)
{{
    real raw = s->smc_started ? (y - s->smc_y_prev) / TS : 0;
    real lam2 = SMC_LAM * SMC_LAM;
    real e, edot, ie_prev, sv, lim, sw, w, u, out;{unused}
    s->smc_started = 1;
    s->smc_y_prev = y;
    s->smc_xd = SMC_ALPHA * s->smc_xd + (1 - SMC_ALPHA) * raw;
    e = r - y;
    edot = rdot - s->smc_xd;
    ie_prev = s->smc_ie;
    sv = edot + 2 * SMC_LAM * e + lam2 * (ie_prev + TS * e);
    lim = {fabs}(edot + 2 * SMC_LAM * e + lam2 * ie_prev);
    if (lim < SMC_PHI) lim = SMC_PHI;
    if ({fabs}(sv) <= lim)
        s->smc_ie = ie_prev + TS * e;
    else
        sv = edot + 2 * SMC_LAM * e + lam2 * ie_prev;
    sw = sv * sv >= SMC_PHI * SMC_PHI ? sign_of(sv) : sv / SMC_PHI;
    s->smc_psi = SMC_A * s->smc_psi + (1 - SMC_A) * SMC_ETA * sw;
    w = (rddot + SMC_A1 * s->smc_xd + SMC_A0 * y + 2 * SMC_LAM * edot + lam2 * e + s->smc_psi)
        / SMC_DELTA;
{start}    u = {bl}(s, {u}{dh});
    out = sat_drive(s, u);
    if (out != u) s->smc_ie = ie_prev;{pred}
    return out;
}}"""
    )
    return p


def _smc(
    doc: dict[str, Any], ts: float, v_range: tuple[float, float], lit: Lit, with_ff: bool
) -> Part:
    from piezoid.design.laws import SMCLaw

    if doc["extra"].get("sliding_surface") == "second_order":
        return _smc2(doc, ts, v_range, lit, with_ff)
    law = SMCLaw(doc["gains"], doc["extra"]["first_order"], ts, v_range)
    p = _observer(doc, ts, lit, with_ff)
    obs = bool(p.funcs)
    p.consts += [
        lit.const("SMC_LAM", law.lam),
        lit.const("SMC_ETA", law.eta),
        lit.const("SMC_PHI", law.phi),
        lit.const("SMC_T", law.T),
        lit.const("SMC_K", law.K),
        lit.const("SMC_A", law.a),
        lit.const("SMC_KI", law.ki),
    ]
    p.fields += ["real smc_ie;", "real smc_psi;", "real smc_ui;"]
    p.reset += ["s->smc_ie = 0;", "s->smc_psi = 0;", "s->smc_ui = 0;"]
    base = "u_ff" if with_ff else "r / SMC_K"
    unused = "" if with_ff else "\n    (void)u_ff;"
    fabs = "fabsf" if lit.single else "fabs"
    dh, pred = _observer_terms(obs, with_ff)
    start, bl = _observer_start(obs, with_ff)
    p.funcs.append(
        f"""/* integral sliding mode with a boundary layer phi and conditional integration:
   S = e + lam int(e), psi low-passed eta sat(S / phi) (sign(S) for phi = 0),
   ui += Ts ki e (an integral term of its own; ki = 0 is the paper's law),
   u = sat({base} + T (r' + lam e + psi) / K + ui); the integrals hold while the output
   saturates, and int(e) also while integrating would push a saturated switch further out */
static real law_step(piezoid_ctl_state *s, real r, real rdot, real rddot, real y, real u_ff)
{{
    real e = r - y;
    real ie_prev = s->smc_ie;
    real ui_prev = s->smc_ui;
    real sv = e + SMC_LAM * (ie_prev + TS * e);
    real lim = {fabs}(e + SMC_LAM * ie_prev);
    real sw, u, out;
    (void)rddot;{unused}
    if (lim < SMC_PHI) lim = SMC_PHI;
    if ({fabs}(sv) <= lim)
        s->smc_ie = ie_prev + TS * e;
    else
        sv = e + SMC_LAM * ie_prev;
    sw = sv * sv >= SMC_PHI * SMC_PHI ? sign_of(sv) : sv / SMC_PHI;
    s->smc_psi = SMC_A * s->smc_psi + (1 - SMC_A) * SMC_ETA * sw;
    s->smc_ui = ui_prev + TS * SMC_KI * e;
{start}    u = {bl}(s, {base}{dh}
        + (SMC_T * (rdot + SMC_LAM * e + s->smc_psi) / SMC_K + s->smc_ui));
    out = sat_drive(s, u);
    if (out != u) {{
        s->smc_ie = ie_prev;
        s->smc_ui = ui_prev;
    }}{pred}
    return out;
}}"""
    )
    return p


def _observer_start(obs: bool, with_ff: bool) -> tuple[str, str]:
    """C snippets of a bumpless start: the observer's start line, and the bias function."""
    if not obs:
        return "", "bumpless"
    p0 = "s->bl_target - u_ff + r / OBS_K" if with_ff else "s->bl_target"
    return f"    if (s->bl_pending) obs_start(s, y, {p0});\n", "bumpless_obs"


def _observer_terms(obs: bool, with_ff: bool) -> tuple[str, str]:
    """C snippets: the disturbance estimate subtracted from u, and the observer's update."""
    if not obs:
        return "", ""
    p = "out - u_ff + r / OBS_K" if with_ff else "out"
    return " - obs_correct(s, y)", f"\n    obs_predict(s, {p});"


def _backstepping(
    doc: dict[str, Any], ts: float, v_range: tuple[float, float], lit: Lit, with_ff: bool
) -> Part:
    from piezoid.design.laws import BacksteppingLaw

    law = BacksteppingLaw(doc["gains"], doc["extra"]["second_order"], ts, v_range)
    p = _observer(doc, ts, lit, with_ff)
    dh, pred = _observer_terms(bool(p.funcs), with_ff)
    start, bl = _observer_start(bool(p.funcs), with_ff)
    p.consts += [
        lit.const("BS_K1", law.k1),
        lit.const("BS_K2", law.k2),
        lit.const("BS_KI", law.ki),
        lit.const("BS_BETA", law.beta),
        lit.const("BS_A1", law.a1),
        lit.const("BS_A0", law.a0),
        lit.const("BS_DELTA", law.delta),
        lit.const("BS_ALPHA", law.alpha),
    ]
    p.fields += ["real bs_x_prev;", "real bs_xd;", "real bs_z;", "int bs_started;"]
    p.reset += ["s->bs_x_prev = 0;", "s->bs_xd = 0;", "s->bs_z = 0;", "s->bs_started = 0;"]
    u = "w - r * BS_A0 / BS_DELTA + u_ff" if with_ff else "w"
    unused = "" if with_ff else "\n    (void)u_ff;"
    p.funcs.append(
        f"""/* backstepping with integral action on x'' + a1 x' + a0 x = delta u: velocity by a
   low-passed difference, e1 = x - xr, z += Ts e1, v = xr' - k1 e1 - ki z, e2 = x' - v,
   w = (a1 x' + a0 x + v' - k2 e2 - beta sign(e2)) / delta, u = sat({u});
   the integral holds while the output saturates */
static real law_step(piezoid_ctl_state *s, real r, real rdot, real rddot, real y, real u_ff)
{{
    real raw = s->bs_started ? (y - s->bs_x_prev) / TS : 0;
    real e1, v, e2, v_dot, w, u, out;{unused}
    s->bs_started = 1;
    s->bs_x_prev = y;
    s->bs_xd = BS_ALPHA * s->bs_xd + (1 - BS_ALPHA) * raw;
    e1 = y - r;
    s->bs_z += TS * e1;
    v = rdot - BS_K1 * e1 - BS_KI * s->bs_z;
    e2 = s->bs_xd - v;
    v_dot = rddot - BS_K1 * (s->bs_xd - rdot) - BS_KI * e1;
    w = (BS_A1 * s->bs_xd + BS_A0 * y + v_dot - BS_K2 * e2 - BS_BETA * sign_of(e2)) / BS_DELTA;
{start}    u = {bl}(s, {u}{dh});
    out = sat_drive(s, u);
    if (out != u) s->bs_z -= TS * e1;{pred}
    return out;
}}"""
    )
    return p


def _pid_family(doc: dict[str, Any], ts: float, v_range: tuple[float, float], lit: Lit) -> Part:
    """PID, multirate and RC, with what type-1 (walking) designs add, as design/laws.py:
    the sensor low-pass H on y and a copy on r, the velocity and acceleration
    feedforward ``kf r' + ka r''``; the RC (plug-in) corrects the PID's reference."""
    method = doc["method"]
    gains = doc["extra"]["pid_gains"] if method == "rc" else doc["gains"]
    p = Part()
    p.add(_pid(gains, ts, v_range, lit))
    h_blk = doc.get("discrete", {}).get("blocks", {}).get("H")
    kf, ka = float(gains.get("kf", 0.0)), float(gains.get("ka", 0.0))
    body = []
    if h_blk is not None:
        b, a = np.asarray(h_blk["b"], float), np.asarray(h_blk["a"], float)
        p.add(_filter("hy", b, a, lit, prime=True))
        p.add(_filter("hr", b, a, lit, prime=True))
        body += ["y = hy_step(s, y);", "r = hr_step(s, r);"]
    if method == "rc":
        p.add(_repetitive(doc["gains"], lit))
        body.append("extra = rc_step(s, r - y);")
    if kf or ka:
        p.consts += [lit.const("FF_KF", kf), lit.const("FF_KA", ka)]
        body.append("u_ff = u_ff + FF_KF * rdot + FF_KA * rddot;")
    else:
        body += ["(void)rdot;", "(void)rddot;"]
    body.append("return pid_step(s, r + extra, y, u_ff);")
    parts = [
        "the PID",
        "a sensor low-pass H on y and r" if h_blk is not None else "",
        "velocity and acceleration feedforward" if kf or ka else "",
        "the RC output correcting the PID's reference" if method == "rc" else "",
    ]
    lines = "".join(f"    {x}\n" for x in body)
    p.funcs.append(
        f"/* {method}: {', '.join(x for x in parts if x)} */\n"
        "static real law_step(piezoid_ctl_state *s, real r, real rdot, real rddot, real y, "
        f"real u_ff)\n{{\n    real extra = 0;\n{lines}}}"
    )
    return p


#: Gains each exported law reads (or may carry as a design record). A gain outside this
#: list belongs to a law this exporter does not know: refuse rather than drop it.
KNOWN_GAINS: dict[str, frozenset[str]] = {
    "pid": frozenset({"kp", "ki", "kd", "kb", "tau_f", "iae_step", "kf", "ka"}),
    "multirate": frozenset({"kp", "ki", "kd", "kb", "tau_f", "N"}),
    "rc": frozenset({"N", "m1", "m2", "alpha", "kR", "q_order"}),
    "smc": frozenset({"lam", "eta", "tau", "phi", "ki", "omega_o"}),
    "backstepping": frozenset({"k1", "k2", "ki", "beta", "m_over_kd", "omega_o"}),
}
#: Parameters of each hysteresis model that the C inverse implements.
KNOWN_PARAMS: dict[str, frozenset[str]] = {
    # "inverse" is the analytic inverse's parameters, stored for reference by fit-hysteresis
    "pi": frozenset(
        {
            "thresholds",
            "weights",
            "initial_state",
            "input_offset",
            "output_offset",
            "inverse",
            "creep",
        }
    ),
    "mpi": frozenset({"play", "deadzone_inverse", "deadzone_forward", "output_min"}),
    "rdpi": frozenset(
        {"c0", "c1", "c2", "c3", "c4", "d", "thresholds", "initial_state", "creep", "max_rate"}
    ),
    "tdnn": frozenset(
        {"delays", "hidden", "w1", "b1", "w2", "b2", "x_range", "y_range", "memory_thresholds"}
    ),
}


def _unknown(mapping: dict[str, Any], known: frozenset[str]) -> list[str]:
    """Keys outside ``known`` that carry something (None, 0 and empty values are absent terms)."""
    return sorted(k for k, v in mapping.items() if k not in known and v not in (None, 0, [], {}))


def _refuse_unknown(mapping: dict[str, Any], known: frozenset[str], what: str) -> None:
    extra = _unknown(mapping, known)
    if extra:
        raise ParameterError(
            f"{what} has {', '.join(extra)}, which the C export does not implement; "
            "refusing rather than exporting a different law"
        )


def feedback_part(
    doc: dict[str, Any],
    ts: float,
    v_range: tuple[float, float],
    lit: Lit,
    *,
    with_feedforward: bool = False,
) -> Part:
    """The feedback law ``law_step(s, r, rdot, rddot, y, u_ff)`` of a controller artifact.

    ``with_feedforward``: an inverse-hysteresis feedforward is exported too; SMC and
    backstepping then use it in place of their model's static inverse, as
    :func:`piezoid.design.laws.controller_law` does.
    """
    method = doc["method"]
    if method in KNOWN_GAINS:
        _refuse_unknown(doc["gains"], KNOWN_GAINS[method], f"the {method} controller's gains")
    if method == "rc":
        _refuse_unknown(doc["extra"]["pid_gains"], KNOWN_GAINS["pid"], "the rc controller's PID")
    if method in ("pid", "multirate", "rc"):
        blocks = sorted(set(doc.get("discrete", {}).get("blocks", {})) - {"C", "H"})
        if blocks:
            raise ParameterError(
                f"the {method} controller has the discrete block(s) {', '.join(blocks)}, which "
                "the C export does not implement; refusing rather than exporting a different law"
            )
    p = Part()
    if method in ("pavpf", "pvpf"):
        blocks = doc["discrete"]["blocks"]
        names = list(doc["continuous"])
        if len(names) != 2:
            raise ParameterError(f"a {method} controller needs two blocks, got {names}")
        cd, ct = (blocks[n] for n in names)
        p.add(
            _filter("cd", np.asarray(cd["b"], float), np.asarray(cd["a"], float), lit, prime=True)
        )
        p.add(_filter("ct", np.asarray(ct["b"], float), np.asarray(ct["a"], float), lit))
        p.funcs.append(
            f"""/* {method}: u = sat(u_ff + {names[1]}[r - y] + {names[0]}[y]) */
static real law_step(piezoid_ctl_state *s, real r, real rdot, real rddot, real y, real u_ff)
{{
    real t = ct_step(s, r - y);
    (void)rdot;
    (void)rddot;
    return sat_drive(s, bumpless(s, u_ff + t + cd_step(s, y)));
}}"""
        )
        return p
    if method in ("pid", "multirate", "rc"):
        return _pid_family(doc, ts, v_range, lit)
    if method == "smc":
        p.add(_smc(doc, ts, v_range, lit, with_feedforward))
        return p
    if method == "backstepping":
        p.add(_backstepping(doc, ts, v_range, lit, with_feedforward))
        return p
    raise ParameterError(f"a {method} controller has no discrete feedback law to export")


# ---------------------------------------------------------------- hysteresis inverses


def _play_inverse(tag: str, m: Any, lit: Lit, note: str) -> Part:
    """A PI operator ``y = sum w_i F_{r_i}[x - x_off] + y_off`` with its play states."""
    n = m.thresholds.size
    up = tag.upper()
    p = Part()
    p.consts += [
        lit.array(f"{up}_R", m.thresholds),
        lit.array(f"{up}_W", m.weights),
        lit.array(f"{up}_Y0", m.initial_state),
        lit.const(f"{up}_XOFF", m.input_offset),
        lit.const(f"{up}_YOFF", m.output_offset),
    ]
    p.fields.append(f"real {tag}_st[{n}];")
    p.reset.append(f"for (i = 0; i < {n}; ++i) s->{tag}_st[i] = {up}_Y0[i];")
    p.funcs.append(
        f"""/* {note}: {n} play operators, y = sum w_i F_r_i[x - x_off] + y_off */
static real {tag}_step(piezoid_ctl_state *s, real x)
{{
    int i;
    real xi = x - {up}_XOFF;
    real acc = 0;
    for (i = 0; i < {n}; ++i) {{
        real lo = xi - {up}_R[i], hi = xi + {up}_R[i];
        real v = s->{tag}_st[i];
        v = v > lo ? v : lo;
        v = v < hi ? v : hi;
        s->{tag}_st[i] = v;
        acc += v * {up}_W[i];
    }}
    return acc + {up}_YOFF;
}}"""
    )
    return p


def _creep_bank(bank: Any, dt: float, lit: Lit) -> Part:
    """Constants and states of a creep bank: lag poles ``a_j = exp(-T/τ_j)``, weights c_j.

    The lags ``z_j(k) = a_j z_j(k-1) + (1 - a_j) x(k-1)`` start at rest at the first
    input, as :func:`piezoid.hysteresis.creep.creep_lags`.
    """
    from piezoid.hysteresis.creep import lag_poles

    m = len(bank.weights)
    p = Part()
    p.consts += [
        lit.array("CR_A", lag_poles(bank.time_constants, dt)),
        lit.array("CR_C", bank.weights),
    ]
    p.fields += [f"real cr_z[{m}];", "real cr_prev;", "int cr_started;"]
    p.reset += [
        f"for (i = 0; i < {m}; ++i) s->cr_z[i] = 0;",
        "s->cr_prev = 0;",
        "s->cr_started = 0;",
    ]
    taus = ", ".join(f"{t:.4g}" for t in bank.time_constants)
    p.notes.append(f"creep: {m} first-order lags (tau = {taus} s) at {dt:.17g} s")
    return p


def _pi_creep_inverse(m: Any, dt: float, lit: Lit) -> Part:
    """Exact per-sample inverse of a PI model with creep (lag states from the past drive)."""
    from piezoid.hysteresis.pi import pi_inverse_params

    n = m.thresholds.size
    nc = len(m.creep.weights)
    c = np.asarray(m.creep.weights, dtype=float)
    w_first = np.array(m.weights, dtype=float)
    w_first[0] += float(c.sum())
    wi0, ri0, si0 = pi_inverse_params(w_first, m.thresholds, m.initial_state)
    wi, ri, _ = pi_inverse_params(m.weights, m.thresholds, m.initial_state)
    p = _creep_bank(m.creep, dt, lit)
    p.consts += [
        lit.array("PC_R", m.thresholds),
        lit.array("PC_W", m.weights),
        lit.array("PC_BIGW", np.cumsum(m.weights)),
        lit.array("PC_Y0", m.initial_state),
        lit.array("PC_WI0", wi0),
        lit.array("PC_RI0", ri0),
        lit.array("PC_SI0", si0),
        lit.array("PC_WI", wi),
        lit.array("PC_RI", ri),
        lit.const("PC_XOFF", m.input_offset),
        lit.const("PC_YOFF", m.output_offset),
        lit.const("PC_CSUM", float(c.sum())),
    ]
    p.fields.append(f"real pc_st[{n}];")
    p.reset.append(f"for (i = 0; i < {n}; ++i) s->pc_st[i] = 0;")
    p.funcs.append(
        f"""/* exact inverse of y = sum w_i F_r_i[x - x_off] + b + sum c_j z_j[x], per sample:
   the creep lags z_j are known from the drives already computed, so x(k) is the
   analytic (Krejci-Kuhnen) inverse of the play part on y - b - c.z. At the first sample
   the lags rest at x(0) itself: the inverse of a PI with w_0 + sum c_j.
   {n} play operators, {nc} creep lags */
static real pinv_step(piezoid_ctl_state *s, real y)
{{
    int i;
    real acc = 0, x;
    if (!s->cr_started) {{
        real v0 = y - PC_YOFF - PC_CSUM * PC_XOFF;
        real tail = 0;
        for (i = 0; i < {n}; ++i) {{
            real lo = v0 - PC_RI0[i], hi = v0 + PC_RI0[i];
            real v = PC_SI0[i];
            v = v > lo ? v : lo;
            v = v < hi ? v : hi;
            acc += v * PC_WI0[i];
        }}
        x = acc + PC_XOFF;
        /* forward play states after x(0), then the inverse's states from them */
        for (i = {n} - 1; i >= 0; --i) {{
            real lo = x - PC_XOFF - PC_R[i], hi = x - PC_XOFF + PC_R[i];
            real v = PC_Y0[i];
            v = v > lo ? v : lo;
            v = v < hi ? v : hi;
            s->pc_st[i] = PC_BIGW[i] * v + tail;
            tail += PC_W[i] * v;
        }}
        for (i = 0; i < {nc}; ++i) s->cr_z[i] = x;
        s->cr_started = 1;
        s->cr_prev = x;
        return x;
    }}
    {{
        real v = y - PC_YOFF;
        for (i = 0; i < {nc}; ++i) {{
            s->cr_z[i] = CR_A[i] * s->cr_z[i] + (1 - CR_A[i]) * s->cr_prev;
            v -= CR_C[i] * s->cr_z[i];
        }}
        for (i = 0; i < {n}; ++i) {{
            real lo = v - PC_RI[i], hi = v + PC_RI[i];
            real f = s->pc_st[i];
            f = f > lo ? f : lo;
            f = f < hi ? f : hi;
            s->pc_st[i] = f;
            acc += f * PC_WI[i];
        }}
    }}
    x = acc + PC_XOFF;
    s->cr_prev = x;
    return x;
}}"""
    )
    p.notes.append(f"inverse PI with creep: {n} play operators, {nc} creep lags")
    return p


def _pi(m: Any, dt: float, lit: Lit) -> Part:
    if m.creep is not None:
        p = _pi_creep_inverse(m, dt, lit)
    else:
        inv = m.inverse()
        p = _play_inverse("pinv", inv, lit, "analytic inverse PI (Krejci-Kuhnen)")
        p.notes.append(f"inverse PI: {inv.thresholds.size} play operators")
    p.funcs.append(
        "static real ff_eval(piezoid_ctl_state *s, real r)\n{\n    return pinv_step(s, r);\n}"
    )
    return p


def _mpi(m: Any, dt: float, lit: Lit) -> Part:
    from piezoid.hysteresis.mpi import _slopes_to_weights

    h = m.hysteresis
    if h.creep is not None:
        p = _pi_creep_inverse(h, dt, lit)
    else:
        p = _play_inverse("pinv", h.inverse(), lit, "inverse of the play part H")
    ws = _slopes_to_weights(m.dz_slopes)
    d = m.dz_thresholds
    nd = d.size
    p.consts += [lit.array("DZ_D", d), lit.array("DZ_W", ws), lit.const("DZ_ZMIN", m.output_min)]
    p.funcs.append(
        f"""/* modified PI inverse: x = H^-1[S'[z - z_min]], S'[v] = sum ws'_j S_d'_j[v],
   S_d[v] = max(v - d, 0) (S_0 the identity), {nd} dead zones */
static real ff_eval(piezoid_ctl_state *s, real r)
{{
    int j;
    real z = r - DZ_ZMIN;
    real acc = 0;
    for (j = 0; j < {nd}; ++j) {{
        real v = DZ_D[j] == 0 ? z : (z - DZ_D[j] > 0 ? z - DZ_D[j] : 0);
        acc += v * DZ_W[j];
    }}
    return pinv_step(s, acc);
}}"""
    )
    p.notes.append(f"inverse modified PI: {h.thresholds.size} play operators, {nd} dead zones")
    return p


def _rdpi(m: Any, dt: float, lit: Lit) -> Part:
    n = m.thresholds.size
    p = Part() if m.creep is None else _creep_bank(m.creep, dt, lit)
    p.consts += [
        lit.array("RD_R", m.thresholds),
        lit.array("RD_D", m.d),
        lit.array("RD_Y0", m.initial_state),
        lit.const("RD_C0", m.c0),
        lit.const("RD_C1", m.c1),
        lit.const("RD_C2", m.c2),
        lit.const("RD_C3", m.c3),
        lit.const("RD_C4", m.c4),
        lit.const("RD_DT", dt),
    ]
    p.fields += [f"real rd_st[{n}];", "real rd_prev;", "int rd_started;"]
    p.reset += [
        f"for (i = 0; i < {n}; ++i) s->rd_st[i] = RD_Y0[i];",
        "s->rd_prev = 0;",
        "s->rd_started = 0;",
    ]
    fabs = "fabsf" if lit.single else "fabs"
    clamp = creep = ""
    clamp_note = creep_note = ""
    if m.max_rate is not None:
        p.consts.append(lit.const("RD_MAXRATE", m.max_rate))
        clamp = "    rate = rate < RD_MAXRATE ? rate : RD_MAXRATE;\n"
        clamp_note = (
            "\n   |x'| clamped to the rate range the model was identified on, RD_MAXRATE [um/s],"
        )
    if m.creep is not None:
        nc = len(m.creep.weights)
        # lags of the reference at rest at its first sample, one sample delay
        creep = (
            f"    for (i = 0; i < {nc}; ++i) {{\n"
            "        s->cr_z[i] = started ? CR_A[i] * s->cr_z[i] + (1 - CR_A[i]) * prev : x;\n"
            "        cr += CR_C[i] * s->cr_z[i];\n"
            "    }\n"
        )
        creep_note = f"\n   plus creep sum c_j z_j[x] of {nc} first-order lags of x,"
    p.funcs.append(
        f"""/* rate-dependent PI inverse (Zhu et al., Actuators 2024): rate |x'| from successive
   references, F = max(x - c3|x'| - r, min(x + c4|x'| + r, F)),{clamp_note}
   u = c1 x^3 + c2 x + sum d_i F_i + c0;{creep_note} {n} operators */
static real ff_eval(piezoid_ctl_state *s, real x)
{{
    int i;
    int started = s->rd_started;
    real prev = s->rd_prev;
    real rate = started ? {fabs}(x - prev) / RD_DT : 0;
    real acc = 0, out;
{"    real cr = 0;" + chr(10) if m.creep is not None else ""}{clamp}    s->rd_started = 1;
    s->rd_prev = x;
    for (i = 0; i < {n}; ++i) {{
        real lo = x - RD_C3 * rate - RD_R[i];
        real hi = x + RD_C4 * rate + RD_R[i];
        real v = s->rd_st[i];
        v = v > lo ? v : lo;
        v = v < hi ? v : hi;
        s->rd_st[i] = v;
        acc += v * RD_D[i];
    }}
    out = RD_C1 * (x * x * x) + RD_C2 * x + acc + RD_C0;
{creep}    return {"out + cr" if m.creep is not None else "out"};
}}"""
    )
    rate_note = "" if m.max_rate is None else f", |x'| <= {m.max_rate:.6g} um/s"
    p.notes.append(f"inverse rate-dependent PI: {n} operators, rate over {dt:.17g} s{rate_note}")
    return p


def _tdnn(m: Any, lit: Lit) -> Part:
    nd = m.delays + 1
    nm = m.memory_thresholds.size
    hidden, inputs = m.w1.shape
    tanh = "tanhf" if lit.single else "tanh"
    p = Part()
    p.consts += [
        lit.matrix("NN_W1", m.w1),
        lit.array("NN_B1", m.b1),
        lit.array("NN_W2", m.w2),
        lit.const("NN_B2", m.b2),
        lit.const("NN_XLO", m.x_range[0]),
        lit.const("NN_XHI", m.x_range[1]),
        lit.const("NN_YLO", m.y_range[0]),
        lit.const("NN_YHI", m.y_range[1]),
    ]
    p.fields += [f"real nn_buf[{nd}];", "int nn_started;"]
    p.reset += [f"for (i = 0; i < {nd}; ++i) s->nn_buf[i] = 0;", "s->nn_started = 0;"]
    mem_init = mem_step = ""
    mem_note = f" and {nm} play-operator memories" if nm else ""
    if nm:
        p.consts.append(lit.array("NN_MR", m.memory_thresholds))
        p.fields.append(f"real nn_mem[{nm}];")
        p.reset.append(f"for (i = 0; i < {nm}; ++i) s->nn_mem[i] = 0;")
        mem_init = f"        for (i = 0; i < {nm}; ++i) s->nn_mem[i] = xs;\n"
        mem_step = (
            f"    for (i = 0; i < {nm}; ++i) {{\n"
            f"        real lo = xs - NN_MR[i], hi = xs + NN_MR[i];\n"
            f"        real v = s->nn_mem[i];\n"
            f"        v = v > lo ? v : lo;\n"
            f"        v = v < hi ? v : hi;\n"
            f"        s->nn_mem[i] = v;\n"
            f"        z[{nd} + i] = v;\n"
            f"    }}\n"
        )
    p.funcs.append(
        f"""/* TDNN inverse (forward pass): inputs scaled to [-1, 1] as mapminmax, a delay line of
   {nd} samples{mem_note}, {hidden} tanh neurons, linear output */
static real ff_eval(piezoid_ctl_state *s, real x)
{{
    int i, j;
    real xs = 2 * (x - NN_XLO) / (NN_XHI - NN_XLO) - 1;
    real z[{inputs}];
    real out = 0;
    if (!s->nn_started) {{
        s->nn_started = 1;
        for (i = 0; i < {nd}; ++i) s->nn_buf[i] = xs;
{mem_init}    }}
    for (i = {nd} - 1; i > 0; --i) s->nn_buf[i] = s->nn_buf[i - 1];
    s->nn_buf[0] = xs;
    for (i = 0; i < {nd}; ++i) z[i] = s->nn_buf[i];
{mem_step}    for (j = 0; j < {hidden}; ++j) {{
        real a = 0;
        for (i = 0; i < {inputs}; ++i) a += NN_W1[j][i] * z[i];
        out += {tanh}(a + NN_B1[j]) * NN_W2[j];
    }}
    return (out + NN_B2 + 1) * (real)0.5 * (NN_YHI - NN_YLO) + NN_YLO;
}}"""
    )
    p.notes.append(f"inverse TDNN: {m.delays} delays, {nm} memory operators, {hidden} tanh neurons")
    return p


def inverse_part(doc: dict[str, Any], dt: float, lit: Lit) -> Part:
    """The inverse-hysteresis feedforward ``ff_eval(s, r_um) -> V`` (not clipped)."""
    from piezoid.export.reference import inverse_model

    name, m = inverse_model(doc)
    if name in KNOWN_PARAMS:
        params = doc["params"]
        if name == "mpi":
            _refuse_unknown(params.get("play", {}), KNOWN_PARAMS["pi"], "the mpi model's play part")
        _refuse_unknown(params, KNOWN_PARAMS[name], f"the {name} hysteresis model")
    if name == "pi":
        return _pi(m, dt, lit)
    if name == "mpi":
        return _mpi(m, dt, lit)
    if name == "rdpi":
        return _rdpi(m, dt, lit)
    if name == "tdnn":
        return _tdnn(m, lit)
    raise ParameterError(f"no C form for a {name} hysteresis model")
