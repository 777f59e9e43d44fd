"""Test-wide settings: deterministic hypothesis, seeded randomness, no network."""

from __future__ import annotations

import os
import random

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

# CI profile: derandomized (the same examples every run), no deadline (shared, noisy
# machines), no example database (nothing carried between runs).
settings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", parent=settings.get_profile("ci"), max_examples=25)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(autouse=True)
def _seed_everything() -> None:
    """Seed the global generators so no test depends on the order tests run in."""
    random.seed(12345)
    np.random.seed(12345)


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator for tests that draw random configurations."""
    return np.random.default_rng(20091213)
