"""Bootstrap intervals of hysteresis fits: coverage on a known PI model, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.data import Log
from piezoid.hysteresis.bootstrap import (
    block_length,
    block_residuals,
    bootstrap_hysteresis,
    bootstrap_pi,
)
from piezoid.hysteresis.fitting import fit_log
from piezoid.hysteresis.pi import PIModel, equal_thresholds, fit_pi
from piezoid.signals import time_vector, two_tone

DT = 1e-3
#: Issue 14: 90 % intervals should cover about 90 % of the true weights; the test allows
#: 70 % so that 66 intervals from 6 noise seeds fail only by a real bias, not by chance.
COVERAGE_MIN = 0.7
SEEDS = range(6)


def _truth_and_input() -> tuple[PIModel, np.ndarray]:
    u = two_tone(time_vector(4.0, 1 / DT), 60.0, 25.0)
    r = equal_thresholds(u, 10)
    w = np.array([0.6, 0.12, 0.09, 0.07, 0.06, 0.05, 0.04, 0.04, 0.03, 0.03])
    return PIModel(r, w, np.zeros(10), 0.0, 2.0), u


def _log(u: np.ndarray, y: np.ndarray) -> Log:
    return Log.from_arrays(u, y, DT, source="boot.csv")


def test_ninety_percent_intervals_cover_the_true_weights() -> None:
    truth, u = _truth_and_input()
    y0 = truth.predict(u)
    hits, total = 0, 0
    for seed in SEEDS:
        y = y0 + 0.05 * np.random.default_rng(100 + seed).standard_normal(u.size)
        fit = fit_pi(u, y, n_operators=10)
        unc = bootstrap_pi(u, y, fit.model, DT, 200, level=0.9, seed=seed)
        lo = np.array(unc.params["weights"]["low"] + [unc.params["output_offset"]["low"]])
        hi = np.array(unc.params["weights"]["high"] + [unc.params["output_offset"]["high"]])
        true = np.concatenate([truth.weights, [truth.output_offset]])
        hits += int(np.sum((lo <= true) & (true <= hi)))
        total += true.size
    assert hits / total >= COVERAGE_MIN, f"coverage {hits}/{total}"


def test_intervals_narrow_with_less_noise_and_contain_the_estimate() -> None:
    truth, u = _truth_and_input()
    widths = []
    for sigma in (0.2, 0.02):
        y = truth.predict(u) + sigma * np.random.default_rng(0).standard_normal(u.size)
        fit = fit_pi(u, y)
        unc = bootstrap_pi(u, y, fit.model, DT, 100, seed=3)
        lo, hi = np.array(unc.params["weights"]["low"]), np.array(unc.params["weights"]["high"])
        assert (lo <= fit.model.weights + 1e-12).all() and (fit.model.weights <= hi + 1e-12).all()
        widths.append(float(np.mean(hi - lo)))
    # intervals scale with the noise: a tenth of the noise, about a tenth of the width
    assert widths[1] < 0.2 * widths[0]


def test_block_length_follows_residual_correlation() -> None:
    rng = np.random.default_rng(0)
    white = rng.standard_normal(8000)
    assert block_length(white) == 20  # n^(1/3)
    smooth = np.convolve(white, np.ones(200) / 200, mode="same")
    assert block_length(smooth) > 200  # correlated over ~200 samples: blocks longer
    blocks = block_residuals(white, 3, 50, np.random.default_rng(1))
    assert blocks.shape == (3, 8000)
    # every block is a run of consecutive residuals
    centred = white - white.mean()
    start = int(np.flatnonzero(np.isclose(centred, blocks[0, 50]))[0])
    assert np.allclose(blocks[0, 50:100], centred[start : start + 50])


@pytest.mark.parametrize("model", ["pi", "mpi", "rdpi"])
def test_bootstrap_of_every_model_is_deterministic_and_shaped_like_params(model: str) -> None:
    truth, u = _truth_and_input()
    y = truth.predict(u) + 0.05 * np.random.default_rng(5).standard_normal(u.size)
    log = _log(u[:1500], y[:1500])
    fit = fit_log(log, model, "forward", creep=2, n_operators=5, n_deadzones=3)
    a = bootstrap_hysteresis(fit, log, 8, seed=4, n_deadzones=3)
    b = bootstrap_hysteresis(fit, log, 8, seed=4, n_deadzones=3)
    assert a == b
    assert a["n"] == 8 and a["level"] == 0.9 and a["seed"] == 4
    p = fit.params
    for name, iv in a["params"].items():
        node = p
        for key in name.split("."):
            node = node[key]
        assert np.shape(iv["low"]) == np.shape(node) == np.shape(iv["high"]), name
        assert np.all(np.asarray(iv["low"]) <= np.asarray(iv["high"]))
    assert bootstrap_hysteresis(fit, log, 8, seed=5, n_deadzones=3) != a


def test_bad_bootstrap_options_are_refused() -> None:
    truth, u = _truth_and_input()
    fit = fit_pi(u, truth.predict(u))
    with pytest.raises(ValueError, match="--level"):
        bootstrap_pi(u, truth.predict(u), fit.model, DT, 10, level=1.5)
    with pytest.raises(ValueError, match="--bootstrap"):
        bootstrap_pi(u, truth.predict(u), fit.model, DT, -1)


def test_tdnn_ensemble_gives_a_prediction_band() -> None:
    truth, u = _truth_and_input()
    y = truth.predict(u) + 0.05 * np.random.default_rng(5).standard_normal(u.size)
    log = _log(u[:800], y[:800])
    opts = {"delays": 3, "hidden": 3, "epochs": 5}
    fit = fit_log(log, "tdnn", tdnn=opts)
    a = bootstrap_hysteresis(fit, log, 3, seed=1, tdnn=opts)
    assert a["method"] == "seed-ensemble" and a["n"] == 3 and a["params"] == {}
    band = a["prediction_band"]
    assert 0 < band["mean_width"] <= band["max_width"]
    assert a == bootstrap_hysteresis(fit, log, 3, seed=1, tdnn=opts)
