"""Headless test set-up: matplotlib without a display; the end-to-end tests marked ``slow``.

``make test-fast`` (``pytest -m "not slow"``) runs everything but the modules below, which
run whole experiments (scenarios, fault matrices, sweeps, interrupted processes,
notebooks); CI and ``make test`` run them all."""

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

#: The test modules that run experiments end to end.
SLOW_MODULES = {
    "test_ankle_ilc",
    "test_ankle_ilc_faults",
    "test_ankle_ilc_stability",
    "test_ankle_self_paced",
    "test_ankle_self_paced_faults",
    "test_baseline",
    "test_ets_marse_vdc",
    "test_ets_marse_vdc_faults",
    "test_fault_matrices",
    "test_hman_path",
    "test_hman_path_faults",
    "test_interrupt",
    "test_knee_patient",
    "test_knee_self_paced",
    "test_nothing_lost",
    "test_notebooks",
    "test_population",
    "test_riener_edrich",
    "test_scenes",
    "test_sweep",
    "test_synthetic_self_paced",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.stem in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
