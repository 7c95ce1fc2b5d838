"""Saving and loading JSON artifacts."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from piezoid.artifacts import load_artifact, make_artifact, save_artifact, write_atomic
from piezoid.errors import ArtifactError

PLANT = {
    "tf": {"num": [1.0], "den": [1.0, 2.0]},
    "frf": {"freq_hz": [1.0], "re": [1.0], "im": [0.0]},
    "reduced": {"third_order": {}, "second_order": {}, "first_order": {}},
}

finite = st.floats(allow_nan=False, allow_infinity=False)
leaf = st.one_of(st.none(), st.booleans(), st.integers(-(2**53), 2**53), finite, st.text())
tree = st.recursive(
    leaf,
    lambda c: st.one_of(
        st.lists(c, max_size=4), st.dictionaries(st.text(max_size=8), c, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=60, deadline=None)
@given(params=st.dictionaries(st.text(min_size=1, max_size=8), tree, max_size=5))
def test_roundtrip_any_content(tmp_path_factory, params):
    body = {
        "model": "pi",
        "direction": "forward",
        "params": params,
        "metrics": {"train": {}, "validation": []},
    }
    doc = make_artifact("hysteresis-model", body, provenance={"file": "x.csv"})
    path = tmp_path_factory.mktemp("a") / "m.json"
    save_artifact(path, doc)
    # storage layer only: these parameters are random, not a model (check=False)
    assert load_artifact(path, "hysteresis-model", check=False) == doc


def test_numpy_values_are_stored_as_lists(tmp_path):
    doc = make_artifact("plant-model", {**PLANT, "extra": np.arange(3.0)})
    save_artifact(tmp_path / "p.json", doc)
    assert load_artifact(tmp_path / "p.json", check=False)["extra"] == [0.0, 1.0, 2.0]


def test_same_inputs_same_bytes(tmp_path):
    for name in ("a.json", "b.json"):
        save_artifact(tmp_path / name, make_artifact("plant-model", PLANT, provenance={"n": 3}))
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()


def test_wrong_kind(tmp_path):
    save_artifact(tmp_path / "p.json", make_artifact("plant-model", PLANT))
    with pytest.raises(ArtifactError, match="is a plant-model artifact, expected hysteresis-model"):
        load_artifact(tmp_path / "p.json", "hysteresis-model")


def test_refuses_to_build_incomplete_or_nonfinite():
    with pytest.raises(ArtifactError, match=r"missing field .tf\.den."):
        make_artifact("plant-model", {**PLANT, "tf": {"num": [1.0]}})
    with pytest.raises(ArtifactError, match=r"non-finite number nan at tf\.num"):
        make_artifact("plant-model", {**PLANT, "tf": {"num": [float("nan")], "den": [1.0]}})
    with pytest.raises(ArtifactError, match="may not set 'schema'"):
        make_artifact("plant-model", {**PLANT, "schema": 2})
    with pytest.raises(ArtifactError, match="unknown artifact kind"):
        make_artifact("stage", PLANT)


def test_atomic_write_keeps_old_file_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "x.json"
    target.write_text("old")

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr("piezoid.artifacts.os.replace", boom)
    # an I/O failure is a one-line piezoid error naming the file, not an internal error
    with pytest.raises(ArtifactError, match=r"x\.json: cannot write \(disk full\)"):
        write_atomic(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]  # no temporary left behind


def test_atomic_write_missing_directory(tmp_path):
    with pytest.raises(ArtifactError, match="does not exist"):
        write_atomic(tmp_path / "nope" / "x.json", "data")


def test_loaded_document_is_plain_json(tmp_path):
    save_artifact(tmp_path / "p.json", make_artifact("plant-model", PLANT))
    raw = json.loads((tmp_path / "p.json").read_text())
    assert raw["piezoid"] == "plant-model" and raw["schema"] == 2 and "version" in raw
