"""Shared test helpers."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

# reproducible property tests: the same examples on every machine and every run
settings.register_profile("piezoid", derandomize=True, deadline=None)
settings.load_profile("piezoid")

REPO = Path(__file__).resolve().parents[1]
DATASETS = REPO / "datasets"
SHARED = REPO.parent / "shared"


TEST_DATA = REPO / "tests" / "data"


def update_golden() -> bool:
    """True when ``PIEZOID_UPDATE_GOLDEN=1`` asks to rewrite the pinned numbers.

    Refused under ``CI=true``: a CI run must compare against the golden files, never
    regenerate them (that would make every pinned test pass by construction).
    """
    if os.environ.get("PIEZOID_UPDATE_GOLDEN") != "1":
        return False
    if os.environ.get("CI", "").lower() in ("true", "1"):
        pytest.fail("PIEZOID_UPDATE_GOLDEN=1 is refused under CI=true", pytrace=False)
    return True


def shared_path(*parts: str) -> Path:
    """A reference file: the copy in tests/data (``data/...`` parts), else ../shared, else skip.

    The small reference data (frf-cases, the measured actuator) are kept in tests/data so
    these tests run on a plain clone.
    """
    if parts and parts[0] == "data":
        local = TEST_DATA.joinpath(*parts[1:])
        if local.exists():
            return local
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"{path} not present (../shared is only on developer machines)")
    return path


@pytest.fixture
def write_csv(tmp_path: Path):
    """Write text to a CSV file in tmp_path and return its path."""

    def _write(name: str, text: str, encoding: str = "utf-8") -> Path:
        p = tmp_path / name
        p.write_text(text, encoding=encoding)
        return p

    return _write
