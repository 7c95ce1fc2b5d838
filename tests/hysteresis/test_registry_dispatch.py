"""``fit_log`` chooses the model by the registry entry's fitter, not by an if-chain."""

from __future__ import annotations

import dataclasses
import sys
import types

import numpy as np
import pytest

from piezoid.data import Log
from piezoid.errors import ParameterError
from piezoid.hysteresis import fitting
from piezoid.registry import HYSTERESIS_MODELS


def _log() -> Log:
    """A short loop of a made-up actuator: 0.12 um/V with a backlash-like lag."""
    t = np.arange(2000) * 1e-4
    u = 60 + 50 * np.sin(2 * np.pi * 5 * t)
    y = 0.12 * u + 0.8 * np.cos(2 * np.pi * 5 * t)
    return Log.from_arrays(u, y, 1e-4, source="made_up.csv")


def test_the_registry_entry_fitter_is_called(monkeypatch):
    log = _log()
    real = fitting.fit_pi_log
    calls = []

    def spy(lg, direction, options, info):
        calls.append((direction, options.n_operators, options.initial))
        return real(lg, direction, options, info)

    monkeypatch.setattr(fitting, "fit_pi_log", spy)
    fit = fitting.fit_log(log, "pi", "inverse", n_operators=7, initial="periodic")
    assert calls == [("inverse", 7, "periodic")]
    # the analytic inverse of the forward fit: its own training metrics, in volts
    assert fit.direction == "inverse" and len(fit.params["weights"]) == 7


def test_a_new_registry_entry_needs_no_edit_of_fit_log(monkeypatch):
    """A model added to the registry only (here a pure gain) is fitted through fit_log."""

    class Gain:
        def __init__(self, k: float) -> None:
            self.k = k

        def predict(self, x, dt=None):
            return self.k * x

    def fit_gain_log(lg, direction, options, info):
        x, target = fitting.io_for(lg, direction, options.sigma)
        k = float(np.dot(x, target) / np.dot(x, x))
        info["note"] = "least-squares gain"
        return fitting._LogFit(Gain(k), {"k": k}, x, target)

    mod = types.ModuleType("toy_gain_model")
    mod.fit_gain_log = fit_gain_log
    monkeypatch.setitem(sys.modules, "toy_gain_model", mod)
    spec = dataclasses.replace(
        HYSTERESIS_MODELS["rdpi"], name="gain", fitter="toy_gain_model:fit_gain_log"
    )
    monkeypatch.setitem(HYSTERESIS_MODELS, "gain", spec)
    fit = fitting.fit_log(_log(), "gain")
    # the gain of y = 0.12 u + (a quadrature term): least squares recovers 0.12 to ~1 %
    assert fit.params["k"] == pytest.approx(0.12, rel=0.02)
    assert fit.info["note"] == "least-squares gain" and fit.model_name == "gain"
    # fit_log's shared part still runs: ranges, input rate, training metrics
    assert fit.info["input_range"] == pytest.approx([10.0, 110.0], abs=1e-6)
    assert 0.5 < fit.train["r2"] < 1.0


def test_registry_flags_replace_the_model_names(monkeypatch):
    log = _log()
    with pytest.raises(ParameterError, match="--creep applies to pi, mpi and rdpi, not tdnn"):
        fitting.fit_log(log, "tdnn", creep="auto")
    # the default smoothing of an identified inverse comes from the entry
    assert fitting.fit_log(log, "rdpi", "inverse").info["smooth_sigma_samples"] == 2.0
    no_smooth = dataclasses.replace(HYSTERESIS_MODELS["rdpi"], inverse_smoothing=0.0)
    monkeypatch.setitem(HYSTERESIS_MODELS, "rdpi", no_smooth)
    assert fitting.fit_log(log, "rdpi", "inverse").info["smooth_sigma_samples"] == 0.0
    with pytest.raises(ParameterError, match="model must be one of pi, mpi, rdpi, tdnn"):
        fitting.fit_log(log, "prandtl")
