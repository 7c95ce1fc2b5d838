"""Bootstrap intervals appear in the report's sections when the artifacts carry them."""

from __future__ import annotations

from piezoid.validate.report import _add_interval_tables


def test_interval_tables_only_where_uncertainty_exists() -> None:
    sections = {k: {"tables": []} for k in ("hysteresis", "plant", "controllers")}
    unc = {
        "method": "residual-block-bootstrap",
        "n": 50,
        "level": 0.9,
        "params": {"weights": {"low": [0.1, 0.2], "high": [0.3, 0.4]}, "c0": {"low": 1, "high": 2}},
    }
    hyst = [{"model": "pi", "direction": "forward", "uncertainty": unc}]
    _add_interval_tables(sections, {"poles": []}, [{"method": "pid", "gains": {}}], hyst)
    assert sections["plant"]["tables"] == [] and sections["controllers"]["tables"] == []
    (table,) = sections["hysteresis"]["tables"]
    assert "90 %" in table["title"] and "n = 50" in table["title"]
    assert table["rows"] == [
        ["pi forward", "weights[0]", 0.1, 0.3],
        ["pi forward", "weights[1]", 0.2, 0.4],
        ["pi forward", "c0", 1, 2],
    ]
