"""piezoid fleet on the sample fleet's true parameters: the outlier unit stands out."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
from click.testing import CliRunner
from dbkit import make_record

from piezoid.cli.main import cli
from piezoid.db.engine import open_db
from piezoid.db.figures import Figure
from piezoid.db.record import record_run
from piezoid.stage import load_stage

FLEET = Path(__file__).resolve().parents[2] / "datasets" / "fleet"


def test_fleet_flags_the_outlier_unit(tmp_path):
    engine = open_db(str(tmp_path / "f.db"))
    for i in range(1, 9):
        st = load_stage(FLEET / "stages" / f"unit-0{i}.json")
        act = st.actuators[0]
        f_hz = float(np.abs(np.roots(act.den)).min() / (2 * np.pi))
        figs = [
            Figure("plant.resonance_1_hz", f_hz, "Hz"),
            Figure("plant.dc_gain", act.hysteresis.d_um_per_v, "um/V"),
        ]
        record_run(engine, make_record(st.name, dt.datetime(2026, 12, 14), figs))
    # an older run of unit-06 does not count: the newest run of each stage does
    record_run(engine, make_record("unit-06", dt.datetime(2026, 1, 1), [Figure("x", 1.0)]))
    engine.dispose()
    html = tmp_path / "fleet.html"
    r = CliRunner().invoke(cli, ["fleet", "--db", str(tmp_path / "f.db"), "--html", str(html)])
    assert r.exit_code == 0, r.output
    assert "fleet: 8 units (8 pass)" in r.output
    assert "unit-06: outside on 2 figure(s): DC gain, first resonance" in r.output
    assert sum("outside on" in line for line in r.output.splitlines()) == 1
    assert "unit-06 (" in html.read_text()
    # a huge k keeps everyone inside
    r = CliRunner().invoke(cli, ["fleet", "--db", str(tmp_path / "f.db"), "-k", "100"])
    assert "no unit outside the limits" in r.output
