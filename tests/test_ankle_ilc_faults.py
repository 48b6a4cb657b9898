"""The ankle ILC experiment's own safety checks on a short run: the fault matrix's onsets
(its rows are ``test_fault_matrices``'), the stop's behaviour (no step, the phase and the
memory held, the platform at rest), the default run unchanged by the idle safety layer and
bad safety settings."""

import dataclasses as dc

import numpy as np
import pytest

from rehab_drake.common.config import ConfigError
from rehab_drake.diagrams.ankle_ilc import LoadAnkleIlcScenario, MakeAnkleIlcDiagram
from rehab_drake.diagrams.ankle_ilc.faults import (
    AnkleIlcSensorFault,
    MeasureAnkleIlcFaultTrial,
    RunAnkleIlcFaultTrial,
)
from rehab_drake.diagrams.ankle_ilc.metrics import PhaseStops
from rehab_drake.diagrams.ankle_ilc.run import STOP_TAIL
from rehab_drake.diagrams.registry import GetExperiment
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics

#: A short exercise: two 4 s repetitions (24.5 s in all, measured); the force passes the
#: threshold from 2.6 s to 12.5 s and from 14.3 s to 23.0 s (the phase stopping of eq. 15:
#: the adaptation), and the first repetition's offset is learned at 13.3 s.
SHORT = "repetition_time: 4.0\ndmp: {repetitions: 2}\n"


@pytest.fixture(scope="module")
def short():
    """The experiment, the short scenario, the shared DMP, its fault-free run (supervisor
    on) and the onset during the adaptation (the hooks' own choice)."""
    experiment = GetExperiment("ankle-ilc")
    hooks = experiment.faults
    scenario = experiment.load_scenario(data=SHORT)
    prepared = hooks.prepare(scenario)
    clean = hooks.run(hooks.short_scenario(scenario, ()), prepared, None)
    onsets = hooks.onsets(clean)
    return experiment, scenario, prepared, clean, onsets


def test_the_onsets_cover_the_adaptation(short):
    _, scenario, _, clean, onsets = short
    assert len(onsets) >= 3 and onsets == sorted(onsets)
    assert onsets[0] > scenario.settle_time and onsets[-1] < clean.time[-1]
    (start, end), *_ = PhaseStops(clean)
    assert start < onsets[1] < end  # the force passes the threshold, the phase slowed


def test_a_stop_rests_softly_holds_the_phase_and_the_memory_learns_nothing(short):
    """A 300 N spike during the adaptation: the supervisor stops; the joint command has no
    step (it moves at most rate_limit), reaches the soft stop's rest pose q = 0 after
    rest_time along the quintic, and the platform is home; the soft stop is pressed, so the
    phase and the memory hold, and the repetition in progress is never fitted."""
    _, scenario, prepared, clean, onsets = short
    onset = onsets[1]
    faulty = dc.replace(scenario, faults=AnkleIlcSensorFault("spike", onset))
    r = RunAnkleIlcFaultTrial(faulty, prepared)
    m = MeasureAnkleIlcFaultTrial(r)
    assert m["protective_stop"] == "force_limit" and m["unsafe_commands"] == 0
    stop, rest_time = m["stop_time_s"], scenario.safety.rest_time
    assert r.meta["simulated_s"] == pytest.approx(stop + rest_time + STOP_TAIL, abs=0.011)
    t, h = r.time, r.time[1] - r.time[0]
    q, q_dot = r.safe_command[:, :3], r.safe_command[:, 3:]
    assert np.all(np.isfinite(r.safe_command))
    assert np.abs(np.diff(q, axis=0)).max() / h <= scenario.safety.rate_limit + 1e-9  # no step
    at_rest = t >= stop + rest_time - 1e-9
    assert at_rest.any() and np.abs(q[at_rest]).max() < 1e-12 and np.abs(q_dot[at_rest]).max() < 1e-12
    assert np.abs(q[t < stop]).max() > 0.03  # it was away from rest
    assert np.abs(r.pose[-1] - Ankle3PrsKinematics().home_pose).max() < 1e-3
    # the soft stop is pressed: its nu holds the phase and suspends the memory
    after = t > stop + 0.03
    assert np.all(r.estop_mode[after] == 1) and np.all(r.nu[after, 0] == 0.0)
    assert np.ptp(r.phase[after, 0]) == 0.0 and r.phase[-1, 0] > 0.2  # mid-repetition
    assert np.abs(r.joint_command[-1]).max() < 1e-3  # the soft stop's command at rest too
    # the repetition in progress never ended, so its samples (the spike's among them) were
    # never fitted: no offset learned, where the fault-free run learned one
    assert r.repetition[-1] == 0 and not np.any(r.ilc_weights)
    assert clean.repetition[-1] == 1 and np.abs(clean.ilc_weights).max() > 1e-3


def test_the_idle_safety_layer_changes_nothing(short):
    """Supervisor on without a stop, against safety off: every signal bitwise the same; no
    fault injector without faults."""
    _, scenario, prepared, clean, _ = short
    off = dc.replace(scenario, safety=dc.replace(scenario.safety, enabled=False))
    bare = RunAnkleIlcFaultTrial(off, prepared)
    assert clean.meta["protective_stop"] == "none" and bare.meta["protective_stop"] == "none"
    assert set(clean) - set(bare) == {"safety", "safe_command"} and set(bare) <= set(clean)
    for name in bare:
        np.testing.assert_array_equal(clean[name], bare[name], err_msg=name)
    np.testing.assert_array_equal(clean.safe_command[:, :3], clean.joint_command)
    built = MakeAnkleIlcDiagram(scenario)
    assert built.injector is None and built.supervisor is not None
    assert not built.diagram.HasSubsystemNamed("sensor_faults")


@pytest.mark.parametrize(
    "text, match",
    [
        ("workspace_margin: 0.2", "workspace_margin"),
        ("safety: {region: head}", "region"),
        ("safety: {time_step: 0.02}", r"safety.time_step \(0.02\) must equal dmp.time_step"),
        (
            "faults: [{type: nan, onset: 1.0, duration: 1.0, magnitude: 0.0, channels: [6]}]",
            r"faults\[0\].channels must index the wrench, in \[0, 5\]",
        ),
        (
            "faults: [{type: spike, onset: -1.0, duration: 1.0, magnitude: 1.0, channels: []}]",
            "onset",
        ),
    ],
)
def test_bad_safety_settings_name_the_field(text, match):
    with pytest.raises(ConfigError, match=match):
        LoadAnkleIlcScenario(data=text)


def test_the_emergency_button_needs_the_supervisor():
    scenario = LoadAnkleIlcScenario(data=SHORT + "safety: {enabled: false}")
    with pytest.raises(ValueError, match="needs the supervisor"):
        MakeAnkleIlcDiagram(scenario, emergency_button_time=3.0)
