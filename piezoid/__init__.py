"""piezoid: models and controllers for piezoelectric actuators from CSV logs.

The Python API (``import piezoid as pz``)::

    log = pz.read_log("ident.csv")
    hyst = pz.fit_hysteresis(log, model="rdpi", direction="inverse")
    plant = pz.fit_plant(pz.read_log("stepped_sine.csv"), nb=2, na=3)
    design = pz.design_controller(plant, method="pavpf")

Importing the package is cheap on purpose: it loads nothing but this module. The API
names are resolved on first use (module ``__getattr__``), and the numeric
subpackages (``piezoid.data``, ``piezoid.hysteresis``, ...) load with them.
"""

import importlib as _importlib

__version__ = "0.1.0"

#: public name -> module that defines it
_LAZY: dict[str, str] = {
    "read_log": "piezoid.api",
    "compensate": "piezoid.api",
    "compensate_pose": "piezoid.api",
    "compare_hysteresis": "piezoid.api",
    "fit_hysteresis": "piezoid.api",
    "fit_hysteresis_all": "piezoid.api",
    "fit_plant": "piezoid.api",
    "fit_plant_all": "piezoid.api",
    "design_controller": "piezoid.api",
    "design_controller_all": "piezoid.api",
    "label_plants": "piezoid.api",
    "pipeline": "piezoid.api",
    "simulate": "piezoid.api",
    "excitation": "piezoid.api",
    "excitation_plan": "piezoid.api",
    "predict": "piezoid.api",
    "export_c": "piezoid.api",
    "info": "piezoid.api",
    "convert": "piezoid.api",
    "load": "piezoid.results",
    "HysteresisFit": "piezoid.results",
    "PlantFit": "piezoid.results",
    "Design": "piezoid.results",
    "Validation": "piezoid.results",
    "Compensation": "piezoid.results",
    "Log": "piezoid.data",
}

__all__ = ["__version__", "validate", *_LAZY]


def __getattr__(name: str) -> object:
    if name == "validate":
        # the subpackage, callable as the API function (see piezoid.validate)
        return _importlib.import_module("piezoid.validate")
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'piezoid' has no attribute {name!r}")
    value = getattr(_importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    # the public names only (not this module's own imports)
    return sorted(__all__)
