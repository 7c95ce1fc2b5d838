"""Keeping BLAS single-threaded on tall, narrow problems.

The hysteresis least squares work on n x p systems with p of 10-40: thousands of small
QR updates and matrix products. OpenBLAS splits each across its threads, and the
synchronisation costs more than the arithmetic saves; on a shared or busy machine the
threads also fight other processes (measured: an RDPI fit ran about 3x faster with one
thread on a 2-core machine). Environment variables such as ``OPENBLAS_NUM_THREADS``
only act before numpy is loaded, so this module sets the thread count of the calling
thread at run time through OpenBLAS's own ``openblas_set_num_threads_local`` (OpenBLAS
>= 0.3.27, the one numpy's wheels ship), found among the libraries the process has
loaded. Where it is not available (another BLAS, an older OpenBLAS) the context
manager does nothing.
"""

from __future__ import annotations

import ctypes
import glob
import os
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache

__all__ = ["configure_threads", "single_threaded_blas"]

#: The thread-count variables of the BLAS and OpenMP runtimes numpy and scipy may load.
THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def configure_threads(env: dict[str, str] | None = None) -> None:
    """Size the BLAS thread pools before numpy is loaded (the command line calls this).

    piezoid's linear algebra is small (a few hundred unknowns at most), where BLAS threads
    cost more in synchronisation than they save and, spinning while idle, take the other
    cores from the user. So each of :data:`THREAD_VARS` that is not set already becomes 1.
    ``PIEZOID_BLAS_THREADS=N`` sets them all to N instead; ``PIEZOID_BLAS_THREADS=keep``
    leaves them alone. Acts only on variables read when the libraries load, so it must
    run before the first numpy import.
    """
    env = os.environ if env is None else env
    want = env.get("PIEZOID_BLAS_THREADS", "").strip()
    if want == "keep":
        return
    if want:
        if not want.isdigit() or int(want) < 1:
            return  # not a count: leave the runtimes' defaults
        for name in THREAD_VARS:
            env[name] = want
        return
    for name in THREAD_VARS:
        env.setdefault(name, "1")


def _candidates() -> list[str]:
    paths: list[str] = []
    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            for line in fh:
                part = line.split()
                if len(part) >= 6 and "openblas" in os.path.basename(part[-1]).lower():
                    paths.append(part[-1])
    except OSError:
        pass
    if not paths:
        import numpy

        root = os.path.dirname(numpy.__file__)
        for pattern in ("../numpy.libs/*openblas*", ".libs/*openblas*"):
            paths += glob.glob(os.path.join(root, pattern))
    return list(dict.fromkeys(paths))


@lru_cache(maxsize=1)
def _setters() -> tuple[object, ...]:
    out = []
    for path in _candidates():
        try:
            fn = ctypes.CDLL(path).openblas_set_num_threads_local
        except (OSError, AttributeError):
            continue
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_int]
        out.append(fn)
    return tuple(out)


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the body with one BLAS thread in the calling thread; restores the count after.

    Set ``PIEZOID_BLAS_THREADS=keep`` to leave BLAS threading alone.
    """
    if os.environ.get("PIEZOID_BLAS_THREADS") == "keep":
        yield
        return
    setters = _setters()
    old = [fn(1) for fn in setters]  # type: ignore[operator]
    try:
        yield
    finally:
        for fn, n in zip(setters, old, strict=True):
            fn(n)  # type: ignore[operator]
