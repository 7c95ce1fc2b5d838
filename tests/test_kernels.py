"""The compiled loops (piezoid.kernels) give the numbers of the plain-Python reference.

Each law, hysteresis stepper and stage is run both ways on the same signals. The
compiled code does the same operations in the same order, but numpy's dot products and
matrix-vector products sum in their own order (and may fuse multiply-adds), so results
differ by rounding: the tolerance is 1e-9 relative (of the signal's peak) wherever the
computation has no branch that a rounding difference can flip. The switching laws (SMC's
sign of S outside its boundary layer, backstepping's beta sign(e2)) take the other branch
when a quantity that is zero to rounding changes sign, after which the two runs differ by
up to one switching step of the law, beta / delta or eta T / K [V], decaying at the loop's
bandwidth; those closed-loop comparisons state their own tolerance.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from piezoid import _jit
from piezoid.design.laws import controller_law, law_pack
from piezoid.hysteresis.creep import CreepBank
from piezoid.hysteresis.mpi import MPIModel
from piezoid.hysteresis.pi import PIModel
from piezoid.hysteresis.rdpi import RDPIModel
from piezoid.hysteresis.stepper import stepper
from piezoid.hysteresis.tdnn import TDNNModel
from piezoid.stage import StageStepper, builtin_stage, load_stage
from piezoid.validate.loop import simulate_loop

pytestmark = pytest.mark.skipif(_jit.kernels() is None, reason="numba is not installed")

TS = 2e-4
V_RANGE = (0.0, 150.0)
PLANT = ([682.2, 2.43e5, 1.785e9], [1.0, 1371.0, 1.722e6, 2.225e9])
FIRST = {"K": 0.8, "T": 8e-4}
SECOND = {"delta": 1.34e6, "two_xi_omega": 39.0, "omega_m2": 1.67e6}
PID = {"kp": 0.05, "ki": 300.0, "kd": 1e-6, "kb": 2000.0, "tau_f": 1e-4}
#: Rounding-level agreement where no branch can flip (see the module docstring).
RTOL = 1e-9


def _docs() -> dict[str, dict]:
    """One controller document per law variant the kernels implement."""
    blocks = {
        "Cd": {"b": [-0.2, 0.05, 0.12], "a": [1.0, -1.6, 0.68]},
        "Ct": {"b": [3e-2, 3e-2], "a": [1.0, -1.0]},
    }
    pv = {"method": "pavpf", "gains": {}, "continuous": {"Cd": 0, "Ct": 0}}
    pv["discrete"] = {"blocks": blocks}
    obs = {"full_plant": {"num": PLANT[0], "den": PLANT[1]}}
    rc = {"N": 100, "m1": 7, "m2": 0, "alpha": 0.99, "kR": 0.6}
    return {
        "pavpf": pv,
        "pid": {"method": "pid", "gains": PID},
        "pid-type1": {
            "method": "pid",
            "gains": {**PID, "kf": 0.02, "ka": 1e-5},
            "discrete": {"blocks": {"H": {"b": [0.2, 0.2], "a": [1.0, -0.6]}}},
        },
        "multirate": {"method": "multirate", "gains": {**PID, "N": 5}},
        "rc-alpha": {"method": "rc", "gains": rc, "extra": {"pid_gains": PID}},
        "rc-q2": {"method": "rc", "gains": {**rc, "q_order": 2}, "extra": {"pid_gains": PID}},
        "rc-m0": {"method": "rc", "gains": {**rc, "m1": 0}, "extra": {"pid_gains": PID}},
        "smc": {
            "method": "smc",
            "gains": {"lam": 300.0, "eta": 50.0, "tau": 2e-3, "phi": 0.3, "ki": 100.0},
            "extra": {"first_order": FIRST},
        },
        "smc-obs": {
            "method": "smc",
            "gains": {"lam": 300.0, "eta": 50.0, "tau": 2e-3, "phi": 0.3, "omega_o": 600.0},
            "extra": {"first_order": FIRST, **obs},
        },
        "smc2-obs": {
            "method": "smc",
            "gains": {"lam": 400.0, "eta": 2e4, "tau": 1e-3, "phi": 50.0, "omega_o": 600.0},
            "extra": {"sliding_surface": "second_order", "second_order": SECOND, **obs},
        },
        "backstepping": {
            "method": "backstepping",
            "gains": {"k1": 800.0, "k2": 3000.0, "ki": 1e5, "beta": 500.0},
            "extra": {"second_order": SECOND},
        },
        "backstepping-obs": {
            "method": "backstepping",
            "gains": {"k1": 800.0, "k2": 3000.0, "ki": 1e5, "beta": 500.0, "omega_o": 600.0},
            "extra": {"second_order": SECOND, **obs},
        },
    }


DOCS = _docs()


def _signals(n: int = 3000, seed: int = 3) -> tuple[np.ndarray, ...]:
    t = np.arange(n) * TS
    r = 30 + 20 * np.sin(2 * np.pi * 7 * t) + 5 * np.sin(2 * np.pi * 31 * t)
    rng = np.random.default_rng(seed)
    y = r - 2.0 * np.sin(2 * np.pi * 3 * t + 0.4) + 0.05 * rng.standard_normal(n)
    rdot = np.gradient(r, TS)
    return r, rdot, np.gradient(rdot, TS), y, 60 + 0.5 * (r - 30)


@pytest.mark.parametrize("name", list(DOCS))
@pytest.mark.parametrize("with_ff", [False, True])
@pytest.mark.parametrize("start", ["cold", "bumpless", "bumpless+slew"])
def test_each_law_compiled_equals_python_on_given_signals(name, with_ff, start):
    # the law alone on prescribed signals (no feedback): every branch sees the same inputs;
    # the range cuts the free drive's extremes, so it saturates at both ends now and then.
    # "bumpless": started at the present drive (FeedbackLaw.start); "+slew": under a slew
    # limit, whose rails the law saturates to
    r, rdot, rddot, y, u_ff = _signals()
    free = controller_law(DOCS[name], TS, (-1e9, 1e9), with_feedforward=with_ff)
    u_free = [free(*v) for v in zip(r, rdot, rddot, y, u_ff, strict=True)]
    lo, hi = (float(v) for v in np.quantile(u_free, [0.1, 0.9]))
    slew = 0.5 * float(np.median(np.abs(np.diff(u_free)))) / TS if "slew" in start else None
    args = (DOCS[name], TS, (lo, hi))
    kw = {"with_feedforward": with_ff, "period_samples": 90, "max_slew_v_per_s": slew}
    py = controller_law(*args, **kw)
    jit = controller_law(*args, **kw)
    if start != "cold":
        for law in (py, jit):
            law.start(float(y[0]), 0.5 * (lo + hi))
    packed = law_pack(jit)
    assert packed is not None
    want = np.array([py(*v) for v in zip(r, rdot, rddot, y, u_ff, strict=True)])
    got = np.empty_like(r)
    _jit.kernels().law_run(*packed, r, rdot, rddot, y, u_ff, got)
    if start == "cold":
        assert np.any(want == lo) and np.any(want == hi)  # both rails exercised
    else:
        assert want[0] == pytest.approx(0.5 * (lo + hi), rel=1e-12)  # the bumpless start
    if slew is not None:  # the slew rails bind, and hold
        steps = np.abs(np.diff(want))
        assert np.max(steps) <= slew * TS * (1 + 1e-12)
        assert np.any(steps >= slew * TS * (1 - 1e-9))
    np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * np.max(np.abs(want)))


def _models() -> dict[str, object]:
    r = np.linspace(0.0, 60.0, 8)
    w = np.array([0.5, 0.2, 0.15, 0.1, 0.08, 0.05, 0.04, 0.03])
    creep = CreepBank(np.array([0.01, 0.1, 1.0]), np.array([0.01, 0.02, 0.015]))
    pi = PIModel(r, w, np.zeros(8), input_offset=2.0, output_offset=-1.0)
    pi_c = PIModel(r, w, np.zeros(8), creep=creep)
    mpi = MPIModel(pi_c, np.linspace(0.0, 50.0, 6), np.array([1.0, 1.1, 1.3, 1.2, 1.5, 1.4]), 0.5)
    rd = dict(
        c0=0.3, c1=2e-6, c2=0.4, d=w, c3=2e-3, c4=3e-3, thresholds=r, initial_state=np.zeros(8)
    )
    rng = np.random.default_rng(5)
    tdnn = TDNNModel(
        w1=rng.standard_normal((6, 5 + 1 + 3)) * 0.4,
        b1=rng.standard_normal(6) * 0.1,
        w2=rng.standard_normal(6) * 0.5,
        b2=0.1,
        delays=5,
        x_range=(0.0, 150.0),
        y_range=(0.0, 90.0),
        memory_thresholds=np.array([0.1, 0.3, 0.5]),
    )
    return {
        "pi": pi,
        "pi-creep": pi_c,
        "mpi-creep": mpi,
        "rdpi": RDPIModel(**rd),
        "rdpi-clamp-creep": RDPIModel(**rd, creep=creep, max_rate=2e4),
        "tdnn": tdnn,
    }


MODELS = _models()
#: A forward model of about the laws' model gain (0.8 µm/V) for the loops on the models.
LOOP_MODEL = RDPIModel(
    c0=0.3,
    c1=2e-7,
    c2=0.3,
    d=0.4 * MODELS["rdpi"].d,
    c3=2e-3,
    c4=3e-3,
    thresholds=MODELS["rdpi"].thresholds,
    initial_state=np.zeros(8),
    creep=MODELS["rdpi-clamp-creep"].creep,
    max_rate=2e4,
)


@pytest.mark.parametrize("name", list(MODELS))
def test_each_hysteresis_stepper_compiled_equals_python(name):
    t = np.arange(4000) * TS
    x = 75 + 70 * np.sin(2 * np.pi * 4 * t) * np.exp(-t) + 3 * np.sin(2 * np.pi * 90 * t)
    py = stepper(MODELS[name], TS)
    want = np.array([py(v) for v in x])
    jit = stepper(MODELS[name], TS)
    got = np.empty_like(x)
    _jit.kernels().hyst_run(np.asarray(jit.pack(), dtype=float), x, got)
    np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * np.max(np.abs(want)))


@pytest.mark.parametrize("stage", ["stack-a", "ttp", "walking", "tests/data/stage_b.json"])
def test_stage_stepper_compiled_equals_python(stage):
    spec = load_stage(stage) if stage.endswith(".json") else builtin_stage(stage)
    ch = len(spec.actuators) - 1
    lo, hi = spec.v_min, spec.v_max
    t = np.arange(5000) * TS
    u = lo + (hi - lo) * (0.5 + 0.6 * np.sin(2 * np.pi * 9 * t) * np.sin(2 * np.pi * 0.7 * t))
    py = StageStepper(spec, 1 / TS, channel=ch, u0=lo)
    want = np.empty_like(u)
    for k, uk in enumerate(u):
        want[k] = py.output()
        py.advance(uk)
    jit = StageStepper(spec, 1 / TS, channel=ch, u0=lo)
    pv = jit.pack()
    got = np.empty_like(u)
    _jit.kernels().stage_run(pv, u, got)
    np.testing.assert_allclose(got, want, rtol=0, atol=RTOL * np.max(np.abs(want)))
    jit.unpack(pv)  # the state comes back: the Python stepper can carry on from it
    assert jit.output() == pytest.approx(py.output(), rel=RTOL)


def _loop(monkeypatch, jit: str, scale: float = 1.0, **kw):
    monkeypatch.setenv("PIEZOID_JIT", jit)
    t = np.arange(2500) * TS
    r = (30 + 20 * (1 - np.abs(2 * ((5 * t) % 1) - 1))) * scale
    return simulate_loop(r, TS, PLANT, noise_rms=0.015, period_samples=1000, **kw)


@pytest.mark.parametrize("name", [*DOCS, None])
@pytest.mark.parametrize("where", ["stage", "model"])
def test_closed_loop_compiled_equals_python(monkeypatch, name, where):
    ff = MODELS["pi"]
    kw = {"controller": None if name is None else DOCS[name], "feedforward": ff}
    if where == "stage":
        kw["stage"] = builtin_stage("stack-a")
    else:
        kw["hysteresis"] = LOOP_MODEL
    a = _loop(monkeypatch, "0", **kw)
    b = _loop(monkeypatch, "1", **kw)
    assert a.bounded and b.bounded
    if where == "model" and name is not None and name.startswith("backstepping"):
        # beta sign(e2) has no boundary layer: the loop chatters, and a chattering loop
        # amplifies a rounding difference into a different switching sequence. The Python
        # path itself moves as much when the reference is changed by 1e-15 relative, so
        # that is the yardstick; the scored figure (the RMS error) agrees to 5e-3 (the
        # Python path against itself perturbed: 1.3e-3).
        c = _loop(monkeypatch, "0", scale=1 + 1e-15, **kw)
        own = float(np.max(np.abs(c.y - a.y)))
        assert 0 < float(np.max(np.abs(b.y - a.y))) <= 10 * own
        rmse = [float(np.sqrt(np.mean((v.r - v.y)[500:] ** 2))) for v in (a, b)]
        assert rmse[1] == pytest.approx(rmse[0], rel=5e-3)
        return
    np.testing.assert_allclose(b.y, a.y, rtol=0, atol=RTOL * np.max(np.abs(a.y)))
    np.testing.assert_allclose(b.u, a.u, rtol=0, atol=RTOL * (V_RANGE[1] - V_RANGE[0]))


def test_delayed_plant_loop_compiled_equals_python(monkeypatch):
    kw = {"controller": DOCS["pid"], "delay_s": 2.6 * TS}
    a = _loop(monkeypatch, "0", **kw)
    b = _loop(monkeypatch, "1", **kw)
    np.testing.assert_allclose(b.y, a.y, rtol=0, atol=RTOL * np.max(np.abs(a.y)))


def test_unbounded_loop_is_cut_the_same_way(monkeypatch):
    # far too much gain: both paths stop at the same sample and fill the rest with nan
    wild = {"method": "pid", "gains": {**PID, "kp": 40.0, "ki": 0.0, "kb": 0.0}}
    kw = {"controller": wild, "v_range": (-1e6, 1e6)}
    a = _loop(monkeypatch, "0", **kw)
    b = _loop(monkeypatch, "1", **kw)
    assert not a.bounded and not b.bounded
    np.testing.assert_array_equal(np.isnan(a.y), np.isnan(b.y))


def test_a_law_without_kernel_runs_in_python(monkeypatch):
    # a plug-in law (a plain callable, or a FeedbackLaw around a core piezoid does not
    # know) brings no kernel: law_pack is None and the loops run it in Python
    from piezoid.design.laws import FeedbackLaw

    assert law_pack(controller_law(DOCS["pid"], TS, V_RANGE)) is not None
    assert law_pack(lambda r, rdot, rddot, y, u_ff: 0.0) is None

    class Core:
        lo, hi = V_RANGE

        def start_at(self, y0, u0):
            pass

    assert law_pack(FeedbackLaw(Core(), lambda *a: 1.0, V_RANGE)) is None


def test_python_path_when_numba_is_absent():
    # numba made unimportable: enabled() is False and the loop still runs (in Python)
    probe = (
        "import sys; sys.modules['numba'] = None\n"
        "from piezoid import _jit\n"
        "import numpy as np\n"
        "from piezoid.validate.loop import simulate_loop\n"
        "r = np.full(200, 30.0)\n"
        "res = simulate_loop(r, 2e-4, ([1.0], [1e-3, 1.0]), controller={'method': 'pid', "
        "'gains': {'kp': 0.1, 'ki': 50.0, 'kd': 0.0, 'kb': 0.0, 'tau_f': 1e-4}})\n"
        "print(_jit.enabled(), _jit.kernels(), res.bounded)\n"
    )
    env = {**os.environ, "PIEZOID_JIT": "1"}
    r = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, env=env
    )
    assert r.stdout.split() == ["False", "None", "True"]


def test_cache_dir_falls_back_when_the_package_is_read_only(tmp_path):
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    assert _jit.cache_dir_for(pkg, env) is None  # writable: numba's own default
    # a package whose __pycache__ cannot be made (a file stands in its way: even root
    # cannot write there)
    (tmp_path / "ro").write_text("")
    ro = tmp_path / "ro"
    assert _jit.cache_dir_for(ro, {**env, "NUMBA_CACHE_DIR": "/x"}) is None  # the user's
    assert _jit.cache_dir_for(ro, env) == str(tmp_path / "xdg" / "piezoid" / "numba")
    # nor the user cache: the temporary directory
    bad = {"XDG_CACHE_HOME": str(ro)}
    assert _jit.cache_dir_for(ro, bad).endswith("piezoid-numba")


@pytest.mark.parametrize("noisy", [False, True])
def test_compiled_play_equals_the_loop_bit_for_bit(monkeypatch, noisy):
    from piezoid.hysteresis.operators import loop_clamp, play, rate_play

    t = np.arange(20_000) * TS
    x = 75 + 70 * np.sin(2 * np.pi * 3 * t)
    if noisy:
        x = x + 0.05 * np.random.default_rng(0).standard_normal(x.size)
    r = np.linspace(0, 70, 10)
    y0 = np.linspace(-5, 5, 10)
    monkeypatch.setenv("PIEZOID_JIT", "1")
    out, last = play(x, r, y0)
    want = loop_clamp(x[:, None] - r, x[:, None] + r, y0)
    np.testing.assert_array_equal(out, want)  # max and min only: no rounding at all
    np.testing.assert_array_equal(last, want[-1])
    rate = np.abs(np.diff(x, prepend=x[0])) / TS
    got, _ = rate_play(x, r, 2e-4, 3e-4, TS, y0)
    want = loop_clamp((x - 2e-4 * rate)[:, None] - r, (x + 3e-4 * rate)[:, None] + r, y0)
    np.testing.assert_array_equal(got, want)
    monkeypatch.setenv("PIEZOID_JIT", "0")  # the numpy kernels: the same numbers
    np.testing.assert_array_equal(rate_play(x, r, 2e-4, 3e-4, TS, y0)[0], got)
    np.testing.assert_array_equal(play(x, r, y0)[0], out)


@pytest.mark.parametrize("stage", [None, "walking"])
@pytest.mark.parametrize("rc", [False, True])
def test_walking_hybrid_loop_compiled_equals_python(monkeypatch, stage, rc):
    from piezoid.design.velocity_ff import LinearStepper, hybrid_law, run_hybrid
    from piezoid.stage import EQ11

    ts = 1e-4
    gains = {"kp": 2e-3, "ki": 0.5, "kd": 0.0, "kb": 50.0, "tau_f": ts, "kf": 1e-4, "ka": 1e-8}
    h = {"H": {"b": [0.2, 0.2], "a": [1.0, -0.6]}}
    doc = {"method": "pid", "gains": gains, "discrete": {"blocks": h}, "extra": {}}
    if rc:
        rc_g = {"N": 400, "m1": 5, "m2": 0, "alpha": 0.99, "kR": 0.5, "q_order": 1}
        doc = {**doc, "method": "rc", "gains": rc_g, "extra": {"pid_gains": gains}}
    t = np.arange(4000) * ts
    r = 50 * (1 - np.cos(2 * np.pi * 2.5 * t))
    rdot = 50 * 2 * np.pi * 2.5 * np.sin(2 * np.pi * 2.5 * t)
    runs = []
    for jit in ("0", "1"):
        monkeypatch.setenv("PIEZOID_JIT", jit)
        plant = (
            LinearStepper(*EQ11, ts)
            if stage is None
            else StageStepper(builtin_stage(stage), 1 / ts)
        )
        law = hybrid_law(doc, ts)
        runs.append(run_hybrid(law, plant, r, rdot, ts, noise_rms=0.006, quantum=0.001))
    a, b = runs
    assert a.bounded and b.bounded
    np.testing.assert_allclose(b.y, a.y, rtol=0, atol=RTOL * np.max(np.abs(a.y)))
    np.testing.assert_allclose(b.u, a.u, rtol=0, atol=RTOL * 20)
