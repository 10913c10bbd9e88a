"""Shared fixtures: robots are loaded once per test session (they are immutable values)."""

from __future__ import annotations

import numpy as np
import pytest

from irb120_adapt import load_example_robot, load_irb120


@pytest.fixture(scope="session")
def irb120():
    return load_irb120()


@pytest.fixture(scope="session")
def ur5():
    return load_example_robot("ur5")


@pytest.fixture()
def rng():
    return np.random.default_rng(20261214)
