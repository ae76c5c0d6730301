"""Shared fixtures: where the read-only shared data lives, and a fresh rng per test."""

from pathlib import Path

import numpy as np
import pytest

PROJECT = Path(__file__).resolve().parents[1]
SHARED_DATA = PROJECT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data beside the project (read-only; never copied into the project)."""
    if not SHARED_DATA.is_dir():
        raise FileNotFoundError(f"shared data folder {SHARED_DATA} is missing")
    return SHARED_DATA


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20181121)
