"""What every controller design returns, and the checks they share.

A design holds its gains (named by the paper's symbols), its linear blocks as
continuous transfer functions (s in rad/s), the loop they form, and is analysed by
:func:`analyse`: closed-loop poles, -3 dB bandwidth and margins for the model it was
derived from and for the full identified plant, and a discretisation at the sample
period (Tustin by default) as difference-equation coefficients.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from piezoid.errors import ParameterError

__all__ = ["Design", "analyse", "closed_loop", "discretise", "loop_gain"]

#: Loop structures: how the blocks combine with the plant G.
#:   unity:     u = C (r - y)                      -> y/r = GC / (1 + GC)
#:   damping:   u = Ct (r - y) + Cd y              -> y/r = G Ct / (1 + G (Ct - Cd))
#:   filtered:  u = C (r - H y), H the sensor filter -> y/r = GC / (1 + GCH)
LOOPS = ("unity", "damping", "filtered")


@dataclass(frozen=True)
class Design:
    """A controller design.

    Attributes
    ----------
    method : str
    gains : dict
        Gains named by the paper's symbols (``lambda2``, ``kt``, ``kp`` ...).
    blocks : dict
        Block name to (num, den), descending powers of s; the linear part of the law.
        For the ``damping`` loop the first block is the damping controller, the
        second the tracking controller.
    loop : {"unity", "damping", "none"}
        How the blocks close the loop (``none``: a feedforward or a trajectory generator).
    model : (num, den)
        The (reduced) model the gains came from.
    notes : list of str
    extra : dict
        Method-specific results (e.g. the RC stability bound).
    """

    method: str
    gains: dict[str, float]
    blocks: dict[str, tuple[list[float], list[float]]]
    loop: str
    model: tuple[list[float], list[float]]
    notes: list[str] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)


def _tf(num, den):
    import control

    return control.tf([float(v) for v in num], [float(v) for v in den])


def closed_loop(design: Design, plant: tuple[list[float], list[float]]) -> Any:
    """Reference-to-output closed loop of a design around a plant (control.TransferFunction)."""
    g = _tf(*plant)
    if design.loop == "unity":
        c = _tf(*design.blocks["C"])
        return (g * c).feedback(1)
    if design.loop == "damping":
        cd, ct = _damping_blocks(design)
        return _damping_cl(g, ct, cd)
    if design.loop == "filtered":
        (nc, dc), (nh, dh) = design.blocks["C"], design.blocks["H"]
        ng, dg = plant
        fwd = np.polymul(np.polymul(ng, nc), dh)
        char = np.polyadd(np.polymul(np.polymul(dg, dc), dh), np.polymul(np.polymul(ng, nc), nh))
        return _tf(fwd, char)
    raise ParameterError(f"design {design.method} has no linear feedback loop")


def _damping_blocks(design: Design) -> tuple[Any, Any]:
    """(damping block, tracking block): the first and second entries of ``blocks``."""
    (cd_name, ct_name) = list(design.blocks)[:2]
    return _tf(*design.blocks[cd_name]), _tf(*design.blocks[ct_name])


def _damping_cl(g, ct, cd):
    import control

    loop = control.minreal(g * (ct - cd), verbose=False)
    return control.minreal(g * ct / (1 + loop), verbose=False)


def loop_gain(design: Design, plant: tuple[list[float], list[float]]) -> Any:
    """Loop transfer function broken at the plant input."""
    g = _tf(*plant)
    if design.loop == "unity":
        return g * _tf(*design.blocks["C"])
    if design.loop == "filtered":
        return g * _tf(*design.blocks["C"]) * _tf(*design.blocks["H"])
    cd, ct = _damping_blocks(design)
    return g * (ct - cd)


def _poles(sys) -> np.ndarray:
    return np.asarray(sys.poles(), dtype=complex)


def discrete_stable(
    design: Design,
    plant: tuple[list[float], list[float]],
    ts: float,
    method: str,
    delay_s: float = 0.0,
) -> bool:
    """Whether the sampled loop (plant by ZOH, blocks by ``method``) has all poles in |z| < 1.

    A plant dead time ``delay_s`` [s] is sampled exactly: whole samples plus the
    fractional part (:mod:`piezoid.plant.delay`).
    """
    import control

    if delay_s:
        from piezoid.plant.delay import sampled_delayed_tf

        g = sampled_delayed_tf(*plant, ts, delay_s)
    else:
        g = control.sample_system(_tf(*plant), ts, method="zoh")

    def blk(name: str) -> Any:
        return control.sample_system(_tf(*design.blocks[name]), ts, method=method)

    if design.loop == "unity":
        loop = g * blk("C")
    elif design.loop == "filtered":
        loop = g * blk("C") * blk("H")
    else:
        cd_name, ct_name = list(design.blocks)[:2]
        loop = g * (blk(ct_name) - blk(cd_name))
    num = np.atleast_1d(np.squeeze(loop.num[0][0]))
    den = np.atleast_1d(np.squeeze(loop.den[0][0]))
    char = np.polyadd(den, num)
    return bool(np.all(np.abs(np.roots(char)) < 1))


#: Padé order standing in for a plant dead time in the continuous-time figures.
PADE_ORDER = 6


def with_pade(plant: tuple[list[float], list[float]], delay_s: float) -> tuple[list, list]:
    """``num/den · e^(-sτ)`` with the delay replaced by its order-:data:`PADE_ORDER` Padé form."""
    if not delay_s:
        return plant
    import control

    pn, pd = control.pade(delay_s, PADE_ORDER)
    return (
        np.polymul(plant[0], pn).tolist(),
        np.polymul(plant[1], pd).tolist(),
    )


def _figures(design: Design, plant: tuple[list[float], list[float]]) -> dict[str, Any]:
    import control

    cl = closed_loop(design, plant)
    poles = _poles(cl)
    stable = bool(np.all(poles.real < 0))
    out: dict[str, Any] = {
        "closed_loop_poles": [{"re": p.real, "im": p.imag} for p in poles],
        "stable": stable,
    }
    if stable:
        bw = float(control.bandwidth(cl))
        out["bandwidth_hz"] = bw / (2 * np.pi) if np.isfinite(bw) else None
    else:
        out["bandwidth_hz"] = None
    gm, pm, _, _ = control.margin(loop_gain(design, plant))
    out["gain_margin_db"] = float(20 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else None
    out["phase_margin_deg"] = float(pm) if np.isfinite(pm) else None
    return out


def discretise(
    blocks: dict[str, tuple[list[float], list[float]]], ts: float, method: str = "tustin"
) -> dict[str, dict[str, list[float]]]:
    """Each block as ``b``, ``a`` coefficients in powers of z^-1 (a[0] = 1).

    ``y[k] = (Σ b_i e[k-i] - Σ_{i>=1} a_i y[k-i])``: what a real-time target runs.
    """
    import control

    if not (np.isfinite(ts) and ts > 0):
        raise ParameterError(f"sample period must be positive, got {ts}")
    if method not in ("tustin", "zoh"):
        raise ParameterError(f"discretisation must be tustin or zoh, got {method!r}")
    out = {}
    for name, (num, den) in blocks.items():
        d = control.sample_system(_tf(num, den), ts, method=method)
        b = np.atleast_1d(np.squeeze(d.num[0][0])).astype(float)
        a = np.atleast_1d(np.squeeze(d.den[0][0])).astype(float)
        b = np.concatenate([np.zeros(a.size - b.size), b])
        out[name] = {"b": (b / a[0]).tolist(), "a": (a / a[0]).tolist()}
    return out


def analyse(
    design: Design,
    full_plant: tuple[list[float], list[float]],
    ts: float,
    *,
    method: str = "tustin",
    delay_s: float = 0.0,
) -> dict[str, Any]:
    """Predicted figures on the design model and on the full plant, plus the discretisation.

    A plant dead time ``delay_s`` [s] enters the full-plant figures: by an order-6 Padé
    approximant for the continuous poles, bandwidth and margins (approximate), exactly
    for the sampled-loop stability.
    """
    out: dict[str, Any] = {"discrete": {"ts": ts, "method": method, "blocks": {}}}
    if design.blocks:
        out["discrete"]["blocks"] = discretise(design.blocks, ts, method)
    if design.loop in LOOPS:
        out["predicted_model"] = _figures(design, design.model)
        out["predicted_full"] = _figures(design, with_pade(full_plant, delay_s))
        out["predicted_full"]["stable_sampled"] = discrete_stable(
            design, full_plant, ts, method, delay_s
        )
        if delay_s:
            out["predicted_full"]["delay_s"] = delay_s
            out.setdefault("notes", []).append(
                f"full-plant figures include the {1e6 * delay_s:.4g} µs dead time (continuous: "
                f"order-{PADE_ORDER} Padé, approximate; sampled stability: exact)"
            )
        bw = out["predicted_full"].get("bandwidth_hz")
        if bw is not None and bw > 0.1 / ts:
            out.setdefault("warnings", []).append(
                f"closed-loop bandwidth {bw:.4g} Hz exceeds a tenth of the sample rate "
                f"({0.1 / ts:.4g} Hz): the sample period is too slow for this design"
            )
    return out
