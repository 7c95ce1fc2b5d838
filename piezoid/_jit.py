"""Whether the compiled closed-loop kernels are used, and loading them.

The closed loops (validation, the designs' tuning runs, the virtual stage) step a plant,
a control law and a hysteresis model sample by sample. :mod:`piezoid.kernels` holds the
same steps compiled by numba (``cache=True``: compiled once per machine, then loaded);
the plain-Python laws stay the reference and serve any law or model that brings no
kernel (a plug-in). This module is cheap to import (no numpy, no numba).

``PIEZOID_JIT=0`` forces the Python path (the benchmarks' baseline); without numba
installed the Python path is used too. numba keeps its cache beside the package when it
can write there; where it cannot (an installed, read-only package), and no
``NUMBA_CACHE_DIR`` is set, the cache goes to ``$XDG_CACHE_HOME/piezoid/numba`` (default
``~/.cache``), or to the temporary directory when that is not writable either.
"""

from __future__ import annotations

import os
import tempfile
from functools import lru_cache
from pathlib import Path
from types import ModuleType

__all__ = ["cache_dir_for", "enabled", "kernels"]

#: Environment variable that turns the compiled kernels off ("0") or on (anything else).
ENV = "PIEZOID_JIT"


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=path, prefix=".probe", delete=True)
        probe.close()
    except OSError:
        return False
    return True


def cache_dir_for(package_dir: Path, env: dict[str, str] | None = None) -> str | None:
    """The ``NUMBA_CACHE_DIR`` to set, or None to leave numba's default (beside the package).

    None when the variable is already set or ``package_dir/__pycache__`` is writable;
    else the user cache directory, or the temporary directory as the last resort.
    """
    env = os.environ if env is None else env
    if env.get("NUMBA_CACHE_DIR"):
        return None
    if _writable(package_dir / "__pycache__"):
        return None
    base = env.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    user = Path(base) / "piezoid" / "numba"
    if _writable(user):
        return str(user)
    return str(Path(tempfile.gettempdir()) / "piezoid-numba")


def enabled() -> bool:
    """True unless ``PIEZOID_JIT=0`` or numba cannot be imported."""
    return os.environ.get(ENV, "1").strip() != "0" and kernels() is not None


@lru_cache(maxsize=1)
def kernels() -> ModuleType | None:
    """The compiled kernels module, or None without numba."""
    # numba reads NUMBA_CACHE_DIR when it is imported: set it first
    where = cache_dir_for(Path(__file__).resolve().parent)
    if where is not None:
        os.environ["NUMBA_CACHE_DIR"] = where
    try:
        from piezoid import kernels as k
    except ImportError:  # no numba, or one that cannot load (a numpy it does not support)
        return None
    return k
