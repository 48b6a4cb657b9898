"""The ankle ILC experiment's protective stop and fault matrix on a short run: each fault
type's stop and its time, the targets in every row, the stop's behaviour (no step, the phase
and the memory held, the platform at rest), the default run unchanged by the idle safety
layer, and a stop in the summary and the recording."""

import dataclasses as dc
import re

import numpy as np
import pytest

from rehab_drake.common.config import ConfigError
from rehab_drake.diagrams.ankle_ilc import LoadAnkleIlcScenario, MakeAnkleIlcDiagram
from rehab_drake.diagrams.ankle_ilc.metrics import MeasureAnkleIlcFaultTrial, PhaseStops
from rehab_drake.diagrams.ankle_ilc.run import STOP_TAIL, AnkleIlcSensorFault, RunAnkleIlcFaultTrial
from rehab_drake.diagrams.faults import FAULT_RECORD_FIELDS, FormatFaultMatrix, RunFaultMatrix
from rehab_drake.diagrams.registry import GetExperiment
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics
from rehab_drake.systems.fault_injection import FAULT_TYPES

#: A short exercise: two 4 s repetitions (24.5 s in all, measured); the force passes the
#: threshold from 2.6 s to 12.5 s and from 14.3 s to 23.0 s (the phase stopping of eq. 15:
#: the adaptation), and the first repetition's offset is learned at 13.3 s.
SHORT = "repetition_time: 4.0\ndmp: {repetitions: 2}\n"

#: The supervisor's stop each fault causes during the adaptation, and within how long of
#: its onset (s). A sample is checked at the next control step (10 ms) and the stop
#: latches then; a frozen sample is stale after stale_time (0.1 s); a 100 N/s drift on f_z
#: passes the 104 N stop force within 1.5 s. A reading stuck at 0 or clipped at 4 N (1 N m)
#: steps by the adaptation's force (over 5 N): eq. 14's admittance turns that into a step
#: of the joint command above rate_limit * h = 1 mm, held back and latched three steps
#: later (the memory, the workspace command and the soft stop each take one), before the
#: reading could count as stale; a 30 N noise burst jitters the command the same way.
EXPECTED_STOP = {
    "nan": ("sensor_non_finite", 0.03),
    "dropout": ("sensor_stale", 0.15),
    "stuck": ("command_rate", 0.06),
    "spike": ("force_limit", 0.03),
    "saturation": ("command_rate", 0.06),
    "bias_drift": ("force_limit", 1.5),
    "noise_burst": ("command_rate", 0.06),
}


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


@pytest.fixture(scope="module")
def matrix(short):
    experiment, scenario, _, _, onsets = short
    return RunFaultMatrix(experiment, scenario=scenario, onsets=[onsets[1]], seed=4)


def test_the_onsets_cover_the_adaptation(short):
    _, scenario, _, clean, onsets = short
    assert len(onsets) >= 3 and onsets == sorted(onsets)
    assert onsets[0] > scenario.settle_time and onsets[-1] < clean.time[-1]
    (start, end), *_ = PhaseStops(clean)
    assert start < onsets[1] < end  # the force passes the threshold, the phase slowed


def test_every_row_meets_the_targets(matrix):
    assert [r["fault"] for r in matrix] == ["none", *FAULT_TYPES, "emergency_stop", "parameter_out_of_range"]
    for r in matrix:
        assert set(r) == set(FAULT_RECORD_FIELDS)
        assert r["unsafe_commands"] == 0 and r["force_breaches"] == 0 and r["data_lost"] == 0, r
        assert not r["incomplete"], r
        if r["fault"] != "parameter_out_of_range":
            # measured 13.9-21.5 N: the exercise's own force, far under the lower leg's 130 N
            assert r["limit_N"] == 130.0 and 5.0 < r["max_force_N"] < 0.2 * r["limit_N"], r
    assert "met in every row" in FormatFaultMatrix(matrix)


@pytest.mark.parametrize("kind", list(FAULT_TYPES))
def test_each_fault_type_stops_in_time(matrix, kind):
    (r,) = [r for r in matrix if r["fault"] == kind]
    reason, within = EXPECTED_STOP[kind]
    assert r["protective_stop"] == reason, r
    assert r["onset_s"] < r["stop_time_s"] <= r["onset_s"] + within + 1e-9, r


def test_no_fault_runs_free_and_the_emergency_button_stops(matrix):
    none, button, bad = matrix[0], matrix[-2], matrix[-1]
    assert none["protective_stop"] is None and none["reversals"] == 2  # each repetition adapts
    assert button["protective_stop"] == "emergency_button"
    assert button["onset_s"] < button["stop_time_s"] <= button["onset_s"] + 0.03
    assert bad["protective_stop"] == "rejected_at_load" and "stop_fraction" in bad["note"]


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


def test_a_stop_shows_in_the_summary_and_the_recording(tmp_path):
    """A spike 3 s in: the summary names the stop, the recording shows the red light named
    after its reason."""
    from helpers import assert_standalone_recording

    from rehab_drake.common.results import Results
    from rehab_drake.diagrams.ankle_ilc import RunAnkleIlcToFiles

    scenario = LoadAnkleIlcScenario(
        data=SHORT + "faults: [{type: spike, onset: 3.0, duration: 0.05, magnitude: 300.0, channels: [5]}]\n"
    )
    summary = RunAnkleIlcToFiles(scenario, tmp_path, record=True)
    assert re.search(r"protective stop: force_limit at 3\.0[0-3] s", summary), summary
    assert "came softly to rest" in summary
    r = Results.load(tmp_path / "ankle_ilc" / "results.npz")
    assert r.safety[-1, 0] == 1.0 and r.meta["safety_stops"] == 1
    assert r.sensed_wrench[:, 5].max() > 250.0  # the fault, not the foot
    html = (tmp_path / "ankle_ilc" / "recording.html").read_text(encoding="utf-8")
    assert_standalone_recording(html, ["/safety/running", "/safety/protective stop: force_limit"])


def test_the_command_line_writes_the_json(tmp_path, capsys, monkeypatch):
    """``rehab-drake faults ankle-ilc`` end to end, its matrix cut to one fault type and one
    onset for time."""
    import json

    import rehab_drake.diagrams.faults as faults
    from rehab_drake.cli import main

    run = faults.RunFaultMatrix
    monkeypatch.setattr(
        faults, "RunFaultMatrix", lambda *a, **k: run(*a, **{**k, "fault_types": ("spike",), "onsets": [3.0]})
    )
    args = ["faults", "ankle-ilc", "--out", str(tmp_path), "--quiet", "--scenario-text", SHORT]
    assert main(args) == 0
    out = capsys.readouterr().out
    records = json.loads((tmp_path / "faults" / "ankle-ilc.json").read_text())
    assert [r["fault"] for r in records] == ["none", "spike", "emergency_stop", "parameter_out_of_range"]
    assert records[1]["protective_stop"] == "force_limit" and records[1]["limit_N"] == 130.0
    assert "force_limit" in out and "met in every row" in out
