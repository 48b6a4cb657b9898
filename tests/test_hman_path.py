"""Paper 003's first experiment on the H-MAN (sections 4.1-4.5) through its real builder
(``rehab_drake.diagrams.hman_path``), shortened to 5 cycles."""

import numpy as np
import pytest

from rehab_drake.common.config import ConfigError, ConfigToYaml
from rehab_drake.diagrams.hman_path import (
    SCENARIO_FILE,
    HmanPathScenario,
    LoadHmanPathScenario,
    MeasureHmanPath,
    RunHmanPath,
    WriteHmanPathFigures,
)
from rehab_drake.diagrams.registry import Experiments


def _run(**fields):
    scenario = LoadHmanPathScenario(data="\n".join(f"{k}: {v}" for k, v in fields.items()))
    r = RunHmanPath(scenario)
    return scenario, r, MeasureHmanPath(r, scenario)


@pytest.fixture(scope="module")
def assistive():
    return _run(mode="assistive", controller="adaptive", cycles=5)


@pytest.fixture(scope="module")
def assistive_fixed():
    return _run(mode="assistive", controller="fixed", cycles=5)


def test_packaged_yaml_is_the_defaults_and_the_experiment_is_registered():
    assert ConfigToYaml(LoadHmanPathScenario()) == ConfigToYaml(HmanPathScenario())
    assert Experiments()["hman-path"].scenario_file == SCENARIO_FILE


def test_assistive_adaptive_reaches_the_desired_force_on_the_path(assistive, tmp_path):
    scenario, r, m = assistive
    assert len(m.normal_error) == 5 and scenario.desired_force == -2.0
    # cycle 1 follows eq. 25 unchanged: the user (on the robot's circle) pulls little;
    # the learning then brings the cycle mean to -2 N (measured: +1.02 in cycle 1, -1.991
    # in cycle 5, -1.998 in cycle 20)
    assert m.tangential_force[0] > 0.0
    assert abs(m.tangential_force[-1] - (-2.0)) < 0.05
    assert np.all(np.abs(m.tangential_force[2:] + 2.0) < 0.25)
    # the robot ahead of the user by about f_hdt / K_h = 1 cm along the tangent
    assert 0.008 < r["offset"][r["cycle"] == 4].mean() < 0.02
    # the normal error stays small (paper: < 0.3 cm on average)
    assert np.all(m.normal_error < 0.3)
    for name in ("controller_faults", "learner_faults", "learner_stops"):
        assert r.meta[name] == 0, name
    assert not r.has_nan()
    files = WriteHmanPathFigures(r, scenario, m, tmp_path)
    assert [f.name for f in files] == ["hman_path_assistive_adaptive.png"]
    assert files[0].stat().st_size > 50_000


def test_fixed_impedance_does_not_reach_the_desired_force(assistive, assistive_fixed):
    scenario, r, m = assistive_fixed
    assert scenario.robot_omega == pytest.approx(2 * np.pi * 1.07)
    np.testing.assert_allclose(r["K"], 0.0, atol=1e-9)
    np.testing.assert_allclose(r["D"], 0.0, atol=1e-9)
    # the robot 7 % faster than the user drifts ahead: the force grows over the first cycles
    # (measured cycle means -2.7, -11.2, -16.9, -19.6, -18.9 N; it swings back as the
    # phase gap passes half a cycle, over 14 cycles)
    assert np.all(np.diff(m.force_error[:4]) > 0)
    assert m.force_error[-1] > 5 * assistive[2].force_error[-1]
    assert abs(m.tangential_force[-1] + 2.0) > 1.0


@pytest.mark.parametrize(
    "data, field",
    [
        ("mode: fast", "mode"),
        ("controller: pid", "controller"),
        ("cycles: 0", "cycles"),
        ("amplitude: 0.5", "amplitude"),
        ("time_step: 0.002", "time_step"),
        ("learner: {desired_force: 1.0}", "learner.desired_force"),
        ("human: {stiffness_x: -1.0}", "stiffness_x"),
        ("impedance: {kp: 0.0}", "kp"),
        ("plant_config: {time_step: 0.0007}", "plant_config.time_step"),
        ("gain: 2", "gain"),
    ],
)
def test_bad_scenario_fields_name_the_field(data, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        LoadHmanPathScenario(data=data)
