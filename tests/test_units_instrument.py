"""Column units, instrument exports (preamble, tables, trailing tabs) and their errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from numpy.testing import assert_allclose

from piezoid.cli.main import cli
from piezoid.data import read_log
from piezoid.errors import DataError

AIX = Path(__file__).parent / "data" / "instrument" / "aixacct_like.txt"
EXACT = {"rtol": 1e-12, "atol": 0}  # a scale by a power of ten: exact to rounding

N = 40
T = np.arange(N) * 1e-3  # s
U = 10 * np.sin(2 * np.pi * 25 * T) + 20  # V
Y = 0.5 * U + 1.0  # µm


def _csv(tmp_path: Path, header: str, t: np.ndarray, u: np.ndarray, y: np.ndarray) -> Path:
    p = tmp_path / "log.csv"
    rows = "\n".join(f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(t, u, y, strict=True))
    p.write_text(header + "\n" + rows + "\n")
    return p


@pytest.mark.parametrize(
    ("unit", "factor"),
    [("nm", 1e3), ("um", 1.0), ("µm", 1.0), ("μm", 1.0), ("mm", 1e-3), ("m", 1e-6)],
)
@pytest.mark.parametrize("style", ["bracket", "underscore"])
def test_output_units(tmp_path, unit, factor, style):
    name = f"y [{unit}]" if style == "bracket" else f"y_{unit}"
    p = _csv(tmp_path, f"t,u,{name}", T, U, Y * factor)
    log = read_log(p)
    assert_allclose(log.y, Y, **EXACT)
    assert log.units["output"] == "um"


@pytest.mark.parametrize(("unit", "factor"), [("mV", 1e3), ("V", 1.0), ("kV", 1e-3)])
def test_input_units(tmp_path, unit, factor):
    p = _csv(tmp_path, f"t,u [{unit}],y", T, U * factor, Y)
    log = read_log(p)
    assert_allclose(log.u, U, **EXACT)
    assert log.units["input"] == "V"


@pytest.mark.parametrize(
    ("unit", "factor"), [("s", 1.0), ("ms", 1e3), ("us", 1e6), ("µs", 1e6), ("μs", 1e6)]
)
def test_time_units(tmp_path, unit, factor):
    p = _csv(tmp_path, f"time ({unit}),u,y", T * factor, U, Y)
    log = read_log(p)
    assert_allclose(log.dt, 1e-3, rtol=1e-12, atol=0)
    assert_allclose(log.t, T, rtol=0, atol=1e-15)


def test_unknown_unit_is_an_error_unless_named(tmp_path):
    p = _csv(tmp_path, "t,u,D1 [furlong]", T, U, Y)
    with pytest.raises(DataError, match=r"column 'D1 \[furlong\]': unknown output unit"):
        read_log(p, output_col="D1")
    # a known unit named on the command line is converted
    log = read_log(p, output_col="D1", output_unit="nm")
    assert_allclose(log.y, Y * 1e-3, **EXACT)
    # any other unit is kept as it is, under that name
    log = read_log(p, output_col="D1", output_unit="uC/cm2")
    assert_allclose(log.y, Y, **EXACT)
    assert log.units["output"] == "uC/cm2"


def test_column_matched_without_its_unit(tmp_path):
    p = _csv(tmp_path, "t [s],V+ [V],D1 [nm]", T, U, Y * 1e3)
    log = read_log(p, input_col="V+", output_col="D1")
    assert log.columns["input"] == "V+ [V]" and log.columns["output"] == "D1 [nm]"
    assert_allclose(log.y, Y, **EXACT)
    with pytest.raises(DataError, match="no column 'V-'"):
        read_log(p, input_col="V-", output_col="D1")


def test_implausible_span_warns(tmp_path):
    # a 10 µm span logged in metres but labelled µm: 1e-5 ... below 1e-6 µm after 1e-8
    for factor in (1e-8, 1e5):  # and one in pm labelled µm: 1e6 µm, above 1e5 µm
        log = read_log(_csv(tmp_path, "t,u,y [um]", T, U, Y * factor))
        assert len(log.warnings) == 1 and "implausible" in log.warnings[0]
    assert not read_log(_csv(tmp_path, "t,u,y [um]", T, U, Y)).warnings


def test_trailing_delimiter_is_ignored(tmp_path):
    p = tmp_path / "trail.csv"
    body = "".join(f"{a:.17g},{b:.17g},{c:.17g},\n" for a, b, c in zip(T, U, Y, strict=True))
    p.write_text("t,u,y,\n" + body)
    log = read_log(p)
    assert_allclose(log.y, Y, **EXACT)
    # rows with a trailing delimiter but a header without one
    p.write_text("t,u,y\n" + body)
    assert_allclose(read_log(p).u, U, **EXACT)


def test_aixacct_like_export_picks_the_recognised_table():
    log = read_log(AIX, input_col="V+", output_col="S1")
    # table 2: 40 rows at 1 ms, the strain column in nm read as µm
    assert log.n == 40
    assert_allclose(log.dt, 1e-3, rtol=1e-9, atol=0)
    v = 100 * np.sin(2 * np.pi * 25 * np.arange(40) * 1e-3)
    assert_allclose(log.u, v, rtol=0, atol=1e-6)  # printed with 6 decimals
    assert_allclose(log.y, (50 * v + 0.002 * v**2) * 1e-3, rtol=0, atol=1e-8)


def test_aixacct_like_table_option():
    log = read_log(AIX, input_col="V+", output_col="S1", table=3)
    assert log.n == 20
    assert_allclose(log.dt, 2e-3, rtol=1e-9, atol=0)
    with pytest.raises(DataError, match="the file labels no table 'Table 4' \\(its tables: "):
        read_log(AIX, input_col="V+", output_col="S1", table=4)


def _relabelled(tmp_path: Path) -> Path:
    """The export as an instrument numbers only its data tables: the settings block at the
    top has no label, the data tables are 'Table 1' and 'Table 2'."""
    text = AIX.read_text(encoding="utf-8")
    text = text.replace("Table 1\t\n", "", 1).replace("Table 2\t", "Table 1\t", 1)
    text = text.replace("Table 3\t", "Table 2\t", 1)
    p = tmp_path / "relabelled.txt"
    p.write_text(text, encoding="utf-8")
    return p


def test_table_option_is_the_table_the_instrument_names(tmp_path):
    # by position the data would be table 2 and 3; the user sees 'Table 1' and 'Table 2'
    p = _relabelled(tmp_path)
    first = read_log(p, input_col="V+", output_col="S1", table=1)
    assert first.n == 40 and first.origin == "Table 1 at line 13"
    assert read_log(p, input_col="V+", output_col="S1", table=2).n == 20
    with pytest.raises(DataError, match="labels no table 'Table 3'"):
        read_log(p, input_col="V+", output_col="S1", table=3)


def test_unlabelled_tables_are_counted_from_one_from_the_top(tmp_path):
    text = AIX.read_text(encoding="utf-8")
    for k in (1, 2, 3):
        text = text.replace(f"Table {k}\t\n", "\n", 1)
    p = tmp_path / "nolabels.txt"
    p.write_text(text, encoding="utf-8")
    log = read_log(p, input_col="V+", output_col="S1", table=2)
    assert log.n == 40 and log.origin == "table at line 14"
    with pytest.raises(DataError, match="has 3 table\\(s\\), counted from 1 from the top"):
        read_log(p, input_col="V+", output_col="S1", table=4)


def test_convert_records_the_table_and_names_channels_by_their_stem(tmp_path):
    # an export with two displacement sensors D1 [nm], D2 [nm]: converted, the columns were
    # 'y_D1 [nm]_um' (the unit inside the channel name), which info then refused
    text = AIX.read_text(encoding="utf-8").splitlines()
    out = []
    for ln in text:
        if ln.startswith("Time [ms]\tV+ [V]\tV- [V]"):
            ln = ln.replace("S1 [nm]", "D1 [nm]\tD2 [nm]")
        elif out and out[-1].count("\t") >= 5 and ln[:1].isdigit() and ln.count("\t") == 5:
            f = ln.rstrip("\t").split("\t")
            ln = "\t".join([*f, f"{0.98 * float(f[4]):.6f}"]) + "\t"
        out.append(ln)
    src = tmp_path / "two_sensors.txt"
    src.write_text("\n".join(out) + "\n", encoding="utf-8")
    csv = tmp_path / "c.csv"
    args = ["convert", str(src), "--input-col", "V+", "--output-col", "D1,D2", "--table", "2"]
    r = CliRunner().invoke(cli, [*args, "-o", str(csv)])
    assert r.exit_code == 0, r.output
    lines = csv.read_text().splitlines()
    assert "Table 2 at line 14" in lines[0]  # which table of the export it is
    assert lines[1] == "t_s,u_V,y_D1_um,y_D2_um"
    r = CliRunner().invoke(cli, ["info", str(csv)])  # and it reads back
    assert r.exit_code == 0, r.output
    assert "channels D1, D2" in r.output
    back = read_log(csv)
    assert back.channels == ("D1", "D2")
    assert_allclose(back.y[:, 1], 0.98 * back.y[:, 0], rtol=0, atol=2e-6)  # 6 decimals in nm


def test_skip_rows(tmp_path):
    p = tmp_path / "pre.csv"
    body = "".join(f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(T, U, Y, strict=True))
    p.write_text("operator: me\nstage: x, y\nt,u,y\n" + body)
    assert_allclose(read_log(p).y, Y, **EXACT)  # found without help
    assert_allclose(read_log(p, skip_rows=2).y, Y, **EXACT)
    with pytest.raises(DataError, match="no table found at line 2"):
        read_log(p, skip_rows=1)


def test_instrument_cli_and_errors(tmp_path):
    out = tmp_path / "c.csv"
    r = CliRunner().invoke(
        cli, ["convert", str(AIX), "--input-col", "V+", "--output-col", "S1", "-o", str(out)]
    )
    assert r.exit_code == 0, r.output
    log = read_log(out)
    assert log.n == 40 and list(log.columns.values())[:3] == ["t_s", "u_V", "y_um"]
    # without the columns named: a one-line error that lists the columns
    r = CliRunner().invoke(cli, ["info", str(AIX)])
    assert r.exit_code != 0 and "Traceback" not in r.output
    assert "no table with recognised input and output columns" in r.output
    assert "V+ [V]" in r.output and "--table N" in r.output


def test_ragged_rows_name_the_line_not_the_parser(tmp_path):
    p = tmp_path / "rag.csv"
    lines = ["t,u,y"] + [f"{a:.6g},{b:.6g},{c:.6g}" for a, b, c in zip(T, U, Y, strict=True)]
    lines[30] += ",7"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError) as exc:
        read_log(p)
    msg = str(exc.value)
    assert "line 31: 4 fields where the header has 3" in msg
    assert "tokenizing" not in msg and "C error" not in msg
