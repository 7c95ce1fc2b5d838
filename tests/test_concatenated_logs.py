"""Logs written one after the other (a repeated header line) and inputs read only once."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest
from numpy.testing import assert_allclose

from piezoid.data import read_log
from piezoid.errors import DataError
from piezoid.inputs import input_bytes

FS = 1000.0


def _part(t0: float, n: int, header: str = "t_s,u_V,y_um", comment: str = "") -> str:
    t = t0 + np.arange(n) / FS
    u = 75 + 50 * np.sin(2 * np.pi * 3 * t)
    rows = "".join(f"{a:.6f},{b:.6f},{0.5 * b:.6f}\n" for a, b in zip(t, u, strict=True))
    return comment + header + "\n" + rows


def test_repeated_header_is_an_error_naming_the_line(tmp_path):
    p = tmp_path / "two.csv"
    p.write_text(_part(0.0, 300) + _part(0.0, 200))
    with pytest.raises(DataError) as err:
        read_log(p)
    assert str(err.value) == (
        "two.csv: line 302: the header line 't_s,u_V,y_um' again after data rows: two logs "
        "written one after the other? pass --concatenated to read them as one log, or split "
        "the file"
    )


def test_repeated_header_after_comment_lines_is_found(tmp_path):
    p = tmp_path / "two.csv"
    p.write_text(_part(0.0, 300, comment="# run 1\n") + _part(0.0, 200, comment="# run 2\n"))
    with pytest.raises(DataError, match="line 304: the header line"):
        read_log(p)


def test_concatenated_restarting_time_is_shifted_on(tmp_path):
    p = tmp_path / "two.csv"
    p.write_text(_part(0.0, 300) + _part(0.0, 200))
    log = read_log(p, concatenated=True)
    assert log.n == 500
    # the second part starts one sample period after the first one ends
    assert_allclose(log.t, np.arange(500) / FS, rtol=0, atol=1e-9)  # 6-decimal file times
    assert any("part 2 (t from 0) shifted by 0.3" in w for w in log.warnings)


def test_concatenated_continuing_time_is_kept(tmp_path):
    p = tmp_path / "two.csv"
    p.write_text(_part(0.0, 300) + _part(0.3, 200))
    log = read_log(p, concatenated=True)
    assert_allclose(log.t, np.arange(500) / FS, rtol=0, atol=1e-9)
    assert not [w for w in log.warnings if "part" in w]


def test_concatenated_with_a_gap_fails_the_period_check(tmp_path):
    p = tmp_path / "two.csv"
    p.write_text(_part(0.0, 300) + _part(5.0, 200))
    with pytest.raises(DataError, match="period"):
        read_log(p, concatenated=True)


def test_three_parts(tmp_path):
    p = tmp_path / "three.csv"
    p.write_text(_part(0.0, 100) + _part(0.0, 100) + _part(0.0, 100))
    log = read_log(p, concatenated=True)
    assert_allclose(log.t, np.arange(300) / FS, rtol=0, atol=1e-9)


def test_instrument_tables_with_titles_are_not_parts(tmp_path):
    """An export whose second table has a title line: --table chooses, nothing is refused."""
    p = tmp_path / "inst.txt"
    p.write_text("Table 1\n" + _part(0.0, 100) + "\nTable 2\n" + _part(0.0, 80))
    assert read_log(p).n == 100
    assert read_log(p, table=2).n == 80


def _fifo(tmp_path, data: bytes):
    fifo = tmp_path / "in.csv"
    os.mkfifo(fifo)

    def write() -> None:
        with open(fifo, "wb") as fh:
            fh.write(data)

    t = threading.Thread(target=write, daemon=True)
    t.start()
    return fifo, t


def test_fifo_is_read_once(tmp_path):
    data = _part(0.0, 300).encode()
    fifo, writer = _fifo(tmp_path, data)
    assert input_bytes(fifo) == data
    writer.join(timeout=5)
    # a second read of the same input gets the same bytes (no second open: it would block)
    assert input_bytes(fifo) == data
    assert read_log(fifo).n == 300
