"""The exported C law against piezoid's own per-sample law, for every method and inverse.

One executable per precision holds every (method, hysteresis inverse) pair as its own
prefixed file pair (the multi-axis form); one long run drives all of them. The Python
side is :class:`piezoid.export.ExportedLaw`, which runs the laws of
:mod:`piezoid.design.laws` and the inverses' per-sample steppers themselves, so a change
of any law shows up here.
"""

from __future__ import annotations

import copy
import json
import re

import numpy as np
import pytest
from conftest import DATASETS
from export_harness import build, compiler, hysteresis_models, reference_and_measurement, run

from piezoid.artifacts import make_artifact
from piezoid.data import read_log
from piezoid.design.api import controller_body, design_method
from piezoid.export import ExportedLaw, export_c
from piezoid.plant.identify import fit_plant, frf_from_log, plant_body

TS = 2e-4
METHODS = ("pavpf", "pvpf", "pid", "smc", "backstepping", "rc", "multirate")
#: rdpi carries creep lags and an active rate clamp; pi_creep and mpi_creep are PI and
#: modified PI models with creep (their inverse solves per sample on the past drive)
INVERSES = (None, "pi", "mpi", "rdpi", "tdnn", "pi_creep", "mpi_creep")
#: Double precision: the C code does the same operations in the same order; what is left
#: is the summation order of dot products (numpy's vs a loop), ~1e-16 of the largest term.
ATOL_DOUBLE = 1e-9
#: Single precision: float rounding (6e-8 relative) of 150 V drives and of integrator
#: states over thousands of samples stays well below a millivolt.
ATOL_FLOAT = 1e-3
N_SAMPLES = 1600


@pytest.fixture(scope="module")
def controllers():
    log = read_log(DATASETS / "stack-a" / "stepped_sine.csv")
    plant = make_artifact(
        "plant-model", plant_body(fit_plant(frf_from_log(log, "stepped-sine"), 2, 3))
    )
    out = {}
    for m in METHODS:
        # RC at a 50 ms reference period (N = 250) and multirate with N = 4 keep it quick
        d = design_method(plant, m, TS, period_s=0.05, multirate_n=4)
        out[m] = make_artifact("controller", controller_body(d, plant, TS, "tustin"))
    return out


def _cases(controllers):
    for m in METHODS:
        ctl = controllers[m]
        ff_dt = TS / ctl["gains"]["N"] if m == "multirate" else TS
        models = hysteresis_models(ff_dt)
        for h in INVERSES:
            yield m, h, ctl, (None if h is None else models[h])


def _commands_and_reference(controllers, single: bool):
    r, y = reference_and_measurement(N_SAMPLES)
    if single:  # what a single-precision target receives from its ADC
        r, y = r.astype(np.float32).astype(float), y.astype(np.float32).astype(float)
    lines, expected, labels = [], [], []
    for a, (m, h, ctl, hyst) in enumerate(_cases(controllers)):
        law = ExportedLaw(ctl, hyst)
        lines.append(f"R {a} 0 {law.u0:.17g}")  # at rest at the amplifier minimum
        n_ff = int(ctl["gains"]["N"]) if m == "multirate" else 0
        for k in range(r.size):
            if n_ff:  # the fast step at the feedback instant comes first
                lines.append(f"F {a} {r[k]:.17g}")
                expected.append(law.ff_step(r[k]))
                labels.append((m, h, "ff"))
            lines.append(f"C {a} {r[k]:.17g} {y[k]:.17g}")
            expected.append(law.step(r[k], y[k]))
            labels.append((m, h, "u"))
            # the fast steps between feedback samples, on the reference interpolated
            r1 = r[k + 1] if k + 1 < r.size else r[k]
            for j in range(1, n_ff):
                rf = r[k] + (r1 - r[k]) * j / n_ff
                if single:
                    rf = float(np.float32(rf))
                lines.append(f"F {a} {rf:.17g}")
                expected.append(law.ff_step(rf))
                labels.append((m, h, "ff"))
        # a reset restarts it bumpless elsewhere (the stage at y[0] under 60 V): replay the
        # first 100 samples
        lines.append(f"R {a} {y[0]:.17g} 60")
        law.reset(y[0], 60.0)
        for k in range(100):
            if n_ff:
                lines.append(f"F {a} {r[k]:.17g}")
                expected.append(law.ff_step(r[k]))
                labels.append((m, h, "ff"))
            lines.append(f"C {a} {r[k]:.17g} {y[k]:.17g}")
            expected.append(law.step(r[k], y[k]))
            labels.append((m, h, "u"))
    return "\n".join(lines) + "\n", np.array(expected), labels


