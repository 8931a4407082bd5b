"""Shared fixtures: ns-3's Python bindings and the scenario program."""

from __future__ import annotations

import pytest

from harness.ns3_bindings import load_ns, load_vtopa_models
from harness.simulate import find_scenario


@pytest.fixture(scope="session")
def ns():
    """ns-3's ``ns`` namespace (cppyy bindings of the cached ns-3 build)."""
    return load_ns()


@pytest.fixture(scope="session")
def vtopa_ns():
    """``ns`` with the project's own models (ObstacleAwarePropagationLossModel) loaded."""
    return load_vtopa_models()


@pytest.fixture(scope="session")
def scenario():
    """Path of the built scenario program."""
    return find_scenario()
