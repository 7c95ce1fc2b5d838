"""Shared cases of the walking-stage tests: Li et al. 2019's Eq. 11 and its fitted FRF."""

from __future__ import annotations

import numpy as np

from piezoid.artifacts import make_artifact
from piezoid.plant.frf import FRF
from piezoid.plant.identify import fit_plant, plant_body
from piezoid.plant.invfreqs import freqresp
from piezoid.signals import grid_li2019

#: Li et al. 2019, Eq. 11 (V -> µm), with its integrator.
EQ11 = ([1.144e17, 1.559e21], [1.0, 4460.0, 5.279e7, 1.431e11, 5.181e14, 8.615e17, 0.0])
TS = 1e-4  # the paper's servo period [s]
V_RANGE = (-10.0, 10.0)  # assumed drive range [V]
SENSOR_HZ = 100.0  # the paper's sensor low-pass [Hz]


def eq11_fitted_doc(seed: int = 2019) -> dict:
    """Eq. 11's FRF on the paper's 76 frequencies with 1 % complex noise, fitted (1, 6)."""
    w = 2 * np.pi * grid_li2019()
    rng = np.random.default_rng(seed)
    noise = 0.01 * (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)) / np.sqrt(2)
    h = freqresp(*EQ11, w) * (1 + noise)
    pf = fit_plant(FRF(grid_li2019(), h), 1, 6, weights="inv-mag2")
    return make_artifact("plant-model", plant_body(pf), provenance={"dt_s": TS})


def light_controller(design, label: str) -> dict:
    """A controller document the loop laws read, without controller_body's checks (fast)."""
    from piezoid.design.common import discretise

    return {
        "method": design.method,
        "label": label,
        "gains": design.gains,
        "discrete": {"ts": TS, "blocks": discretise(design.blocks, TS)},
        "extra": design.extra,
        "stable_on_full_plant": None,
    }