@pytest.mark.parametrize("single", [False, True], ids=["double", "float"])
def test_exported_law_equals_piezoids_law(controllers, tmp_path, single):
    compiler()
    exports = [
        export_c(ctl, hyst, single=single, prefix=f"piezoid_{m}_{h or 'fb'}")
        for m, h, ctl, hyst in _cases(controllers)
    ]
    exe = build(exports, tmp_path, "drive")
    commands, expected, labels = _commands_and_reference(controllers, single)
    got = run(exe, commands)
    assert got.shape == expected.shape
    atol = ATOL_FLOAT if single else ATOL_DOUBLE
    err = np.abs(got - expected)
    worst: dict[tuple, float] = {}
    for lab, e in zip(labels, err, strict=True):
        worst[lab[:2]] = max(worst.get(lab[:2], 0.0), float(e))
    print(f"max |C - Python| [V], {'float' if single else 'double'}: {max(worst.values()):.3g}")
    bad = {k: v for k, v in worst.items() if not v <= atol}
    assert not bad, f"max |C - Python| [V] above {atol:g}: {bad}"
    # the run exercised the saturation at both ends and the feedforward
    u = expected[[lab[2] == "u" for lab in labels]]
    assert np.any(u == 0.0) and np.any(u == 150.0)
    assert len(worst) == len(METHODS) * len(INVERSES)


def test_feedforward_changes_the_drive(controllers):
    """The inverse really enters the exported contract (not a zero feedforward)."""
    models = hysteresis_models(TS)
    r, y = reference_and_measurement(300)
    a, b = ExportedLaw(controllers["pid"]), ExportedLaw(controllers["pid"], models["pi"])
    ua = np.array([a.step(ri, yi) for ri, yi in zip(r, y, strict=True)])
    ub = np.array([b.step(ri, yi) for ri, yi in zip(r, y, strict=True)])
    assert np.max(np.abs(ua - ub)) > 1.0


@pytest.mark.parametrize(
    ("name", "term"), [("rdpi", "max_rate"), ("rdpi", "creep"), ("pi_creep", "creep")]
)
def test_rate_clamp_and_creep_enter_the_drive(controllers, name, term):
    """The equivalence run exercises the RDPI rate clamp and the creep lags: dropping either
    from the model changes the exported contract's drive on the same reference."""
    from piezoid.hysteresis.rdpi import input_rate

    models = hysteresis_models(TS)
    r, _ = reference_and_measurement(N_SAMPLES)
    if term == "max_rate":  # the reference has rates above the clamp
        assert np.count_nonzero(input_rate(r, TS) > models[name]["params"]["max_rate"]) > 50
    without = copy.deepcopy(models[name])
    del without["params"][term]
    a, b = ExportedLaw(controllers["pid"], models[name]), ExportedLaw(controllers["pid"], without)
    ua = np.array([a._ff(ri) for ri in r])
    ub = np.array([b._ff(ri) for ri in r])
    assert np.max(np.abs(ua - ub)) > 0.5  # V


def test_header_states_sources_period_units_and_limits(controllers):
    from piezoid.export import Source

    ctl = copy.deepcopy(controllers["rc"])
    e = export_c(
        ctl,
        hysteresis_models(TS)["rdpi"],
        sources=(Source("ctl.json", "controller", "rc", "ab" * 32),),
    )
    h = e.header
    assert "ctl.json (controller, rc, sha256 " + "ab" * 32 in h
    assert "Ts = 0.00020000000000000001 s" in h or "Ts = 0.00019999999999999998 s" in h
    assert "micrometres" in h and "volts" in h and "0.0 .. 150.0 V" in h
    assert "repetitive ring buffers of" in h and "(N = 250," in h
    assert "real rc_q[250];" not in h and "double rc_q[250];" in h  # statically sized
    # constants with 17 significant digits
    kr = ctl["gains"]["kR"]
    assert f"RC_KR = {kr:.17g}" in e.source
    # no heap, no library beyond <math.h>, no mutable file-scope variables
    assert "malloc" not in e.source and "free(" not in e.source
    assert re.findall(r"#include <([^>]+)>", e.source + e.header) == ["math.h"]
    file_scope = [ln for ln in e.source.splitlines() if re.match(r"[a-z]", ln) and "(" not in ln]
    assert file_scope and all(ln.startswith("static const ") for ln in file_scope), file_scope


