"""A user reference named like a standard one neither replaces it nor borrows its scoring."""

from __future__ import annotations

import numpy as np
import pytest

import piezoid.validate.report as report
from piezoid.validate.run import report_from_documents

TS = 1e-4


class _Refs(Exception):
    def __init__(self, refs):
        self.refs = refs


@pytest.mark.parametrize("stem", ["triangle_5hz", "step", "steps_slow"])
def test_user_reference_keeps_apart_from_the_standard_ones(tmp_path, monkeypatch, stem):
    wn = 2 * np.pi * 800.0  # a 2 um/V plant at 800 Hz: only its DC gain and ts matter here
    plant = {"provenance": {"dt_s": TS}, "tf": {"num": [2.0 * wn**2], "den": [1.0, wn, wn**2]}}
    t = np.arange(500) * TS
    r = 20.0 + 5.0 * np.sin(2 * np.pi * 7.0 * t)  # 7 Hz: not the standard 5 Hz triangle
    path = tmp_path / f"{stem}.csv"
    path.write_text("t,ref\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(t, r, strict=True)))

    def capture(*args, refs, **kwargs):
        raise _Refs(refs)

    monkeypatch.setattr(report, "run_validation", capture)
    with pytest.raises(_Refs) as got:
        report_from_documents(
            plant_doc=plant,
            controllers=[],
            hysteresis_docs=[],
            names={"plant": "p.json", "controllers": [], "hysteresis": []},
            stage=None,
            reference_path=str(path),
            noise_rms=0.0,
            seed=0,
            criteria={},
        )
    refs = got.value.refs
    standard = report.references(TS, 1.0, 2.0)
    key = f"file {stem}"
    np.testing.assert_array_equal(refs[key], r)  # the file, under its own visible name
    assert not key.startswith("step") and key not in standard
    if stem in standard:  # the standard reference is still the standard one
        assert refs[stem].size == report.references(TS, 0, 1, step_accel=1.0)[stem].size
