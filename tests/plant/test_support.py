"""What an FRF supports: point count, poles above the data, resolution of resonances."""

from __future__ import annotations

import numpy as np
import pytest

from piezoid.errors import FitError
from piezoid.plant.frf import FRF
from piezoid.plant.identify import fit_plant
from piezoid.plant.invfreqs import freqresp
from piezoid.plant.support import (
    FAST_POLE_FACTOR,
    TooFewPointsError,
    check_fit_support,
    fast_pole_problem,
    independent_points,
    n_parameters,
    resolution_warnings,
)

#: Zhu et al. 2024 Eq. 14 (stack-a's truth): a resonance near 207 Hz with zeta about 0.015.
NUM = [682.2, 2.43e5, 1.785e9]
DEN = [1.0, 1371.0, 1.722e6, 2.225e9]
#: Li et al. 2019 Eq. 11: a walking drive, one pole at s = 0.
LI_NUM = [1.144e17, 1.559e21]
LI_DEN = [1.0, 4460.0, 5.279e7, 1.431e11, 5.181e14, 8.615e17, 0.0]


def _frf(f: np.ndarray, num=NUM, den=DEN) -> FRF:
    return FRF(f, freqresp(num, den, 2 * np.pi * f), None, "file")


def test_parameter_count_includes_a_fitted_delay():
    assert n_parameters(2, 3) == 6
    assert n_parameters(1, 6) == 8
    assert n_parameters(2, 3, "auto") == 7
    assert n_parameters(2, 3, 1e-4) == 6  # a fixed delay is not fitted


def test_repeated_or_empty_points_are_not_independent():
    f = np.array([10.0, 10.0, 20.0, 30.0, 40.0])
    h = np.array([1.0, 1.0, 0.0, np.nan, 1j])
    # 10 Hz twice counts once, a zero and a NaN response count not at all
    assert independent_points(f, h) == 2


def test_three_points_for_six_parameters_are_refused_with_the_counts():
    frf = _frf(np.array([50.0, 400.0, 1500.0]))
    with pytest.raises(TooFewPointsError, match=r"^3 independent frequency points \(50-1500 Hz\) "
                       r"for 6 parameters \(nb=2, na=3\)"):  # fmt: skip
        fit_plant(frf, 2, 3)
    assert TooFewPointsError.exit_code == 2
    check_fit_support(frf.freq_hz, frf.h, 0, 1)  # two parameters: enough


def test_as_many_points_as_parameters_fit_the_truth():
    frf = _frf(np.geomspace(20.0, 1000.0, 6))
    pf = fit_plant(frf, 2, 3)
    # noiseless data of the model's own order: the fit is exact to the iteration tolerance
    np.testing.assert_allclose(pf.fit.den, DEN, rtol=1e-6, atol=0)


def test_fast_pole_is_named_and_refused():
    f_max = 100.0
    # poles at 2 Hz and 5 kHz (50 x f_max); a pole exactly at the limit is allowed
    den = np.poly([-2 * np.pi * 2.0, -2 * np.pi * 5000.0])
    msg = fast_pole_problem(den, f_max)
    assert msg is not None and msg.startswith("fitted pole at 5e+03 Hz, above 10 x the highest")
    assert "--allow-fast-poles" in msg
    at_limit = np.poly([-2 * np.pi * FAST_POLE_FACTOR * f_max * (1 - 1e-9)])
    assert fast_pole_problem(at_limit, f_max) is None


def test_integrators_and_slow_poles_stay_legal():
    assert fast_pole_problem(np.array(LI_DEN), 1000.0) is None
    frf = _frf(np.geomspace(5.0, 1000.0, 30), LI_NUM, LI_DEN)
    pf = fit_plant(frf, 1, 6, weights="inv-mag2")
    # the walking drive's integrator is fitted near s = 0 without a fast-pole refusal
    assert np.min(np.abs(np.roots(pf.fit.den))) < 1e-3


def test_fit_with_a_pole_far_above_the_data_is_refused_or_kept_by_flag():
    # stack-a's plant measured only over 0.5-5 Hz (1 % noise): flat there, so the fit puts
    # a pole near 180 Hz and invents a resonance near 2 Hz; neither is in the data
    f = np.linspace(0.5, 5.0, 9)
    rng = np.random.default_rng(0)
    noise = 1 + 0.01 * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    frf = FRF(f, _frf(f).h * noise, None, "file")
    with pytest.raises(FitError, match=r"above 10 x the highest measured frequency 5 Hz"):
        fit_plant(frf, 2, 3)
    kept = fit_plant(frf, 2, 3, allow_fast_poles=True)
    assert any(w.endswith("the data do not determine it (kept on request)") for w in kept.warnings)


def test_coarse_grid_warns_with_the_half_power_point_count():
    coarse = np.geomspace(5.0, 1500.0, 50)
    warnings = resolution_warnings(coarse, DEN)
    assert len(warnings) == 1
    w = warnings[0]
    assert w.startswith("resonance at 20") and "is under-resolved: " in w
    # ζ 0.015 at 207 Hz: a half-power band of ±3 Hz; the 12 % log spacing puts <= 1 point in it
    n = int(w.split("under-resolved: ")[1].split()[0])
    assert n <= 1


def test_dense_grid_around_the_resonance_gives_no_warning():
    f = np.union1d(np.geomspace(5.0, 1500.0, 50), np.arange(190.0, 230.0, 1.0))
    assert resolution_warnings(f, DEN) == []


def test_resonance_outside_the_measured_range_is_not_judged():
    assert resolution_warnings(np.geomspace(1.0, 100.0, 20), DEN) == []