@pytest.mark.parametrize(
    ("what", "message"),
    [
        ("gain", "backstepping controller's gains has kz, which the C export does not implement"),
        (
            "param",
            "the pi hysteresis model has thermal_drift, which the C export does not implement",
        ),
        ("blocks", "the pavpf controller lacks 'blocks'"),
        ("nan", "is nan; a C constant must be finite"),
        ("sensor", "the pid controller has the discrete block(s) G, which the C export"),
    ],
)
def test_laws_it_does_not_know_are_refused(controllers, what, message):
    """A gain or model term the generator does not implement is refused, not dropped."""
    from piezoid.errors import ParameterError

    hyst = None
    if what == "gain":
        ctl = copy.deepcopy(controllers["backstepping"])
        ctl["gains"]["kz"] = 12.0
    elif what == "param":
        ctl = controllers["pid"]
        hyst = hysteresis_models(TS)["pi"]
        hyst["params"]["thermal_drift"] = {"coefficient": 0.01}
    elif what == "blocks":
        ctl = copy.deepcopy(controllers["pavpf"])
        del ctl["discrete"]["blocks"]
    elif what == "sensor":
        ctl = copy.deepcopy(controllers["pid"])
        ctl["discrete"]["blocks"]["G"] = {"b": [0.5, 0.5], "a": [1.0, 0.0]}
    else:
        ctl = copy.deepcopy(controllers["smc"])
        ctl["gains"]["eta"] = float("nan")
    with pytest.raises(ParameterError, match=re.escape(message)):
        export_c(ctl, hyst)


def test_multirate_feedforward_periods(controllers):
    """Multirate: the feedforward runs at Ts/N; PI, MPI and RDPI models may come from a log
    at Ts (rate-independent, or a rate in um/s), a TDNN's delay line must match Ts/N."""
    from piezoid.errors import ParameterError

    ctl = controllers["multirate"]
    at_ts = hysteresis_models(TS)
    for name in ("pi", "mpi", "rdpi"):
        e = export_c(ctl, at_ts[name])
        assert e.multirate and "piezoid_ff_step" in e.header
    with pytest.raises(
        ParameterError, match=r"differs from the controller's feedforward period Ts/N"
    ):
        export_c(ctl, at_ts["tdnn"])
    fast = hysteresis_models(TS / ctl["gains"]["N"])
    assert export_c(ctl, fast["tdnn"]).multirate
    # a single-rate controller takes no model from another period
    with pytest.raises(ParameterError, match=r"feedforward period Ts = 0.0002 s"):
        export_c(controllers["pid"], fast["pi"])


def test_type1_pid_velocity_feedforward_and_sensor_filter(tmp_path):
    """A walking (type-1) stage's PID: velocity and acceleration feedforward, and the sensor
    low-pass H on y and r when the design has one, as piezoid's law runs them."""
    from click.testing import CliRunner

    from piezoid.cli.main import cli

    compiler()
    plant, ctl_path, rc_path = (tmp_path / f for f in ("plant.json", "pid.json", "rc.json"))
    rng = ["--vmin", "-10", "--vmax", "10"]
    for args in (
        ["fit-plant", str(DATASETS / "walking" / "stepped_sine.csv"), "-o", str(plant)],
        ["design-controller", str(plant), "--method", "pid", *rng, "-o", str(ctl_path)],
        # the RC in series with the PID and the design's own sensor low-pass, N = 1000
        ["design-controller", str(plant), "--method", "rc", "--period", "0.1", *rng,
         "--sensor-lowpass", "100", "-o", str(rc_path)],
    ):  # fmt: skip
        res = CliRunner().invoke(cli, args)
        assert res.exit_code == 0, res.output
    ctl = json.loads(ctl_path.read_text())
    assert ctl["gains"]["kf"] != 0 and ctl["extra"]["plant_type"] == 1
    with_h = copy.deepcopy(ctl)  # a first-order sensor low-pass of our own
    with_h["discrete"]["blocks"]["H"] = {"b": [0.2, 0.2], "a": [1.0, -0.6]}
    rc = json.loads(rc_path.read_text())
    assert "H" in rc["discrete"]["blocks"] and rc["gains"]["N"] == 1000
    r, y = reference_and_measurement(2500, seed=5)
    r, y = r / 8 - 4, y / 8 - 4  # about -5..8 um around the walking stage's zero
    for single in (False, True):
        if single:
            r, y = r.astype(np.float32).astype(float), y.astype(np.float32).astype(float)
        exports = [
            export_c(c, single=single, prefix=f"piezoid_t{i}")
            for i, c in enumerate((ctl, with_h, rc))
        ]
        exe = build(exports, tmp_path / f"b{int(single)}", "drive")
        lines, want = [], []
        for a, c in enumerate((ctl, with_h, rc)):
            law = ExportedLaw(c)
            lines.append(f"R {a} 0 {law.u0:.17g}")
            for rk, yk in zip(r, y, strict=True):
                lines.append(f"C {a} {rk:.17g} {yk:.17g}")
                want.append(law.step(rk, yk))
        got = run(exe, "\n".join(lines) + "\n")
        np.testing.assert_allclose(got, want, rtol=0, atol=ATOL_FLOAT if single else ATOL_DOUBLE)
        assert min(want) == -10.0 and max(want) == 10.0  # both rails reached


