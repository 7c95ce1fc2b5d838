"""Recognising an FRF file by its header, whatever delimiter the instrument exported."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.plant.frfio import is_frf_file, read_frf

ROWS = [(10.0, 1.0, -0.1), (100.0, 0.9, -0.5), (1000.0, -0.2, -0.3)]


@pytest.mark.parametrize("sep", [",", ";", "\t"])
def test_frf_header_is_recognised_with_any_delimiter(tmp_path, sep):
    p = tmp_path / "frf.csv"
    lines = ["# exported by an analyser", sep.join(['"freq_hz"', "re", "im"])]
    lines += [sep.join(f"{v:g}" for v in row) for row in ROWS]
    p.write_text("\n".join(lines) + "\n")
    assert is_frf_file(p)
    frf = read_frf(p)
    # the values are read back as written (decimal text of short numbers: exact)
    np.testing.assert_array_equal(frf.freq_hz, [r[0] for r in ROWS])
    np.testing.assert_array_equal(frf.h, [complex(r[1], r[2]) for r in ROWS])


def test_a_log_is_not_an_frf(tmp_path):
    p = tmp_path / "log.csv"
    p.write_text("t\tu\ty\n0\t0\t0\n0.001\t1\t0.1\n")
    assert not is_frf_file(p)
