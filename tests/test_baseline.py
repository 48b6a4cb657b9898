"""Every packaged scenario of every experiment, shortened (``baseline.SHORTEN``), gives the
results recorded before the skeleton's refactoring (``tests/data/baseline_short.json``):
every array bitwise, every meta entry that does not measure the machine. The full-length
scenarios are compared on demand: ``python tests/baseline.py --check --full``."""

import json

import pytest
from baseline import SHORT_FILE, SHORTEN, Differences, Fingerprint, RunPackaged

RECORDED = json.loads(SHORT_FILE.read_text())


def test_every_packaged_scenario_has_a_recorded_baseline():
    from rehab_drake.diagrams.registry import Experiments

    packaged = {
        (name, path.name)
        for name, experiment in Experiments().items()
        for path in experiment.scenario_file.parent.glob("*.yaml")
    }
    assert packaged == set(SHORTEN)
    assert set(RECORDED) == {f"{name}:{file_name}" for name, file_name in SHORTEN}


@pytest.mark.parametrize("key", sorted(RECORDED))
def test_results_are_those_recorded_before_the_refactoring(key):
    name, file_name = key.split(":")
    now = Fingerprint(RunPackaged(name, file_name, SHORTEN[(name, file_name)]))
    assert Differences(RECORDED[key], now) == []


def test_a_moved_result_is_seen():
    """The comparison can fail: one sample nudged by one unit in the last place, or a meta
    entry changed, is a difference."""
    import numpy as np

    from rehab_drake.common.results import Results

    r = Results({"x": np.linspace(0.0, 1.0, 5)}, meta={"stops": 0, "wall_s": 1.0})
    recorded = Fingerprint(r)
    nudged = Results({"x": r["x"].copy()}, meta={"stops": 0, "wall_s": 2.0})
    assert Differences(recorded, Fingerprint(nudged)) == []  # the wall time is the machine's
    nudged["x"][2] = np.nextafter(nudged["x"][2], 2.0)
    (line,) = Differences(recorded, Fingerprint(nudged))
    assert line.startswith("x: float64[5] sum 2.5 -> float64[5] sum 2.5")
    assert Differences(recorded, Fingerprint(Results({"x": r["x"]}, meta={"stops": 1}))) == [
        "meta stops: 0 -> 1"
    ]