@pytest.fixture(scope="module")
def fitted_models():
    """RDPI inverse and PI models fitted with ``--creep 2`` on a 2 s two-tone log at Ts
    from a PI stage with creep (the RDPI inverse then carries its rate clamp)."""
    from export_harness import hysteresis_doc

    from piezoid.data import Log
    from piezoid.hysteresis.creep import CreepBank
    from piezoid.hysteresis.fitting import fit_log
    from piezoid.hysteresis.pi import PIModel, equal_thresholds
    from piezoid.signals import time_vector, two_tone

    u = two_tone(time_vector(2.0, 1 / TS), 70.0, 30.0)
    w = np.array([0.45, 0.1, 0.08, 0.06, 0.04, 0.03])
    stage = PIModel(
        equal_thresholds(u, 6), w, np.zeros(6), 0.0, 1.0, CreepBank([0.02, 0.3], [0.02, 0.04])
    )
    y = stage.predict(u, TS) + 0.005 * np.random.default_rng(2).standard_normal(u.size)
    log = Log.from_arrays(u, y, TS, source="creep-two-tone.csv")
    out = {}
    for name, direction in (("rdpi", "inverse"), ("pi", "forward"), ("mpi", "forward")):
        fit = fit_log(log, name, direction, creep=2, n_operators=6, n_deadzones=3)
        out[name] = hysteresis_doc(name, direction, fit.params, TS)
    return out


def test_fitted_creep_and_rate_clamp_models_export_and_match(controllers, fitted_models, tmp_path):
    """What fit-hysteresis writes with --creep exports (nothing refused) and the C equals
    piezoid's per-sample inverse within the double-precision tolerance."""
    compiler()
    assert fitted_models["rdpi"]["params"]["max_rate"] > 0
    for d in fitted_models.values():  # creep was identified (nonzero weights) in each
        creep = d["params"]["play" if d["model"] == "mpi" else "creep"]
        creep = creep["creep"] if d["model"] == "mpi" else creep
        assert np.max(np.abs(creep["weights"])) > 1e-4, d["model"]
    r, y = reference_and_measurement(800)
    # the reference's steps are faster than the rates the RDPI inverse was identified on
    from piezoid.hysteresis.rdpi import input_rate

    assert np.count_nonzero(input_rate(r, TS) > fitted_models["rdpi"]["params"]["max_rate"]) > 20
    ctl = controllers["pid"]
    names = sorted(fitted_models)
    exports = [export_c(ctl, fitted_models[n], prefix=f"piezoid_fit_{n}") for n in names]
    exe = build(exports, tmp_path, "fitted")
    lines, expected = [], []
    for a, n in enumerate(names):
        law = ExportedLaw(ctl, fitted_models[n])
        lines.append(f"R {a} 0 {law.u0:.17g}")
        for k in range(r.size):
            lines.append(f"C {a} {r[k]:.17g} {y[k]:.17g}")
            expected.append(law.step(r[k], y[k]))
    got = run(exe, "\n".join(lines) + "\n")
    err = np.max(np.abs(got - np.array(expected)))
    assert err <= ATOL_DOUBLE, err


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (1e300, "PID_KP is 1e+300, beyond the largest float (3.40282e+38)"),
        (1e-60, "PID_KP is 1e-60, below the smallest float"),
    ],
)
def test_float_export_refuses_constants_a_float_cannot_hold(controllers, tmp_path, value, message):
    """kp = 1e300 is a valid double but no float: gcc rejects the single-precision file
    ("floating constant exceeds range of 'float'"), so the export refuses it first;
    a nonzero constant that would become 0 is refused too. Double precision keeps both."""
    from piezoid.errors import ParameterError

    ctl = copy.deepcopy(controllers["pid"])
    ctl["gains"]["kp"] = value
    with pytest.raises(ParameterError, match=re.escape(message)):
        export_c(ctl, None, single=True)
    e = export_c(ctl, None)  # double: it fits, and it compiles
    assert f"PID_KP = {value:.17g}" in e.source
    build([e], tmp_path / "double", "kp")


