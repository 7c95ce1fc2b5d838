"""Validation: closed-loop simulation, report documents and plots.

The package is also the API function ``piezoid.validate(plant, controllers,
hysteresis=[...], stage=...)``: calling it runs :func:`piezoid.api.validate` and
returns a :class:`piezoid.results.Validation`. (A subpackage import binds the name
``piezoid.validate`` to this module, so the module itself is made callable rather
than shadowed.)
"""

from __future__ import annotations

import sys
import types
from typing import Any


class _CallableModule(types.ModuleType):
    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        from piezoid.api import validate

        return validate(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
