"""Headless test set-up: matplotlib without a display; the end-to-end tests marked ``slow``;
the tests grouped for pytest-xdist.

``make test-fast`` (``pytest -m "not slow"``) runs everything but the modules below, which
run whole experiments (scenarios, fault matrices, sweeps, interrupted processes,
notebooks); CI and ``make test`` run them all.

``make test`` runs on two workers with ``--dist loadgroup``: the tests of a module that
shares an expensive module-scoped fixture (a whole run, a fault matrix) stay on one worker
(its ``xdist_group``), so the fixture is computed once; the tests of ``FREE_MODULES``, each
an independent run, and each experiment's fault matrix (``test_fault_matrices``' ``matrix``
parameter) are spread over the workers."""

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
    "test_knee_self_paced",
    "test_nothing_lost",
    "test_notebooks",
    "test_population",
    "test_riener_edrich",
    "test_scenes",
    "test_sweep",
    "test_synthetic_self_paced",
}


#: The modules whose tests share no module-scoped fixture: each test may run on any worker.
FREE_MODULES = {"test_baseline", "test_interrupt", "test_notebooks"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        stem = item.path.stem
        if stem in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
        params = getattr(getattr(item, "callspec", None), "params", {})
        if stem in FREE_MODULES or (stem == "test_fault_matrices" and "matrix" not in params):
            continue
        group = f"{stem}:{params['matrix']}" if stem == "test_fault_matrices" else stem
        item.add_marker(pytest.mark.xdist_group(group))
