"""C99 source of a controller (and its inverse-hysteresis feedforward), as text.

:func:`export_c` writes one header and one source file. The interface, for the
default prefix ``piezoid``::

    typedef struct { ... } piezoid_ctl_state;     /* all state, fixed size */
    void   piezoid_ctl_reset(piezoid_ctl_state *s, double y_um, double u_v);
    double piezoid_ctl_step(piezoid_ctl_state *s, double r_um, double y_um);
    double piezoid_ff_step(piezoid_ctl_state *s, double r_um);   /* multirate only */

``piezoid_ctl_step`` is called once per feedback sample with the reference and the
measurement [µm] and returns the saturated drive [V]; with ``single=True`` every
``double`` is ``float``. ``piezoid_ctl_reset`` takes the measured position [µm] and the
drive the stage has now [V]: the first output is that drive (a bumpless start,
:mod:`piezoid.design.bumpless`). A controller that records a slew limit
(``extra.max_slew_v_per_s``) never moves the drive faster. The code follows
:class:`piezoid.export.reference.ExportedLaw`
(backward-difference reference derivatives, clipped feedforward) and uses no heap, no
recursion, no mutable globals and nothing beyond ``<math.h>``. Several actuators get
one file pair each with their own prefix (``piezoid_pea1_ctl_step`` ...).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from piezoid import __version__
from piezoid.errors import ParameterError
from piezoid.export.emit import (
    BUMPLESS,
    SAT,
    SAT_DRIVE,
    SIGN,
    Lit,
    Part,
    feedback_part,
    inverse_part,
)
from piezoid.export.reference import (
    check_exportable,
    check_periods,
    controller_period,
    controller_slew,
    controller_v_range,
    feedforward_period,
)

__all__ = ["CExport", "Source", "export_c"]

_PREFIX = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class Source:
    """Where an exported artifact came from, for the header comment.

    Attributes
    ----------
    file : str
        File name of the artifact.
    kind : str
        Artifact kind (``controller``, ``hysteresis-model``).
    name : str
        Controller method or hysteresis model name.
    sha256 : str
        SHA-256 of the artifact file's bytes.
    """

    file: str
    kind: str
    name: str
    sha256: str


@dataclass(frozen=True)
class CExport:
    """A generated file pair.

    Attributes
    ----------
    prefix : str
        Prefix of every public name (``piezoid`` or ``piezoid_<axis>``).
    header_name, source_name : str
        File names (``<prefix>_ctl.h``, ``<prefix>_ctl.c``).
    header, source : str
        File contents.
    multirate : bool
        Whether ``<prefix>_ff_step`` exists.
    """

    prefix: str
    header_name: str
    source_name: str
    header: str
    source: str
    multirate: bool


def _comment_safe(text: str) -> str:
    return text.replace("*/", "* /").replace("/*", "/ *")


def export_c(
    controller: dict[str, Any],
    hysteresis: dict[str, Any] | None = None,
    *,
    single: bool = False,
    prefix: str = "piezoid",
    sources: tuple[Source, ...] = (),
    hysteresis_where: str = "hysteresis model",
) -> CExport:
    """C99 header and source of a controller artifact's per-sample law.

    Parameters
    ----------
    controller : dict
        A loaded ``controller`` artifact (any method with a feedback law; not fhan).
    hysteresis : dict, optional
        A loaded ``hysteresis-model`` artifact with an inverse (PI, modified PI, an
        inverse RDPI or an inverse TDNN), identified at the feedforward period
        (``Ts``, or ``Ts / N`` for multirate).
    single : bool
        Single precision (``float``) throughout.
    prefix : str
        Prefix of the public names and the files; lower-case C identifier.
    sources : tuple of Source
        Provenance lines for the header.
    hysteresis_where : str
        How to name the hysteresis model in error messages (e.g. its file).

    Raises
    ------
    ParameterError
        A controller without a discrete law, a model without an inverse, differing
        sample periods, a bad prefix or a non-finite constant.
    """
    if not _PREFIX.match(prefix):
        raise ParameterError(f"prefix must be a lower-case C identifier, got {prefix!r}")
    check_exportable(controller)
    ts = controller_period(controller)
    v_range = controller_v_range(controller)
    slew = controller_slew(controller)
    method = controller["method"]
    multirate = method == "multirate"
    if multirate and slew is not None:
        raise ParameterError(
            "a slew limit is not implemented for multirate controllers (the feedforward steps "
            "between feedback samples are not slew-limited)"
        )
    lit = Lit(single)
    dbl = Lit(False)
    real = lit.real
    part = Part()
    part.consts += [
        lit.const("TS", ts),
        lit.const("VMIN", v_range[0]),
        lit.const("VMAX", v_range[1]),
    ]
    if slew is not None:
        part.consts.append(lit.const("SLEW_STEP", slew * ts))
    part.fields += ["real r_prev;", "real rdot_prev;", "int n_ref;"]
    part.fields += ["real bl_bias;", "real bl_target;", "int bl_pending;"]
    part.fields += ["real rail_lo;", "real rail_hi;", "real u_prev;"]
    part.reset += ["s->r_prev = 0;", "s->rdot_prev = 0;", "s->n_ref = 0;"]
    part.reset += ["s->bl_bias = 0;", "s->bl_target = u_v;", "s->bl_pending = 1;"]
    part.reset += ["s->rail_lo = VMIN;", "s->rail_hi = VMAX;", "s->u_prev = u_v;"]
    if method in ("smc", "backstepping"):
        part.funcs.append(SIGN)
    ff_dt = feedforward_period(controller)
    if hysteresis is not None:
        check_periods(controller, hysteresis, hysteresis_where)
        try:
            part.add(inverse_part(hysteresis, ff_dt, lit))
        except (KeyError, TypeError) as exc:
            raise ParameterError(f"{hysteresis_where}: parameters incomplete ({exc})") from None
    if multirate:
        part.fields += ["real u_ff;", "real u_fb;"]
        part.reset += ["s->u_ff = 0;", "s->u_fb = 0;"]
    try:
        part.add(
            feedback_part(controller, ts, v_range, lit, with_feedforward=hysteresis is not None)
        )
    except (KeyError, TypeError) as exc:
        raise ParameterError(f"the {method} controller lacks {exc}") from None

    # the measurement filters start at rest at y_um, after every state was zeroed
    part.reset += part.start
    state = f"{prefix}_ctl_state"
    up = prefix.upper()
    if hysteresis is None:
        ff_expr = "0"
    else:
        ff_expr = "sat(ff_eval(s, r_um))"
    u_ff = "s->u_ff" if multirate else ff_expr
    rails = ""
    if slew is not None:  # within SLEW_STEP of the last drive, inside the amplifier range
        rails = (
            "    s->rail_lo = s->u_prev - SLEW_STEP;\n"
            "    if (s->rail_lo > VMAX) s->rail_lo = VMAX;\n"
            "    if (s->rail_lo < VMIN) s->rail_lo = VMIN;\n"
            "    s->rail_hi = s->u_prev + SLEW_STEP;\n"
            "    if (s->rail_hi < VMIN) s->rail_hi = VMIN;\n"
            "    if (s->rail_hi > VMAX) s->rail_hi = VMAX;\n"
        )
    held = "        s->u_fb = u - u_ff;\n" if multirate else ""  # held between feedback samples
    ctl_tail = (
        f"{rails}    {{\n        real u = law_step(s, r_um, rdot, rddot, y_um, u_ff);\n"
        f"{held}        s->u_prev = u;\n        return u;\n    }}"
    )
    reset_i = "    int i;\n" if any(re.search(r"\bi\b", line) for line in part.reset) else ""
    uses_y = any(re.search(r"\by_um\b", line) for line in part.reset)
    funcs = [
        f"void {prefix}_ctl_reset({state} *s, {real} y_um, {real} u_v)\n{{\n{reset_i}"
        + ("" if uses_y else "    (void)y_um;\n")
        + "".join(f"    {line}\n" for line in part.reset)
        + "}",
        f"""{real} {prefix}_ctl_step({state} *s, {real} r_um, {real} y_um)
{{
    real rdot = s->n_ref >= 1 ? (r_um - s->r_prev) / TS : 0;
    real rddot = s->n_ref >= 2 ? (rdot - s->rdot_prev) / TS : 0;
    real u_ff = {u_ff};
    s->r_prev = r_um;
    s->rdot_prev = rdot;
    if (s->n_ref < 2) ++s->n_ref;
{ctl_tail}
}}""",
    ]
    if multirate:
        body = (
            "    (void)r_um;\n    s->u_ff = 0;\n"
            if hysteresis is None
            else f"    s->u_ff = {ff_expr};\n"
        )
        # bumpless start: the fast steps before the first feedback sample hold the drive
        body += "    if (s->bl_pending) s->u_fb = s->bl_target - s->u_ff;\n"
        funcs.append(
            f"{real} {prefix}_ff_step({state} *s, {real} r_um)\n{{\n{body}"
            "    return sat(s->u_ff + s->u_fb);\n}"
        )

    n_ratio = int(controller["gains"]["N"]) if multirate else 1
    lines = [
        f"{prefix}_ctl.h: generated by piezoid {__version__} export-c; do not edit.",
        "",
        f"Feedback law: {method}.",
        *[f"Source: {s.file} ({s.kind}, {s.name}, sha256 {s.sha256})" for s in sources],
        f"Sample period Ts = {ts:.17g} s ({1.0 / ts:.10g} Hz); "
        f"call {prefix}_ctl_step once per sample.",
    ]
    if multirate:
        lines += [
            f"Multirate (Zareinejad et al. 2009): the feedforward runs N = {n_ratio} times per",
            f"feedback sample (every Ts/N = {ff_dt:.17g} s), the feedback part is held over Ts.",
            f"At a feedback instant call {prefix}_ff_step(r) and then {prefix}_ctl_step(r, y) and",
            f"apply the latter; at the N - 1 fast instants between, apply {prefix}_ff_step(r),",
            "which returns sat(u_ff + u_fb held).",
        ]
    lines += [
        "Units: reference r_um and measurement y_um in micrometres, drive in volts.",
        f"Saturation: the drive is limited to {dbl(v_range[0])} .. {dbl(v_range[1])} V"
        + (
            "."
            if slew is None
            else f" and moves by at most {dbl(slew)} V/s ({dbl(slew * ts)} V per sample)."
        ),
        f"Start: {prefix}_ctl_reset(s, y_um, u_v) with the measured position and the present",
        "drive; the first output is u_v, and the law takes over from there without a jump.",
        f"Arithmetic: {real} throughout (IEEE 754 binary{32 if single else 64}).",
        "Reference derivatives (where the law uses them): backward differences of successive",
        "references, dr(k) = (r(k) - r(k-1)) / Ts, zero on the first sample (second derivative",
        "zero on the first two).",
    ]
    if hysteresis is not None:
        lines.append(
            "Feedforward: the inverse hysteresis model on the reference, clipped to the saturation"
            + (f", updated by {prefix}_ff_step." if multirate else ".")
        )
    else:
        lines.append("Feedforward: none (export with --hysteresis to include the inverse model).")
    lines += [f"Note: {n}." for n in part.notes]
    lines += ["No heap, no recursion, no mutable globals; needs only <math.h>."]
    comment = "/*\n" + "".join(f" * {_comment_safe(x)}".rstrip() + "\n" for x in lines) + " */\n"
    guard = f"{up}_CTL_H"
    proto = [
        "/* start (or restart) from the measured position y_um [um] and the drive u_v [V] the",
        "   stage has now: the first output is u_v (bumpless), the filters at rest at y_um */",
        f"void {prefix}_ctl_reset({state} *s, {real} y_um, {real} u_v);",
        "/* one feedback sample: reference and measurement [um] -> saturated drive [V] */",
        f"{real} {prefix}_ctl_step({state} *s, {real} r_um, {real} y_um);",
    ]
    if multirate:
        proto += [
            "/* one fast step at Ts/N: reference [um] -> drive [V], the feedback part held */",
            f"{real} {prefix}_ff_step({state} *s, {real} r_um);",
        ]
    defines = [
        f"#define {up}_TS_S {dbl(ts)}",
        f"#define {up}_VMIN_V {dbl(v_range[0])}",
        f"#define {up}_VMAX_V {dbl(v_range[1])}",
        f"#define {up}_FF_PER_SAMPLE {n_ratio}",
    ]
    fields = "".join(f"    {f}\n" for f in part.fields)
    header = (
        comment
        + f"#ifndef {guard}\n#define {guard}\n\n"
        + "\n".join(defines)
        + "\n\n/* all controller state, fixed size; set it with the reset function before use */\n"
        + f"typedef struct {{\n{fields}}} {state};\n\n"
        + "\n".join(proto)
        + f"\n\n#endif /* {guard} */\n"
    )
    source = (
        f"/* {prefix}_ctl.c: generated by piezoid {__version__} export-c from the sources named "
        f"in {prefix}_ctl.h; do not edit. */\n"
        f'#include <math.h>\n\n#include "{prefix}_ctl.h"\n\n'
        + "\n".join(part.consts)
        + "\n\n"
        + "\n\n".join(part.funcs)
        + "\n\n"
        + "\n\n".join(funcs)
        + "\n"
    )
    header = _types(header, real, state)
    source = _types(source, real, state)
    source = _with_helpers(source, real, state)
    return CExport(prefix, f"{prefix}_ctl.h", f"{prefix}_ctl.c", header, source, multirate)


def _with_helpers(source: str, real: str, state: str) -> str:
    """Insert the saturation and start helpers the code calls (an unused static function
    is a warning, an error under -Werror), before the first function."""
    code = re.sub(r"/\*.*?\*/", "", source, flags=re.S)
    used = [
        h
        for name, h in (("sat", SAT), ("sat_drive", SAT_DRIVE), ("bumpless", BUMPLESS))
        if re.search(rf"\b{name}\(", code)
    ]
    if not used:
        return source
    text = _types("\n\n".join(used), real, state) + "\n\n"
    first = re.search(r"^(/\*[^\n]*\n)*static (?!const)", source, flags=re.M)
    at = first.start() if first else len(source)
    return source[:at] + text + source[at:]


def _types(text: str, real: str, state: str) -> str:
    text = re.sub(r"\breal\b", real, text)
    return re.sub(r"\bpiezoid_ctl_state\b", state, text)
