"""The safety layer of paper 000's gate on the 3-PRS (the fault matrix's rows are
``test_fault_matrices``'): the matrix's onsets, the soft stop to the rest pose, the default
run unchanged by the (idle) supervisor, the injector absent without faults and the
scenario's checks."""

import dataclasses as dc

import numpy as np
import pytest

from rehab_drake.common.config import ConfigError
from rehab_drake.diagrams.ankle_self_paced import (
    AnkleFaultScenario,
    AnkleRestCommand,
    AnkleSensorFault,
    FitAnkleRdmp,
    LoadAnkleSelfPacedScenario,
    MakeAnkleSelfPacedDiagram,
    MeasureAnkleFaultTrial,
    PrepareAnkleFaultTrials,
    RunAnkleFaultTrial,
    RunAnkleSelfPaced,
)
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics

#: A short run: three demonstrations, stage 3 of 5 s (the first reversal near 1 s).
SHORT = "n_demonstrations: 3\nstage3_duration: 5.0\n"
ONSET = 0.5  # s: the dorsiflexion, before the injured ankle's moment leaves the band


@pytest.fixture(scope="module")
def short():
    return LoadAnkleSelfPacedScenario(data=SHORT)


@pytest.fixture(scope="module")
def prepared(short):
    return PrepareAnkleFaultTrials(short)


def test_the_onsets_come_from_the_fault_free_run():
    """Four onsets: the dorsiflexion, the first reversal (the gate's own reaction), moving
    back, and dorsiflexing again; read from nu's zero crossings."""
    from rehab_drake.common.results import Results
    from rehab_drake.diagrams.ankle_self_paced.faults import AnkleFaultOnsets

    t = np.round(np.arange(0.0, 12.005, 0.01), 2)
    nu = np.where((t >= 1.05) & (t < 6.62), -1.0, 1.0)
    assert AnkleFaultOnsets(Results(dict(time=t, nu=nu))) == [0.5, 1.05, 3.55, 8.62]
    assert AnkleFaultOnsets(Results(dict(time=t, nu=np.ones_like(t)))) == [0.5, 1.0, 3.5, 10.0]


def test_a_stop_comes_softly_to_rest_and_unloads_the_ankle(short, prepared):
    """The blind gate (moments clipped) lets the robot stretch the injured ankle until the
    force part trips the stop; the platform then moves to the rest pose along the quintic:
    no step in the command, the rest reached exactly, the force falling."""
    scenario = dc.replace(
        AnkleFaultScenario(short, AnkleSensorFault("saturation", ONSET)), stage3_duration=6.0
    )
    r = RunAnkleFaultTrial(scenario, prepared)
    m = MeasureAnkleFaultTrial(r)
    assert m["protective_stop"] == "force_limit" and m["unsafe_commands"] == 0 and m["force_breaches"] == 0
    k = int(np.flatnonzero(r.safety[:, 0] == 1.0)[0])
    rest = AnkleRestCommand()
    np.testing.assert_array_equal(rest, Ankle3PrsKinematics().inverse(np.array([[0.3, 0.0, 0.0]]))[0])
    q, q_dot = r.safe_command[:, :3], r.safe_command[:, 3:]
    h, rest_time = scenario.safety.time_step, scenario.safety.rest_time
    # no step: every sample's move within the rate limit; the rest starts from rest (the
    # quintic's zero velocity) and never moves faster than its peak, 1.875 |q_stop - rest| / T
    assert np.abs(np.diff(q, axis=0)).max() <= scenario.safety.rate_limit * h
    assert np.abs(q[k] - rest).max() > 0.005  # it stopped away from the rest pose ...
    assert np.abs(q_dot[k]).max() < 1e-4
    peak = 1.875 * np.abs(q[k - 1] - rest) / rest_time
    assert np.all(np.abs(q_dot[k:]) <= peak + 1e-9)
    done = k + int(round(rest_time / h)) + 1
    assert np.abs(q[done:] - rest).max() < 1e-12  # ... and came to it in rest_time
    assert np.abs(q_dot[done:]).max() < 1e-12
    force = np.linalg.norm(r.wrench[:, 3:], axis=1)
    assert force[k] > 0.8 * 130.0 - 5.0 and force[done:].max() < 0.5 * force[k]  # unloaded
    assert r.safety[-1, 0] == 1.0 and r.meta["safety_stops"] == 1  # latched, no reset


def test_the_idle_supervisor_changes_nothing_and_faults_off_add_nothing():
    """Safety on (no stop) against off: every result bitwise equal, the sent command the
    RDMP's own. With no faults listed, no injector is in the diagram."""
    text = "n_demonstrations: 2\nduration: 4.0\nstage3_duration: 3.0\n"
    on = RunAnkleSelfPaced(LoadAnkleSelfPacedScenario(data=text))
    off = RunAnkleSelfPaced(LoadAnkleSelfPacedScenario(data=text + "safety: {enabled: false}"))
    assert "safety" in on and "safety" not in off and "safe_command" not in off
    shared = list(off)
    assert {"demo_phase", "demo_force", "check_nu", "phase", "force", "nu", "z", "wrench"} <= set(shared)
    for key in shared:
        np.testing.assert_array_equal(on[key], off[key], err_msg=key)
    np.testing.assert_array_equal(on.safe_command[:, :3], on.q_ref)
    assert not np.any(on.safety[:, 0]) and on.meta["safety_stops"] == 0
    scenario = LoadAnkleSelfPacedScenario(data=text)
    _, model = FitAnkleRdmp(scenario)
    names = lambda built: {s.get_name() for s in built.station_diagram.GetSystems()}  # noqa: E731
    assert "sensor_faults" not in names(MakeAnkleSelfPacedDiagram(scenario, model))
    faulty = dc.replace(scenario, faults=AnkleSensorFault("nan", 1.0))
    assert {"sensor_faults", "safety_supervisor"} <= names(MakeAnkleSelfPacedDiagram(faulty, model))
    bare = dc.replace(scenario, safety=dc.replace(scenario.safety, enabled=False))
    assert "safety_supervisor" not in names(MakeAnkleSelfPacedDiagram(bare, model))


def test_the_packaged_yaml_holds_the_safety_defaults():
    from rehab_drake.diagrams.ankle_self_paced import AnkleSelfPacedScenario

    loaded, default = LoadAnkleSelfPacedScenario(), AnkleSelfPacedScenario()
    assert loaded.safety == default.safety and loaded.safety.enabled and loaded.safety.limit == 130.0
    assert loaded.workspace_margin == default.workspace_margin and loaded.faults == ()
    assert loaded.record_fps == pytest.approx(30.0)


def test_bad_safety_settings_name_the_field():
    for text, match in (
        ("safety: {stop_fraction: 1.5}", "stop_fraction"),
        ("safety: {region: foot}", "region"),
        ("safety: {time_step: 0.02}", "safety.time_step"),
        ("workspace_margin: 0.5", "workspace_margin"),
        (
            "faults: [{type: nan, onset: 1.0, duration: 1.0, magnitude: 0.0, channels: [6]}]",
            r"faults\[0\].channels",
        ),
        ("faults: [{type: melt, onset: 1.0, duration: 1.0, magnitude: 0.0, channels: []}]", "type"),
    ):
        with pytest.raises(ConfigError, match=match):
            LoadAnkleSelfPacedScenario(data=text)
