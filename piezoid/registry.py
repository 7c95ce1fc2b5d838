"""The registries: hysteresis models and controller design methods, by name.

One table per family, read by the CLI's ``--model`` / ``--method`` choices, by the
artifact loaders and by the library layers that dispatch on a name. The module is
cheap to import (no numpy): every entry names its functions as ``"module:attribute"``
strings, resolved on first use by :meth:`ModelSpec.get` / :meth:`MethodSpec.get`.

Adding a model or a method is one entry here plus its own module.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

__all__ = [
    "DESIGN_METHODS",
    "EXCITATIONS",
    "HYSTERESIS_MODELS",
    "MethodSpec",
    "ModelSpec",
    "design_method_spec",
    "hysteresis_spec",
]


def _resolve(ref: str) -> Any:
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


@dataclass(frozen=True)
class ModelSpec:
    """One hysteresis model family.

    Attributes
    ----------
    name : str
        The ``model`` field of a ``hysteresis-model`` artifact and the ``--model`` choice.
    title : str
        What it is and where it comes from (CLI help).
    default_operators : int
        Play operators when none are asked for (TDNN: memory operators).
    fitter : str
        ``"module:function"`` fitting a log in one direction, called by
        :func:`piezoid.hysteresis.fitting.fit_log` as ``fitter(log, direction, options,
        info)``; it returns the predictor, the artifact ``params`` and the direction's
        input and target.
    loader : str
        ``"module:Class"`` with ``from_params(params)``, the model's artifact form.
    stepper : str
        ``"module:function"`` giving the sample-by-sample form for feedback loops.
    inverse : {"analytic", "identified"}
        ``analytic``: the forward fit is inverted in closed form, so one artifact serves
        both directions; ``identified``: the inverse is fitted on swapped data and each
        direction is its own artifact.
    min_operators : int
        Fewest operators a fit accepts (TDNN: 0 memory operators).
    inverse_smoothing : float
        Default Gaussian smoothing [samples] of the measured displacement when it is the
        model input (an identified inverse that differentiates its input: 2 for RDPI).
    creep : bool
        Whether a creep bank can be identified with the model's weights.
    """

    name: str
    title: str
    default_operators: int
    fitter: str
    loader: str
    stepper: str
    inverse: str
    min_operators: int = 1
    inverse_smoothing: float = 0.0
    creep: bool = True

    @property
    def analytic_inverse(self) -> bool:
        """True when one artifact of this model serves both directions."""
        return self.inverse == "analytic"

    def get(self, role: str) -> Any:
        """The callable behind ``fitter``, ``loader`` or ``stepper``."""
        return _resolve(getattr(self, role))


@dataclass(frozen=True)
class MethodSpec:
    """One controller design method.

    Attributes
    ----------
    name : str
        The ``method`` field of a ``controller`` artifact and the ``--method`` choice.
    title : str
        What it is and where it comes from.
    designer : str
        ``"module:function"`` taking ``(plant_doc, ts, options)`` and returning a Design.
    law : str or None
        ``"module:function"`` building the per-sample feedback law from the artifact;
        None for methods that are not a feedback law (a tracking differentiator).
    exporter : str or None
        ``"module:function"`` writing the controller for a real-time target, where one
        exists (none yet).
    """

    name: str
    title: str
    designer: str
    law: str | None
    exporter: str | None = None

    @property
    def feedback(self) -> bool:
        """True when the method closes a loop."""
        return self.law is not None

    def get(self, role: str) -> Any:
        """The callable behind ``designer``, ``law`` or ``exporter``."""
        ref = getattr(self, role)
        if ref is None:
            raise LookupError(f"the {self.name} method has no {role}")
        return _resolve(ref)


_STEP = "piezoid.hysteresis.stepper:stepper"
_FIT = "piezoid.hysteresis"
_FITTER = "piezoid.hysteresis.fitting"

#: Hysteresis models by artifact name, in the order the CLI lists them.
HYSTERESIS_MODELS: dict[str, ModelSpec] = {
    s.name: s
    for s in (
        ModelSpec(
            "pi",
            "classical Prandtl-Ishlinskii (PI + integral sliding-mode tracking paper)",
            10,
            f"{_FITTER}:fit_pi_log",
            f"{_FIT}.pi:PIModel",
            _STEP,
            "analytic",
        ),
        ModelSpec(
            "mpi",
            "modified PI with dead zones (Zareinejad et al., Proc. IMechE I 2009)",
            25,
            f"{_FITTER}:fit_mpi_log",
            f"{_FIT}.mpi:MPIModel",
            _STEP,
            "analytic",
        ),
        ModelSpec(
            "rdpi",
            "rate-dependent PI (Zhu et al., Actuators 2024)",
            10,
            f"{_FITTER}:fit_rdpi_log",
            f"{_FIT}.rdpi:RDPIModel",
            _STEP,
            "identified",
            inverse_smoothing=2.0,
        ),
        ModelSpec(
            "tdnn",
            "time-delay neural network (del Rio et al., Micromachines 2025)",
            0,
            f"{_FITTER}:fit_tdnn_log",
            f"{_FIT}.tdnn:TDNNModel",
            _STEP,
            "identified",
            min_operators=0,
            creep=False,
        ),
    )
}

_DES = "piezoid.design.api"
_LAW = "piezoid.design.laws:controller_law"

#: Controller design methods by artifact name, in the order the CLI and the pipeline use.
DESIGN_METHODS: dict[str, MethodSpec] = {
    s.name: s
    for s in (
        MethodSpec(
            "pavpf", "PAVPF damping + integral tracking (Zhu et al. 2024)", f"{_DES}:_pavpf", _LAW
        ),
        MethodSpec(
            "pvpf", "PVPF damping + integral tracking (Zhu et al. 2024)", f"{_DES}:_pvpf", _LAW
        ),
        MethodSpec("pid", "PID with back-calculation anti-windup", f"{_DES}:_pid", _LAW),
        MethodSpec("smc", "integral sliding-mode control", f"{_DES}:_smc", _LAW),
        MethodSpec(
            "backstepping",
            "backstepping law (del Rio et al., Micromachines 2025)",
            f"{_DES}:_backstepping",
            _LAW,
        ),
        MethodSpec(
            "rc",
            "repetitive control plugged into the PID (Li et al., MSSP 2019)",
            f"{_DES}:_rc",
            _LAW,
        ),
        MethodSpec(
            "fhan",
            "tracking differentiator fhan (Li et al., MSSP 2019), no feedback law",
            f"{_DES}:_fhan",
            None,
        ),
        MethodSpec(
            "multirate",
            "PID with a multirate hysteresis feedforward (Zareinejad et al. 2009)",
            f"{_DES}:_multirate",
            _LAW,
        ),
    )
}

#: Excitation signals of ``piezoid simulate`` (built by :func:`piezoid.signals.excitation`).
EXCITATIONS: tuple[str, ...] = (
    "two-tone",
    "sine",
    "triangle",
    "sawtooth",
    "minor-loop",
    "bursts",
    "stepped-sine",
    "noise",
    "steps",
)


def hysteresis_spec(name: str) -> ModelSpec:
    """The registry entry of a hysteresis model, or a ParameterError naming the choices."""
    from piezoid.errors import ParameterError

    spec = HYSTERESIS_MODELS.get(name)  # type: ignore[arg-type]
    if spec is None:
        raise ParameterError(
            f"unknown hysteresis model {name!r}; models are {', '.join(HYSTERESIS_MODELS)}"
        )
    return spec


def design_method_spec(name: str) -> MethodSpec:
    """The registry entry of a design method, or a ParameterError naming the choices."""
    from piezoid.errors import ParameterError

    spec = DESIGN_METHODS.get(name)  # type: ignore[arg-type]
    if spec is None:
        raise ParameterError(f"method must be one of {', '.join(DESIGN_METHODS)}, got {name!r}")
    return spec
