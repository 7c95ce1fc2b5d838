"""One BLAS thread inside single_threaded_blas(), the old count restored after."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid._blas import _setters, single_threaded_blas


def test_thread_count_set_and_restored(monkeypatch):
    monkeypatch.delenv("PIEZOID_BLAS_THREADS", raising=False)
    np.ones(3) @ np.ones(3)  # BLAS loaded
    setters = _setters()
    if not setters:
        pytest.skip("no OpenBLAS with openblas_set_num_threads_local in this process")
    fn = setters[0]
    before = fn(3)  # the setter returns the previous count: probe with a known value
    try:
        with single_threaded_blas():
            inside = fn(1)
        after = fn(3)
    finally:
        fn(before)
    assert inside == 1 and after == 3


def test_configure_threads_defaults_to_one_and_respects_the_user():
    from piezoid._blas import THREAD_VARS, configure_threads

    env = {"OMP_NUM_THREADS": "4"}
    configure_threads(env)
    assert env["OPENBLAS_NUM_THREADS"] == "1" and env["OMP_NUM_THREADS"] == "4"
    env = {"PIEZOID_BLAS_THREADS": "2", "OPENBLAS_NUM_THREADS": "8"}
    configure_threads(env)
    assert all(env[v] == "2" for v in THREAD_VARS)
    env = {"PIEZOID_BLAS_THREADS": "keep"}
    configure_threads(env)
    assert not any(v in env for v in THREAD_VARS)


def test_command_line_runs_numpy_with_one_blas_thread():
    # the entry point sizes the pools before numpy loads: OpenBLAS reports one thread
    import os
    import subprocess
    import sys

    probe = (
        "import sys\n"
        "from piezoid.cli import main as m\n"
        "m.cli = lambda **kw: None\n"
        "m.main()\n"
        "import numpy as np, ctypes\n"
        "from piezoid._blas import _candidates\n"
        "np.ones(3) @ np.ones(3)\n"
        "lib = ctypes.CDLL(_candidates()[0])\n"
        "print(lib.openblas_set_num_threads_local(1))  # returns the count before\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    env.pop("PIEZOID_BLAS_THREADS", None)
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env)
    if r.returncode != 0:
        pytest.skip(f"no OpenBLAS to ask in this numpy: {r.stderr.strip()[-200:]}")
    assert r.stdout.split()[-1] == "1"
    env["PIEZOID_BLAS_THREADS"] = "2"
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env)
    assert r.stdout.split()[-1] == "2"
