"""Shared fixtures: Table 1 parameters, the compiled model and its extracted matrices."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from analytic.params import GearParams

SHARED = Path(__file__).resolve().parents[2] / "shared" / "paper"


def _reference_path() -> Path:
    here = Path(__file__).resolve().parent / "data" / "reference.json"
    return SHARED / "reference.json" if (SHARED / "reference.json").exists() else here


@pytest.fixture(scope="session")
def reference() -> dict:
    """The paper's numbers (``shared/paper/reference.json``; a reviewed copy in tests/data)."""
    return json.loads(_reference_path().read_text())


@pytest.fixture(scope="session")
def table1() -> GearParams:
    return GearParams()


@pytest.fixture(scope="session")
def gear_model(table1):
    from gearmj.model import build_model

    return build_model(table1)


@pytest.fixture(scope="session")
def mj_system(gear_model):
    from gearmj.extract import extract_system

    return extract_system(gear_model)
