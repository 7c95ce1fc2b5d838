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