#: Held at r = y, a bumpless law may drift from the present drive only by what its
#: integrators do with zero error: nothing, to rounding (the observer laws' estimate
#: starts where the drive holds the stage).
HOLD_ATOL_V = 1e-6


@pytest.mark.parametrize("single", [False, True], ids=["double", "float"])
def test_bumpless_start_first_output_is_the_present_drive(controllers, tmp_path, single):
    """Switched on with r = y = 20 um while the amplifier holds 64 V: every exported law's
    first output is 64 V and it stays there (before: 0 V, then 15, 45, 59 V), in C as in
    piezoid's law; restarted elsewhere it starts from that drive instead."""
    methods = ("pavpf", "pvpf", "pid", "smc", "backstepping", "rc")
    exports = [export_c(controllers[m], single=single, prefix=f"piezoid_{m}") for m in methods]
    exe = build(exports, tmp_path, "bumpless")
    lines, want = [], []
    for a, m in enumerate(methods):
        law = ExportedLaw(controllers[m])
        lines.append(f"R {a} 20 64")
        law.reset(20.0, 64.0)
        for _ in range(50):
            lines.append(f"C {a} 20 20")
            want.append(law.step(20.0, 20.0))
        lines.append(f"R {a} 35 90")  # a restart: the drive it finds then
        law.reset(35.0, 90.0)
        lines.append(f"C {a} 50 35")  # even with an error, the first output is the drive
        want.append(law.step(50.0, 35.0))
    got = run(exe, "\n".join(lines) + "\n").reshape(len(methods), 51)
    want = np.array(want).reshape(len(methods), 51)
    atol = ATOL_FLOAT if single else ATOL_DOUBLE
    np.testing.assert_allclose(got, want, rtol=0, atol=atol)
    for k, m in enumerate(methods):
        assert got[k, 0] == pytest.approx(64.0, rel=0, abs=atol), m
        np.testing.assert_allclose(got[k, :50], 64.0, rtol=0, atol=HOLD_ATOL_V + atol, err_msg=m)
        assert got[k, 50] == pytest.approx(90.0, rel=0, abs=atol), m


def test_slew_limit_of_the_design_is_kept_by_the_exported_rails(controllers, tmp_path):
    """A controller carrying the bench's slew limit moves its drive by at most S Ts per
    sample, from the present drive on, in C as in the validation loop's law."""
    from piezoid.errors import ParameterError

    slew = 2e4  # V/s: 4 V per 0.2 ms sample
    methods = ("pid", "smc", "pavpf")
    ctls = []
    for m in methods:
        c = copy.deepcopy(controllers[m])
        c["extra"]["max_slew_v_per_s"] = slew
        ctls.append(c)
    exports = [export_c(c, prefix=f"piezoid_{m}") for c, m in zip(ctls, methods, strict=True)]
    assert "SLEW_STEP = 4" in exports[0].source
    assert "moves by at most 20000.0 V/s" in exports[0].header
    exe = build(exports, tmp_path, "slew")
    r, y = reference_and_measurement(600)
    lines, want = [], []
    for a, c in enumerate(ctls):
        law = ExportedLaw(c)
        lines.append(f"R {a} 0 10")
        law.reset(0.0, 10.0)
        for k in range(r.size):
            lines.append(f"C {a} {r[k]:.17g} {y[k]:.17g}")
            want.append(law.step(r[k], y[k]))
    got = run(exe, "\n".join(lines) + "\n").reshape(len(methods), -1)
    np.testing.assert_allclose(got.ravel(), want, rtol=0, atol=ATOL_DOUBLE)
    for k, m in enumerate(methods):
        steps = np.abs(np.diff(np.r_[10.0, got[k]]))
        assert steps.max() <= slew * TS * (1 + 1e-12), m
        assert steps.max() >= 0.99 * slew * TS, m  # the limit is reached: it acts
    mr = copy.deepcopy(controllers["multirate"])
    mr["extra"]["max_slew_v_per_s"] = slew
    with pytest.raises(ParameterError, match="slew limit is not implemented for multirate"):
        export_c(mr)
