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


#: Seconds each test file took on its worker (tests/ at 82e2623, ./vtopa test -q on 2 cores
#: loaded by other work, load average 5-8, so about 2.6x the idle figures; setup +
#: call + teardown of its tests; test_campaign_inputs.py is the part split off
#: test_campaign_run.py).  Under ./vtopa test (pytest-xdist, --dist loadfile
#: --no-loadscope-reorder) files go to the workers in collection order, each worker
#: holding the file it runs and the next; sorted longest first (longest processing
#: time first), the two workers' totals came within 0.1 % of each other in a replay of
#: that measurement (1472 s and 1471 s), where the alphabetical order with only the
#: longest files first left them 55 s apart.  Since then the campaign files, test_api,
#: test_cli_truth, test_sim_radio and test_service run shorter ns-3 runs and draw figures
#: only where they check them: their figures are the old ones scaled by their measured CPU
#: time after / before (user + sys of pytest and its children, each file alone, back to back).
#: A file not listed counts as 30 s.  The order
#: of tests inside a file, and the serial order (no xdist), stay as they are.
MEASURED_SECONDS = {
    "test_campaign_run.py": 185, "test_vision_pipeline.py": 314, "test_campaign_outdir.py": 100,
    "test_airtime_ns3.py": 157, "test_campaign_inputs.py": 110, "test_sim_errors.py": 137,
    "test_cosim_ns3.py": 131, "test_sim_radio.py": 101, "test_api.py": 59, "test_optimizer.py": 92,
    "test_multi_uav_ns3.py": 88, "test_cli_truth.py": 36, "test_multi_uav.py": 77,
    "test_packaging.py": 70, "test_spec_out.py": 57, "test_sim_measurement.py": 55,
    "test_hardening_ns3.py": 54, "test_hardening.py": 44, "test_report_browser.py": 42,
    "test_vision_families.py": 42, "test_harness_cli.py": 38, "test_fuzz_inputs.py": 37,
    "test_los.py": 37, "test_report.py": 37, "test_fuzz_scenario.py": 36,
    "test_optimizer_ns3.py": 35, "test_airtime.py": 32, "test_cosim.py": 31,
    "test_campaign_config.py": 30, "test_vision_mitsuba.py": 30, "test_vision_render.py": 26,
    "test_plotstyle.py": 26, "test_metrics.py": 24, "test_sim_geometry.py": 20,
    "test_rltopa.py": 19, "test_multi_uav_campaign.py": 17, "test_notebook.py": 16,
    "test_vision_carfit.py": 11, "test_dcf.py": 8, "test_manifest.py": 6,
    "test_vision_endtoend.py": 6, "test_ns3_cache.py": 6, "test_scenes.py": 4,
    "test_vision_camera.py": 3, "test_metrics_workloads.py": 2, "test_vision_views.py": 1,
    "test_campaign_aggregate.py": 0, "test_vision_backends.py": 0,
    # added since, measured alone on the loaded machine
    "test_service.py": 69, "test_figures_cache.py": 19, "test_mac_counters.py": 25,
    "test_vision_parallax.py": 98, "test_vision_shadow_witness.py": 68,
    "test_vision_false_ues.py": 37, "test_bench_airtime.py": 4,
}
UNMEASURED_SECONDS = 30
#: The files by measured time, longest first (the order the workers get them in).
LONGEST_FIRST = sorted(MEASURED_SECONDS, key=lambda name: -MEASURED_SECONDS[name])


def pytest_collection_modifyitems(config, items):
    if not hasattr(config, "workerinput"):
        return  # not an xdist worker
    # stable: a file's tests keep their order, files of equal time their collection order
    items.sort(key=lambda item: -MEASURED_SECONDS.get(item.path.name, UNMEASURED_SECONDS))
