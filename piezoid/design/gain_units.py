"""Units of each design method's gains, and which entries of ``gains`` are not gains.

A ``controller`` artifact stores its gains under the papers' symbols. A few entries of
that mapping are not gains a user tunes: a figure of merit of the design (PID's
``iae_step``) or a constant of the design model (backstepping's ``m_over_kd``). The
Python API (:class:`piezoid.results.Design`) keeps those apart and gives every gain its
unit. The plant maps the drive u [V] to the displacement y [µm]; s is in rad/s.
"""

from __future__ import annotations

__all__ = ["DESIGN_CONSTANTS", "DESIGN_METRICS", "gain_unit"]

_PID = {
    "kp": "V/um",
    "ki": "V/(um s)",
    "kd": "V s/um",
    "kb": "1/s",  # back-calculation: the integrator is corrected by kb (u_sat - u) / ki
    "tau_f": "s",
    "kf": "V s/um",  # velocity feedforward of the type-1 PID
    "ka": "V s^2/um",  # acceleration feedforward of the type-1 PID
}

# second-order sliding surface S = e' + 2 lam e + lam^2 int(e): S in um/s, the switch adds
# eta to the reference's acceleration; the first-order law (S = e + lam int(e)) has
# S in um and eta in um/s (see piezoid.design.laws)
_SMC_SECOND = {
    "lam": "rad/s",
    "eta": "um/s^2",
    "phi": "um/s",
    "tau": "s",
    "ki": "V/(um s)",
    "omega_o": "rad/s",
}
_SMC_FIRST = {**_SMC_SECOND, "eta": "um/s", "phi": "um"}

_UNITS: dict[str, dict[str, str]] = {
    "pavpf": {
        "lambda2": "V/um",
        "lambda1": "V/(um s)",
        "lambda0": "V/(um s^2)",
        "two_xi_omega_d": "rad/s",
        "omega_d2": "rad^2/s^2",
        "xi_d": "1",
        "omega_d": "rad/s",
        "kt": "V/(um s)",
        "omega_b": "rad/s",
    },
    "pvpf": {
        "gamma2": "V/(um s)",
        "gamma1": "V/(um s^2)",
        "two_xi_omega_v": "rad/s",
        "omega_v2": "rad^2/s^2",
        "xi_v": "1",
        "omega_v": "rad/s",
        "kv": "V/(um s)",
        "omega_b": "rad/s",
    },
    "pid": _PID,
    "multirate": {**_PID, "N": "1"},  # N: control samples per reference sample
    "rc": {
        "N": "samples",  # the reference period in samples
        "m1": "samples",  # phase lead of the learning filter
        "m2": "samples",
        "alpha": "1",
        "kR": "1",
        "q_order": "1",
    },
    "smc": _SMC_SECOND,
    # Han's tracking differentiator: acceleration bound a, velocity bound, step h
    "fhan": {"a": "um/s^2", "v_max": "um/s", "h": "s"},
    "backstepping": {
        "k1": "1/s",
        "k2": "1/s",
        "ki": "1/s^2",
        "beta": "um/s^2",
        "omega_o": "rad/s",
    },
}

#: Entries of ``gains`` that are figures of merit of the design, with their units.
DESIGN_METRICS: dict[str, dict[str, str]] = {"pid": {"iae_step": "um s"}}

#: Entries of ``gains`` that are constants of the design model, with their units.
DESIGN_CONSTANTS: dict[str, dict[str, str]] = {"backstepping": {"m_over_kd": "V s^2/um"}}


def gain_unit(method: str, name: str, *, second_order: bool = True) -> str:
    """The unit of gain ``name`` of design ``method`` ("" when piezoid does not know it).

    Parameters
    ----------
    method : str
        The design method (``pavpf``, ``pid``, ...).
    name : str
        The gain's symbol as stored in the artifact.
    second_order : bool
        For ``smc``: the law on the second-order model (True) or the first-order one.
    """
    table = _SMC_FIRST if method == "smc" and not second_order else _UNITS.get(method, {})
    return table.get(name, "")
