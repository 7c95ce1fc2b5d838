"""MATLAB .mat files as logs and FRFs (scipy.io.savemat, formats 5 and 4)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from numpy.testing import assert_allclose
from scipy.io import savemat

from piezoid.cli.main import cli
from piezoid.data import read_log
from piezoid.errors import DataError
from piezoid.plant.frfio import read_frf
from piezoid.plant.invfreqs import freqresp

EXACT = {"rtol": 0, "atol": 0}  # doubles stored and read back bit for bit

N = 64
FS = 2000.0
T = np.arange(N) / FS
U = 60 + 50 * np.sin(2 * np.pi * 20 * T)
Y = 0.2 * U + 0.01 * np.cos(2 * np.pi * 20 * T)


def _save(tmp_path, name, fmt, **variables):
    p = tmp_path / name
    savemat(p, variables, format=fmt, oned_as="row")
    return p


@pytest.mark.parametrize("fmt", ["5", "4"])
def test_vectors_stored_either_way_are_one_signal(tmp_path, fmt):
    # t as a 1-D array (stored 1xN), u as 1xN, y as Nx1
    p = _save(tmp_path, "v.mat", fmt, t=T, u=U[None, :], y=Y[:, None])
    log = read_log(p)
    assert log.n == N and log.y.ndim == 1
    assert_allclose(log.u, U, **EXACT)
    assert_allclose(log.y, Y, **EXACT)
    assert_allclose(log.fs, FS, rtol=1e-12, atol=0)


@pytest.mark.parametrize("fmt", ["5", "4"])
def test_nx3_is_three_channels(tmp_path, fmt):
    y3 = np.column_stack([Y, 2 * Y, 3 * Y])
    p = _save(tmp_path, "c.mat", fmt, voltage=U, disp=y3)
    log = read_log(p, fs=FS)
    assert log.n_channels == 3 and log.channels == ("1", "2", "3")
    assert_allclose(log.y[:, 2], 3 * Y, **EXACT)
    assert_allclose(log.u, U, **EXACT)
    # a 3xN matrix is read the same way (MATLAB users store signals as rows too)
    p2 = _save(tmp_path, "r.mat", fmt, voltage=U, disp=y3.T)
    assert_allclose(read_log(p2, fs=FS).y, log.y, **EXACT)


def test_variables_chosen_by_name(tmp_path):
    p = _save(tmp_path, "n.mat", "5", time_s=T, drive=U, sensor=Y, other=np.ones(N))
    log = read_log(p, input_col="drive", output_col="sensor")
    assert log.columns["input"] == "drive" and log.columns["output"] == "sensor"
    assert_allclose(log.t, T, rtol=0, atol=1e-15)


def test_missing_variable_lists_what_the_file_has(tmp_path):
    p = _save(tmp_path, "m.mat", "5", drive=U, sensor=Y)
    with pytest.raises(DataError, match=r"it has drive \(1x64\), sensor \(1x64\)"):
        read_log(p, fs=FS)
    with pytest.raises(DataError, match=r"no variable 'volts' \(from --input-col\); it has"):
        read_log(p, fs=FS, input_col="volts", output_col="sensor")


def test_complex_signal_is_an_error(tmp_path):
    p = _save(tmp_path, "z.mat", "5", t=T, u=U + 1j * U, y=Y)
    with pytest.raises(DataError, match="variable 'u' is complex"):
        read_log(p)


def test_v73_file_says_resave(tmp_path):
    p = tmp_path / "h5.mat"
    # the text header MATLAB writes before the HDF5 data of a v7.3 file
    p.write_bytes(
        b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: x HDF5 schema 1.00 ." + bytes(440)
    )
    with pytest.raises(DataError, match=r"v7.3 \(HDF5\).*-v7"):
        read_log(p)
    q = tmp_path / "junk.mat"
    q.write_bytes(b"not a mat file at all" * 20)
    with pytest.raises(DataError, match=r"not a MATLAB \.mat file"):
        read_log(q)


def _frf_mat(tmp_path, fmt, complex_h=True):
    f = np.geomspace(1, 1000, 60)
    h = freqresp([1.785e9], [1, 1371, 1.722e6, 2.225e9], 2 * np.pi * f)
    if complex_h:
        return _save(tmp_path, "frf.mat", fmt, freq_hz=f, h=h), f, h
    return _save(tmp_path, "frf.mat", fmt, w_rad_s=2 * np.pi * f, re=h.real, im=h.imag), f, h


@pytest.mark.parametrize(("fmt", "complex_h"), [("5", True), ("4", True), ("5", False)])
def test_frf_mat(tmp_path, fmt, complex_h):
    p, f, h = _frf_mat(tmp_path, fmt, complex_h)
    frf = read_frf(p)
    assert_allclose(frf.freq_hz, f, rtol=1e-15, atol=0)
    assert_allclose(frf.h, h, rtol=1e-15, atol=0)


def test_cli_info_convert_fit_plant_on_mat(tmp_path):
    runner = CliRunner()
    p = _save(tmp_path, "log.mat", "5", t=T, u=U, y=Y)
    r = runner.invoke(cli, ["info", str(p), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["n"] == N
    out = tmp_path / "log.csv"
    r = runner.invoke(cli, ["convert", str(p), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert_allclose(read_log(out).y, Y, rtol=1e-9, atol=0)  # written with 10 digits
    fp, _, _ = _frf_mat(tmp_path, "5")
    r = runner.invoke(cli, ["info", str(fp)])
    assert r.exit_code == 0, r.output
    assert "60 points" in r.stdout and "peak magnitude" in r.stdout
    r = runner.invoke(
        cli, ["fit-plant", str(fp), "--method", "frf", "-o", str(tmp_path / "p.json"), "--json"]
    )
    assert r.exit_code == 0, r.output
    # noise-free third-order data with nb=2, na=3: the fit is exact
    assert json.loads(r.stdout)["diagnostics"]["rel_error"] < 1e-8
    bad = _save(tmp_path, "bad.mat", "5", a=U)
    r = runner.invoke(cli, ["info", str(bad)])
    assert r.exit_code != 0 and "it has a (1x64)" in r.output and "Traceback" not in r.output


def test_info_on_frf_csv(tmp_path):
    f = np.geomspace(1, 1000, 50)
    h = freqresp([1.785e9], [1, 1371, 1.722e6, 2.225e9], 2 * np.pi * f)
    p = tmp_path / "frf.csv"
    p.write_text(
        "freq_hz,re,im\n"
        + "".join(f"{a:.17g},{b.real:.17g},{b.imag:.17g}\n" for a, b in zip(f, h, strict=True))
    )
    r = CliRunner().invoke(cli, ["info", str(p), "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    k = int(np.argmax(np.abs(h)))
    assert s["points"] == 50 and s["f_min_hz"] == pytest.approx(1.0, rel=1e-12)
    assert s["peak_freq_hz"] == pytest.approx(f[k], rel=1e-12)
    assert s["peak_magnitude"] == pytest.approx(abs(h[k]), rel=1e-12)


def test_a_mat_log_in_metres_says_its_unit_is_assumed_and_looks_like_metres(tmp_path):
    # a ±20 µm stroke stored in metres under a plain name 'y': read as µm it spans 4e-5 µm
    t = np.arange(500) / 1000.0
    u = 75.0 + 50.0 * np.sin(2 * np.pi * 5 * t)
    y_m = 0.4e-6 * (u - 75.0)
    p = tmp_path / "metres.mat"
    savemat(p, {"t": t, "u": u, "y": y_m})
    log = read_log(p)
    assert log.assumed_units == ("input", "output")
    assert any("looks like metres" in w and "--output-unit m" in w for w in log.warnings)
    r = CliRunner().invoke(cli, ["info", str(p)])
    assert r.exit_code == 0, r.output
    assert "[um, assumed]" in r.stdout and "[V, assumed]" in r.stdout
    assert "looks like metres (40 µm if it is)" in r.stderr
    # said, it is converted and nothing is assumed
    log_m = read_log(p, output_unit="m", input_unit="V")
    assert log_m.assumed_units == () and not log_m.warnings
    assert_allclose(log_m.y, y_m * 1e6, rtol=1e-12, atol=0)


def test_a_stated_unit_is_not_assumed(tmp_path):
    p = tmp_path / "stated.csv"
    t = np.arange(100) / 1000.0
    np.savetxt(p, np.c_[t, 10 + t * 100, 3 * t], delimiter=",", header="t_s,u_V,y_um", comments="")
    r = CliRunner().invoke(cli, ["info", str(p)])
    assert r.exit_code == 0, r.output
    assert "assumed" not in r.stdout
