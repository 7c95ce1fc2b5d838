"""Reading and validating logs."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from conftest import shared_path
from numpy.testing import assert_allclose

from piezoid.data import canonical_columns, detect_columns, read_log, summarize_log, write_log
from piezoid.errors import DataError

EXACT = {"rtol": 0, "atol": 1e-12}  # values parsed from short decimal strings


def _table(n: int = 50, sep: str = ",", header: str = "t,u,y", dec: str = ".") -> str:
    lines = [header.replace(",", sep)]
    for k in range(n):
        row = [f"{k * 0.0002:.4f}", f"{10 + np.sin(k / 5):.6f}", f"{3 * np.sin(k / 5 - 0.2):.6f}"]
        lines.append(sep.join(v.replace(".", dec) for v in row))
    return "\n".join(lines) + "\n"


def test_basic_log_and_sha(write_csv):
    p = write_csv("a.csv", _table())
    log = read_log(p)
    assert log.n == 50
    assert_allclose(log.dt, 2e-4, rtol=1e-12, atol=0)  # printed to 4 decimals, mean period
    assert log.u.shape == (50,) and log.y.shape == (50,)
    assert log.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()
    assert log.columns == {"time": "t", "input": "u", "output": "y", "frequency": None}
    assert_allclose(log.u[3], 10 + np.sin(3 / 5), **{"rtol": 0, "atol": 1e-6})


@pytest.mark.parametrize(
    ("sep", "dec"),
    [(",", "."), (";", "."), ("\t", "."), (";", ",")],
)
def test_delimiters_and_decimal_comma(write_csv, sep, dec):
    ref = read_log(write_csv("ref.csv", _table()))
    log = read_log(write_csv("x.csv", _table(sep=sep, dec=dec)))
    assert_allclose(log.u, ref.u, **EXACT)
    assert_allclose(log.y, ref.y, **EXACT)


def test_bom_comments_blank_lines(write_csv):
    text = "# made by a bench\n\n" + _table().replace("\n", "\n# mid comment\n", 1)
    p = write_csv("b.csv", text, encoding="utf-8-sig")
    assert p.read_bytes().startswith(b"\xef\xbb\xbf")
    log = read_log(p)
    assert log.n == 50


def test_unit_suffixes_and_names(write_csv):
    log = read_log(write_csv("c.csv", _table(header="time [ms],voltage_V,disp (µm)")))
    assert log.columns["input"] == "voltage_V"
    assert log.units == {"time": "s", "input": "V", "output": "um", "frequency": "Hz"}
    # the time column was in ms: 0.0002 ms steps become 2e-7 s
    assert_allclose(log.dt, 2e-7, rtol=1e-9, atol=0)


def test_no_time_column_needs_fs(write_csv):
    text = "u,y\n" + "".join(f"{1 + k % 7},{k % 5}\n" for k in range(40))
    p = write_csv("d.csv", text)
    with pytest.raises(DataError, match="no time column found"):
        read_log(p)
    log = read_log(p, fs=1000.0)
    assert_allclose(log.t[:3], [0, 1e-3, 2e-3], **EXACT)


def test_multichannel_and_frequency_column(write_csv):
    rows = ["t_s,u_PEA1_V,u_PEA2_V,y_PEA1_um,y_PEA2_um,frequency_hz"]
    for k in range(30):
        rows.append(f"{k / 1000},{k % 4},{k % 3},{k % 5},{k % 6},{10 if k < 15 else 20}")
    log = read_log(write_csv("m.csv", "\n".join(rows)))
    assert log.channels == ("PEA1", "PEA2")
    assert log.u.shape == (30, 2) and log.y.shape == (30, 2)
    assert log.frequency_hz is not None and set(log.frequency_hz) == {10.0, 20.0}
    one = log.channel("PEA2")
    assert_allclose(one.y, [k % 6 for k in range(30)], **EXACT)
    assert one.columns["output"] == "y_PEA2_um"
    with pytest.raises(DataError, match="no channel 'PEA9'; channels are PEA1, PEA2"):
        log.channel("PEA9")


def test_shared_input_several_outputs(write_csv):
    rows = ["t,u,y1,y2,y3"] + [f"{k / 100},{k % 9},{k},{2 * k},{3 * k}" for k in range(20)]
    log = read_log(write_csv("s.csv", "\n".join(rows)))
    assert log.u.shape == (20,) and log.y.shape == (20, 3)
    assert log.channels == ("1", "2", "3")


def test_explicit_columns_override(write_csv):
    rows = ["t,a,b,c"] + [f"{k / 100},{k % 9},{k},{2 * k}" for k in range(20)]
    p = write_csv("e.csv", "\n".join(rows))
    with pytest.raises(DataError, match="no input column found"):
        read_log(p)
    log = read_log(p, input_col="a", output_col=("b", "c"))
    assert log.y.shape == (20, 2)


def test_mismatched_channel_counts():
    with pytest.raises(DataError, match=r"channel 3 has an output column \(y3\) but no input"):
        detect_columns(["t", "u1", "u2", "y1", "y2", "y3"])


def test_jitter_rejected_then_resampled(write_csv):
    t = np.arange(100) * 1e-3
    t[50:] += 0.3e-3  # one period 30 % long
    text = "t,u,y\n" + "".join(f"{a:.6f},{np.sin(a * 40):.6f},{a:.6f}\n" for a in t)
    p = write_csv("j.csv", text)
    with pytest.raises(DataError, match=r"rows 50-51: sample period varies by 30 %"):
        read_log(p)
    log = read_log(p, allow_jitter=True)
    assert log.resampled
    assert_allclose(np.diff(log.t), 1e-3, rtol=0, atol=1e-12)
    # y = t is linear, so linear interpolation reproduces it exactly on the new grid
    assert_allclose(log.y, log.t, rtol=0, atol=2e-6)


def test_write_log_roundtrip(tmp_path):
    cols = {"t_s": np.arange(20) / 100, "u_V": np.arange(20) % 7 + 0.5, "y_um": np.arange(20) * 0.1}
    fmt = dict.fromkeys(cols, "%.10g")
    p = tmp_path / "w.csv"
    write_log(p, cols, fmt, comments=["hello"])
    assert p.read_text().startswith("# hello\nt_s,u_V,y_um\n")
    log = read_log(p)
    assert_allclose(log.u, cols["u_V"], **EXACT)
    cols2, _ = canonical_columns(log)
    assert list(cols2) == ["t_s", "u_V", "y_um"]
    s = summarize_log(log)
    assert s["n"] == 20 and s["signals"]["u_V"]["max"] == 6.5


def test_real_measured_log_reads():
    p = shared_path("data", "real", "smarthys-piezo-150V-1Hz", "piezo_150V_1Hz.csv")
    log = read_log(p)
    assert log.n == 50001
    assert log.columns["input"] == "voltage_V" and log.columns["output"] == "displacement_um"
    # README: ±150 V drive, displacement about ±19.7 µm, 5 kHz
    assert_allclose(log.u.max(), 150, rtol=0.01, atol=0)
    assert_allclose(log.fs, 5000, rtol=1e-3, atol=0)
    assert 18 < log.y.max() < 21


def test_log_from_arrays_matches_a_read_log(tmp_path):
    import numpy as np

    from piezoid.data import Log

    u = np.linspace(0.0, 150.0, 200)
    y = 0.5 * u
    p = tmp_path / "a.csv"
    t = np.arange(u.size) * 1e-3
    np.savetxt(p, np.c_[t, u, y], delimiter=",", header="t,u,y", comments="", fmt="%.17g")
    read = read_log(p)
    made = Log.from_arrays(u, y, 1e-3, source="a.csv")
    # same samples, period and roles as the reader gives (exact: printed with 17 digits)
    np.testing.assert_allclose(made.t, read.t, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(made.u, read.u)
    np.testing.assert_array_equal(made.y, read.y)
    assert made.dt == pytest.approx(read.dt, rel=1e-9, abs=0) and made.units == read.units
    with pytest.raises(ValueError, match="dt must be > 0"):
        Log.from_arrays(u, y, 0.0)
