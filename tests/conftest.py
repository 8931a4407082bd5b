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


#: Test files that take longest, longest first (measured: bench/results/setup.md,
#: "Test suite"). Under ./vtopa test (pytest-xdist, --dist loadfile
#: --no-loadscope-reorder) files go to the workers in collection order, so these
#: start first and the short files fill in around them: no worker is left with one
#: long file at the end while the other idles.  The order of tests inside a file,
#: and the serial order (no xdist), stay as they are.
LONGEST_FIRST = [
    "test_campaign_run.py", "test_vision_pipeline.py", "test_hardening.py", "test_optimizer.py",
    "test_cli_truth.py", "test_campaign_outdir.py", "test_hardening_ns3.py", "test_sim_radio.py",
    "test_api.py", "test_harness_cli.py", "test_packaging.py", "test_report.py", "test_sim_measurement.py",
    # added after the measurement: ns-3 with several UAVs (1.5-2 min under load), the vision
    # families and renderers, optimize --spec-out's case-C run
    "test_multi_uav_ns3.py", "test_vision_families.py", "test_vision_endtoend.py",
    "test_vision_mitsuba.py", "test_spec_out.py", "test_multi_uav_campaign.py", "test_cosim_ns3.py",
]


def pytest_collection_modifyitems(config, items):
    if not hasattr(config, "workerinput"):
        return  # not an xdist worker
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: file order kept
