"""The pipeline on stack-a, the report's structure, and the pinned headline metrics."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATASETS, REPO, update_golden

from piezoid.artifacts import load_artifact
from piezoid.cli.main import cli

#: every test here shares the stack-a pipeline run (the longest fixture of the suite)
pytestmark = pytest.mark.slow

GOLDEN = REPO / "tests" / "regression" / "pipeline_stack_a.json"
#: The pipeline is deterministic; BLAS builds and the (c3, c4) search can still move
#: tracking errors by a few percent between machines.
PIN_RTOL = 0.05
SECTIONS = ("summary", "hysteresis", "plant", "controllers", "closed_loop")


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("pipe")
    r = CliRunner().invoke(cli, ["pipeline", str(DATASETS / "stack-a"), "-o", str(d)])
    assert r.exit_code == 0, r.output
    assert f"report: {d / 'report.html'}" in r.output
    assert "total" in r.output  # the per-stage time table
    return d


class _Collect(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.sections: list[str] = []
        self.images: list[str] = []
        self.cells: list[str] = []
        self._in_td = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.sections.append(a.get("id", ""))
        if tag == "img":
            assert a["src"].startswith("data:image/png;base64,")  # embedded, no network
            self.images.append(a["alt"])
        self._in_td = tag == "td"

    def handle_data(self, data):
        if self._in_td:
            self.cells.append(data)


def test_report_html_has_every_section_and_image(out):
    p = _Collect()
    p.feed((out / "report.html").read_text())
    assert tuple(p.sections) == SECTIONS
    assert set(p.images) == {
        "hysteresis_loops.png",
        "bode.png",
        "pole_map.png",
        "step_responses.png",
        "rmse_bars.png",
        "tracking.png",
    }
    assert not re.search(r"(src|href)=['\"]https?:", (out / "report.html").read_text())


def test_report_numbers_equal_json(out):
    doc = load_artifact(out / "report.json", "report")
    text = (out / "report.html").read_text()
    runs = doc["runs"]["triangle_5hz"]
    for name, m in runs.items():
        assert f"{m['rmse']:.4g}" in text, name  # the HTML shows the JSON's numbers
    assert f"{doc['summary']['items']['its RMSE [µm]']:.4g}" in text


def test_composite_beats_each_part(out):
    runs = load_artifact(out / "report.json")["runs"]["triangle_5hz"]
    composite = runs["pavpf + feedforward"]["rmse"]
    # seed 000 Table 6: feedforward + damping + integral beats each alone
    assert composite < runs["feedforward only"]["rmse"]
    assert composite < runs["pavpf"]["rmse"]


def test_every_controller_keeps_the_loop_bounded(out):
    runs = load_artifact(out / "report.json")["runs"]
    for ref, by_config in runs.items():
        for name, m in by_config.items():
            assert m["bounded"], (ref, name)


def test_headline_metrics_pinned(out):
    doc = load_artifact(out / "report.json")
    table = {
        ref: {name: round(m["rmse"], 6) for name, m in by.items()}
        for ref, by in doc["runs"].items()
        if ref in ("triangle_5hz", "sine_5hz", "step")
    }
    if update_golden():
        GOLDEN.write_text(json.dumps(table, indent=2, sort_keys=True) + "\n")
    golden = json.loads(GOLDEN.read_text())
    for ref, by in golden.items():
        for name, value in by.items():
            assert table[ref][name] == pytest.approx(value, rel=PIN_RTOL, abs=0.01), (ref, name)


def test_validate_acceptance_exit_code(out, tmp_path):
    args = [
        "validate",
        "--plant",
        str(out / "plant.json"),
        "--controller",
        str(out / "controller.pavpf.json"),
        "--hysteresis",
        str(out / "hysteresis.json"),
        "--hysteresis",
        str(out / "hysteresis.inverse.json"),
        "--stage",
        "stack-a",
    ]
    r = CliRunner().invoke(cli, [*args, "-o", str(tmp_path / "a.html"), "--max-rmse", "1e-6"])
    assert r.exit_code == 3 and "acceptance criteria failed" in r.output
    r = CliRunner().invoke(
        cli, [*args, "-o", str(tmp_path / "b.html"), "--max-rmse", "5", "--json"]
    )
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["summary"]["pass"] is True
    assert (tmp_path / "b.json").exists()


def test_pipeline_refuses_existing_outputs(out):
    r = CliRunner().invoke(cli, ["pipeline", str(DATASETS / "stack-a"), "-o", str(out)])
    assert r.exit_code == 1 and "exists; pass --overwrite" in r.output


def test_stage_stepper_matches_simulate():
    from piezoid import signals as sg
    from piezoid.stage import StageStepper, builtin_stage, simulate

    st = builtin_stage("stack-a")
    t = sg.time_vector(0.5, 5000)
    u = sg.sine(t, 10, 70, 75, -np.pi / 2)
    ref = simulate(st, u, 5000).y_true[:, 0]
    b = StageStepper(st, 5000, u0=u[0])
    y = []
    for v in u:
        b.advance(v)
        y.append(b.output())
    # same equations; simulate's creep lags run one sample behind (documented): < 0.01 um
    np.testing.assert_allclose(np.array(y)[:-1], ref[1:], rtol=0, atol=0.01)


def test_backstepping_with_feedforward_beats_pid_with_feedforward(out):
    runs = load_artifact(out / "report.json")["runs"]
    for ref in ("triangle_5hz", "sine_1hz", "sine_5hz"):
        bs = runs[ref]["backstepping + feedforward"]["rmse"]
        pid = runs[ref]["pid + feedforward"]["rmse"]
        # seed 004's ordering (backstepping + inverse model well below PID)
        assert bs <= 0.9 * pid, (ref, bs, pid)


def test_periodic_references_scored_over_the_last_two_periods(out):
    runs = load_artifact(out / "report.json")["runs"]
    m = runs["triangle_5hz"]["pid + feedforward"]
    assert "rmse_first_two_periods" in m  # the start-up figure is reported beside it
    assert "rmse_first_two_periods" not in runs["step"]["pid + feedforward"]


def test_stack_a_figures_of_issue_13(out):
    doc = load_artifact(out / "report.json")
    runs = doc["runs"]
    tri = runs["triangle_5hz"]
    # repetitive control learns the periodic triangle (scored over its last two periods)
    assert tri["rc + feedforward"]["rmse"] <= 0.5 * tri["pid + feedforward"]["rmse"]
    # the multirate row is simulated at Ts/N, not a copy of PID's
    assert tri["multirate + feedforward"]["rmse"] != tri["pid + feedforward"]["rmse"]
    assert "multirate" not in tri  # without a feedforward it would be the PID row again
    # and at a slower feedback rate the fast feedforward pays off (seed 003 Fig. 5)
    mr = doc["multirate"]["runs"]
    assert mr["multirate + feedforward"]["rmse"] < mr["pid + feedforward (single rate)"]["rmse"]
    # the fhan-shaped step: no ringing with PAVPF, and the feedforward alone lands on it
    step = runs["step"]
    assert step["pavpf + feedforward"]["overshoot_pct"] <= 10.0
    assert step["feedforward only"]["rmse"] <= 2.0
    # the unshaped step is kept for comparison and rings far more
    assert runs["step_unshaped"]["pavpf + feedforward"]["overshoot_pct"] > 20.0


def test_feedback_ts_below_the_sample_period_is_refused(out, tmp_path):
    target = tmp_path / "r.html"
    args = ["validate", "--plant", str(out / "plant.json")]
    args += ["--controller", str(out / "controller.multirate.json")]
    r = CliRunner().invoke(cli, [*args, "--feedback-ts", "1e-5", "-o", str(target)])
    assert r.exit_code != 0
    assert "--feedback-ts must be at least the plant's sample period" in r.output
    assert "Traceback" not in r.output and not target.exists()


def test_smc_with_feedforward_beats_pid_with_feedforward(out):
    runs = load_artifact(out / "report.json")["runs"]
    ratios = {
        ref: runs[ref]["smc + feedforward"]["rmse"] / runs[ref]["pid + feedforward"]["rmse"]
        for ref in ("triangle_5hz", "sine_1hz", "sine_5hz", "sine_10hz")
    }
    # measured 0.16-0.8 (the first-order law of the PI + ISMC paper: 2.4-3.7)
    assert all(v <= 1.0 for v in ratios.values()), ratios


def test_smc_table_explains_why_the_inverse_does_not_help(out):
    """The sliding-mode table (as the PI + ISMC paper's Table 1) on stack-a, and its finding.

    Pinned finding: with the inverse the SMC loop's max error is larger at 5 Hz (3.0 % of the
    amplitude against 0.79 %), because the disturbance the observer removes bends faster
    (its curvature 3.7x that without the inverse); at 15 Hz the two bend alike (1.0x) and the
    inverse helps (6.1 % against 16.5 %). A smoother inverse would move these figures.
    """
    doc = load_artifact(out / "report.json", "report")
    runs = doc["runs"]
    table = next(
        t for t in doc["sections"]["closed_loop"]["tables"] if "sliding mode" in t["title"]
    )
    rows = {r[0]: r[1:] for r in table["rows"]}
    for i, f in enumerate((1, 5, 10, 15)):
        for name in ("feedforward only", "smc", "smc + feedforward"):
            m = runs[f"sine_{f}hz"][name]
            assert rows[name][2 * i : 2 * i + 2] == [m["e_ma_pct_amplitude"], m["rmse"]]
    curv = rows["observer's disturbance curvature, with / without the inverse"][::2]
    s5, s15 = runs["sine_5hz"], runs["sine_15hz"]
    assert s5["smc + feedforward"]["e_ma"] > s5["smc"]["e_ma"]
    assert curv[1] > 2.0  # measured 3.7
    assert s15["smc + feedforward"]["e_ma"] < s15["smc"]["e_ma"]
    assert curv[3] < 1.3  # measured 1.0
    note = table["note"]
    assert f"{curv[1]:.2g} at 5 Hz" in note and "5 Hz" in note.split("on this stage")[0]
    assert note in (out / "report.html").read_text().replace("&#x27;", "'")


def test_report_renders_in_a_browser_at_1280_px_and_in_print(out):
    """Headless Chromium: no overflow, no table wider than the body, every image decodes,
    no "nan"/"None"/"undefined" in the visible text; the same laid out for A4 print."""
    from browser import check_page

    for width, media in ((1280, False), (700, True)):
        check = check_page(out / "report.html", width=width, print_media=media)
        assert check.problems() == [], (width, check.problems())
    assert "Best on triangle_5hz" in check.text
