"""Reductions from the dominant resonance, and fit errors a user can judge (issue 25)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from frf_shapes import F_MODE_HZ, F_PAIR_POLE_HZ, nanopositioner_frf

from piezoid.artifacts import load_artifact, make_artifact, save_artifact
from piezoid.errors import ArtifactError
from piezoid.plant.fiterrors import PHASE_RMS_WARN_DEG, pointwise_errors
from piezoid.plant.frf import FRF
from piezoid.plant.identify import fit_plant, plant_body
from piezoid.plant.reduce import dominant_pair, second_order, third_order

#: Resonance frequencies of the fits agree with the true ones to 1 % (1 % noise, 302 points).
FREQ_RTOL = 0.01


def _plain(doc: dict) -> dict:
    return json.loads(json.dumps(doc, default=lambda a: np.asarray(a).tolist()))


@pytest.fixture(scope="module")
def fit45():
    f, h = nanopositioner_frf()
    full = FRF(f, h)
    return fit_plant(full.band(None, 2000.0), 4, 5, delay="auto", full=full)


def test_45_fit_finds_the_near_cancelled_pair(fit45) -> None:
    """The (4, 5) fit carries the 365 Hz pole/zero pair that nearly cancels (the fixture works)."""
    poles = np.roots(fit45.fit.den)
    f_poles = sorted(abs(p) / (2 * np.pi) for p in poles if p.imag > 0)
    assert f_poles[0] == pytest.approx(F_PAIR_POLE_HZ, rel=FREQ_RTOL)
    assert f_poles[1] == pytest.approx(F_MODE_HZ, rel=FREQ_RTOL)


def test_reductions_use_the_dominant_resonance(fit45) -> None:
    """Second and third order are built on 660 Hz, not on the near-cancelled 365 Hz pair
    (which the most lightly damped rule of schema 1 picks)."""
    num, den = fit45.fit.num, fit45.fit.den
    r2 = second_order(num, den)
    assert r2["freq_hz"] == pytest.approx(F_MODE_HZ, rel=FREQ_RTOL)
    assert r2["skipped_near_cancelled"][0]["freq_hz"] == pytest.approx(F_PAIR_POLE_HZ, rel=0.01)
    old = second_order(num, den, rule="lightest")
    assert old["freq_hz"] == pytest.approx(F_PAIR_POLE_HZ, rel=FREQ_RTOL)
    r3 = third_order(num, den)
    w3 = np.sort(np.abs(np.roots(r3["den"])))
    assert np.any(np.isclose(w3, 2 * np.pi * F_MODE_HZ, rtol=FREQ_RTOL))
    assert fit45.reduced["second_order"]["freq_hz"] == pytest.approx(F_MODE_HZ, rel=FREQ_RTOL)


def test_dominant_pair_by_contribution_without_zeros() -> None:
    """Without zeros nearby, the pair with the larger modal peak wins, not the lighter one."""
    w1, w2 = 2 * np.pi * 100.0, 2 * np.pi * 1000.0
    # in series, no zeros: 100 Hz (zeta 0.05) peaks at ~10, the lighter 1 kHz (zeta 0.01) at ~0.5
    num = [w1 * w1 * w2 * w2]
    den = np.polymul([1.0, 2 * 0.05 * w1, w1 * w1], [1.0, 2 * 0.01 * w2, w2 * w2])
    p, skipped = dominant_pair(num, den)
    assert abs(p) == pytest.approx(w1, rel=1e-6) and skipped == []


def test_reduction_departure_is_stored_and_warned(fit45) -> None:
    """The departure of each reduction from the measured magnitude, in its design band."""
    body = _plain(plant_body(fit45))
    dep = body["diagnostics"]["reductions"]
    assert dep["second_order"]["band_hz"][1] <= 1.5 * F_MODE_HZ * 1.02
    # built on the dominant mode, the reductions stay within the limit here
    assert dep["second_order"]["max_db"] < 6.0
    f, h = nanopositioner_frf()
    full = FRF(f, h)
    # a (2, 3) fit of stack-like data with an antiresonance: its no-zero reductions depart
    s = 2j * np.pi * f
    w0, wz = 2 * np.pi * 200.0, 2 * np.pi * 260.0
    g = (
        (s * s + 2 * 0.02 * wz * s + wz * wz)
        / (wz * wz)
        / ((s * s + 2 * 0.02 * w0 * s + w0 * w0) / (w0 * w0))
    )
    g = g / (1 + s / (2 * np.pi * 300.0))
    notch = fit_plant(FRF(f, g).band(None, 1000.0), 2, 3, full=FRF(f, g))
    assert any("reduction departs from the measured magnitude" in w for w in notch.notes)
    # about the designs, not the fit: kept out of the fit's warnings
    assert not any("reduction departs" in w for w in notch.warnings)
    assert full.freq_hz.size == 302


def test_pointwise_errors_and_where() -> None:
    """RMS and max of |h - ĥ|/|h|, and the frequency of the max."""
    f = np.array([1.0, 2.0, 3.0, 4.0])
    h = np.ones(4, dtype=complex)
    model = np.array([1.0, 1.1, 1.0, 0.5])
    e = pointwise_errors(f, h, model)
    assert e["rel_error_max"] == pytest.approx(0.5, abs=1e-12)
    assert e["rel_error_max_hz"] == 4.0
    assert e["rel_error_rms"] == pytest.approx(np.sqrt((0.01 + 0.25) / 4), rel=1e-12)
    assert e["mag_db_rms"] == pytest.approx(
        np.sqrt(((20 * np.log10(1.1)) ** 2 + (20 * np.log10(0.5)) ** 2) / 4), rel=1e-12
    )


def test_delay_free_fit_of_delayed_data_warns_on_phase() -> None:
    """No --delay on data with a dead time: phase rms above 20 deg warns with the hint."""
    f, h = nanopositioner_frf(noise=0.0)
    band = FRF(f, h).band(None, 6000.0)
    pf = fit_plant(band, 1, 2)
    body = _plain(plant_body(pf))
    assert body["diagnostics"]["pointwise"]["phase_deg_rms"] > PHASE_RMS_WARN_DEG
    assert any("--delay auto" in w for w in pf.warnings)
    pf_auto = fit_plant(band, 1, 2, delay="auto")
    assert not any("--delay auto" in w for w in pf_auto.warnings)


def test_plant_artifact_stores_the_whole_measured_range_and_dc(fit45) -> None:
    """measured_frf keeps all 302 points of a band fit; dc compares with the lowest points."""
    body = _plain(plant_body(fit45))
    assert len(body["frf"]["freq_hz"]) < 302 and len(body["measured_frf"]["freq_hz"]) == 302
    dc = body["diagnostics"]["dc"]
    assert dc["lowest_hz"][0] == pytest.approx(1.0, rel=1e-9)
    assert dc["ratio"] == pytest.approx(dc["model_mag"] / dc["measured_mag"], rel=1e-12)
    names = [b["band"] for b in body["diagnostics"]["bands"]]
    assert names[:2] == ["fitted", "above the fitted band"]


def test_schema_1_plant_still_reads_and_checks_with_its_rule(tmp_path, fit45) -> None:
    """An old artifact reduced on the lightest pair loads; the same reductions under schema 2
    are refused as inconsistent with tf (the rule changed with the schema)."""
    body = _plain(plant_body(fit45))
    num, den = body["tf"]["num"], body["tf"]["den"]
    old = {**body}
    old.pop("measured_frf")
    old["reduced"] = {
        "third_order": third_order(np.array(num), np.array(den), rule="lightest"),
        "second_order": second_order(np.array(num), np.array(den), rule="lightest"),
        "first_order": body["reduced"]["first_order"],
    }
    doc = _plain(make_artifact("plant-model", old))
    doc["schema"] = 1
    p = tmp_path / "old.json"
    p.write_text(json.dumps(doc))
    loaded = load_artifact(p, "plant-model")
    assert loaded["reduced"]["second_order"]["freq_hz"] == pytest.approx(F_PAIR_POLE_HZ, rel=0.01)
    doc["schema"] = 2
    p.write_text(json.dumps(doc))
    with pytest.raises(ArtifactError, match=r"disagrees with tf|missing field"):
        load_artifact(p, "plant-model")
    save_artifact(tmp_path / "new.json", make_artifact("plant-model", body))
    assert load_artifact(tmp_path / "new.json")["schema"] == 2
