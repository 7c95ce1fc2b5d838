"""Virtual stages that age: stroke loss, resonance shift, more creep."""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATASETS

from piezoid.cli.main import cli
from piezoid.errors import ParameterError
from piezoid.stage import Ageing, aged_stage, builtin_stage, load_stage, stage_from_dict

# polynomial roots of a cubic are exact to ~1e-12 relative; scaling by a is exact algebra
ROOT_RTOL = 1e-9


def test_ageing_follows_the_logarithmic_law():
    stage = builtin_stage("stack-a")
    ag = stage.ageing
    days = 99.0
    n = math.log10(1 + days / ag.t0_days)  # two decades
    old = stage.actuators[0]
    new = aged_stage(stage, days).actuators[0]
    assert n == pytest.approx(2.0, rel=0, abs=1e-12)
    assert new.hysteresis.d_um_per_v == pytest.approx(
        old.hysteresis.d_um_per_v * (1 - 2 * ag.stroke_loss_per_decade), rel=1e-12, abs=0
    )
    a = 1 + 2 * ag.resonance_shift_per_decade
    np.testing.assert_allclose(
        np.sort_complex(np.roots(new.den)),
        np.sort_complex(a * np.roots(old.den)),
        rtol=ROOT_RTOL,
        atol=0,
    )
    np.testing.assert_allclose(
        np.sort_complex(np.roots(new.num)),
        np.sort_complex(a * np.roots(old.num)),
        rtol=ROOT_RTOL,
        atol=0,
    )
    # the DC gain is kept: a stiffness change alone would move it; piezoid's law does not
    assert new.num[-1] / new.den[-1] == pytest.approx(old.num[-1] / old.den[-1], rel=1e-12)
    assert new.creep.gains == pytest.approx(
        [g * (1 + 2 * ag.creep_growth_per_decade) for g in old.creep.gains], rel=1e-12
    )
    assert new.den[0] == 1.0


def test_no_age_is_the_stage_itself_and_bad_ages_are_refused():
    stage = builtin_stage("stack-a")
    assert aged_stage(stage, 0) is stage
    with pytest.raises(ParameterError, match=">= 0 days"):
        aged_stage(stage, -1)
    with pytest.raises(ParameterError, match="walking stage has no ageing law"):
        aged_stage(builtin_stage("walking"), 10)
    fast = stage_from_dict({"ageing": {"stroke_loss_per_decade": 0.6}})
    with pytest.raises(ParameterError, match="does not reach that far"):
        aged_stage(fast, 1e3)


def test_ageing_block_in_a_stage_file(tmp_path):
    st = load_stage(DATASETS / "history" / "lab-stage.json")
    assert st.ageing == Ageing(0.03, -0.03, 0.3, 1.0)
    assert st.to_dict()["ageing"]["creep_growth_per_decade"] == 0.3
    assert "ageing" not in builtin_stage("stack-a").to_dict()  # default: not written
    with pytest.raises(ParameterError, match="unknown key 'speed'"):
        stage_from_dict({"ageing": {"speed": 1}})
    with pytest.raises(ParameterError, match=r"ageing\.t0_days must be a number"):
        stage_from_dict({"ageing": {"t0_days": "x"}})


def test_simulate_age_changes_the_log_and_is_recorded(tmp_path):
    args = ["simulate", "--signal", "sine", "--freq", "10", "--duration", "0.2"]
    r0 = CliRunner().invoke(cli, [*args, "-o", str(tmp_path / "new.csv")])
    r1 = CliRunner().invoke(
        cli, [*args, "--age", "365", "--recorded", "2027-01-01", "-o", str(tmp_path / "old.csv")]
    )
    assert r0.exit_code == 0 and r1.exit_code == 0, r1.output
    from piezoid.data import read_log

    y0 = read_log(tmp_path / "new.csv").y
    y1 = read_log(tmp_path / "old.csv").y
    # less stroke: the aged stage's peak displacement is lower
    assert y1.max() < 0.97 * y0.max()
    head = (tmp_path / "old.csv").read_text().splitlines()[0]
    assert "--age 365.0 --recorded 2027-01-01" in head


def test_simulate_recorded_must_be_iso(tmp_path):
    r = CliRunner().invoke(
        cli, ["simulate", "--recorded", "yesterday", "-o", str(tmp_path / "x.csv")]
    )
    assert r.exit_code == 2
    assert "ISO 8601" in r.output
    assert not (tmp_path / "x.csv").exists()
