"""The safety layer of paper 002's experiments on the ETS-MARSE: the protective-stop supervisor
on the joint command (on by default, the runs unchanged by it while it does not stop), the
sensor faults of the scenario and what a stop does on the wall test (the fault matrix's rows
are ``test_fault_matrices``')."""

import numpy as np
import pytest

from rehab_drake.common.config import ConfigError
from rehab_drake.diagrams.ets_marse_vdc import (
    VARIANTS,
    EtsMarseVdcRuns,
    LoadEtsMarseVdcScenario,
    RunEtsMarseVdc,
    RunEtsMarseVdcOnce,
)
from rehab_drake.diagrams.ets_marse_vdc.diagram import ADMITTANCE_LIMIT_DECELERATION
from rehab_drake.diagrams.ets_marse_vdc.faults import EtsFaultScenario, MeasureEtsFaultTrial, RunEtsFaultTrial
from rehab_drake.diagrams.registry import GetExperiment
from rehab_drake.systems.fault_injection import SensorFault
from rehab_drake.systems.safety_supervisor import SafetySupervisor
from rehab_drake.systems.supervised_acceleration import SupervisedAcceleration

#: The matrix's wall test cut to 1.8 s (the hit at about 0.75 s, held at the wall after it).
SHORT = "duration: 1.8"
ONSET = 0.5  # s: the push toward the wall, before the hit


def _bitwise_equal(on, off):
    """The safety-off run's arrays, all of them, identical in the safety-on run."""
    assert on.meta["safety_stops"] == 0 and on.meta["safety_blocked"] == 0
    for key in off:
        assert np.array_equal(on[key], off[key]), key
    assert np.array_equal(on["proposed_command"], on["command"])


def test_the_default_run_is_unchanged_by_the_supervisor():
    """Fig. 10 (the packaged default, passive, VDC): every logged array bitwise the same with
    the supervisor on as off; measured there, the tracking of the paper's square."""
    on = RunEtsMarseVdcOnce(LoadEtsMarseVdcScenario())
    off = RunEtsMarseVdcOnce(LoadEtsMarseVdcScenario(data="safety: {enabled: false}"))
    assert on.meta["safety_enabled"] and not off.meta["safety_enabled"] and "safety" not in off
    _bitwise_equal(on, off)
    e = np.linalg.norm(on["p"] - on["p_plan"], axis=1)
    assert np.sqrt(np.mean(e**2)) < 0.1e-3  # measured: RMS 0.042 mm (test_ets_marse_vdc.py)


@pytest.mark.parametrize(
    "variant, lines",
    [
        ("fig11_13", "duration: 0.6"),  # the band: the sensor and the assistive admittance
        ("fig14", "walls: {duration: 1.2, push_start: 0.2}"),  # active mode and the wall hit
        ("fig10", "duration: 0.5\ncontroller: pid"),
        ("fig10", "duration: 0.5\ncontroller: computed_torque"),  # the acceleration passed on
    ],
)
def test_other_runs_are_unchanged_by_the_supervisor(variant, lines):
    on = EtsMarseVdcRuns(RunEtsMarseVdc(LoadEtsMarseVdcScenario(VARIANTS[variant], data=lines)))
    off = EtsMarseVdcRuns(
        RunEtsMarseVdc(LoadEtsMarseVdcScenario(VARIANTS[variant], data=lines + "\nsafety: {enabled: false}"))
    )
    for name in off:
        _bitwise_equal(on[name], off[name])
    if variant == "fig14":
        assert on["run"].meta["wall_hits"] >= 1


def test_the_emergency_button_holds_the_square_without_a_step():
    """The button pressed 3 s into Fig. 10 (mid side A-B, moving): the command stops at once
    and stays, at rest (velocity and feedforward acceleration zero); the robot comes to rest
    on it; no step in the command (every step within rate_limit h)."""
    scenario = LoadEtsMarseVdcScenario(data="duration: 4.0\nlog_period: 0.001")
    r = RunEtsMarseVdcOnce(scenario, emergency_button_time=3.0)
    assert r.meta["safety_reason"] == "emergency_button"
    assert r.meta["safety_stop_time"] == pytest.approx(3.0, abs=1.5e-3)
    t, sent = r["time"], r["command"]
    after = t > 3.002
    assert np.all(sent[after, :7] == sent[after][0, :7]) and np.all(sent[after, 7:] == 0.0)
    assert np.abs(np.diff(sent[:, :7], axis=0)).max() <= scenario.safety.rate_limit * scenario.time_step
    moving = np.abs(r["v"][(t > 2.8) & (t < 3.0)]).max()
    assert moving > 0.05  # it was moving when pressed
    # the handle, at 0.11 m/s, stops 1.8 mm past the held point within 0.1 s and comes back
    # onto it (measured: 0.09 mm off at 1 s; joints below 10 % of their speed after 0.2 s)
    off = np.linalg.norm(r["p"] - r["p_command"], axis=1)
    assert off[after].max() < 3e-3 and off[t > 3.95].max() < 0.2e-3
    assert np.abs(r["v"][t > 3.2]).max() < 0.15 * moving
    assert np.linalg.norm(r["p_plan"][-1] - r["p"][-1]) > 0.02  # the plan went on without it


def test_a_drift_that_drives_the_handle_along_the_wall_is_stopped_by_the_rate_check():
    """A bias drift on the sensor's Fy (100 N/s): in active mode the admittance integrates
    the fake force and the handle slides off along the wall, faster as the force grows; the
    command's rate (2 rad/s) stops it long before the force check would (112 N: 1.1 s),
    with the command inside the workspace throughout (measured: at about 0.54 s, 44 N)."""
    base = LoadEtsMarseVdcScenario(data=SHORT)
    drift = SensorFault("bias_drift", onset=ONSET, duration=1.5, magnitude=100.0, channels=(4,))
    r = RunEtsFaultTrial(EtsFaultScenario(base, (drift,)))
    m = MeasureEtsFaultTrial(r)
    assert m["protective_stop"] == "command_rate" and ONSET < m["stop_time_s"] < ONSET + 0.8
    assert m["unsafe_commands"] == 0 and m["force_breaches"] == 0
    k = np.searchsorted(r["time"], m["stop_time_s"])
    sensed = np.linalg.norm(r["sensed_wrench"][k, 3:])
    assert 20.0 < sensed < 0.8 * 140.0  # well below the force check's stop
    # the proposed command ran on; the command sent was held
    sent = r["command"][r["time"] > m["stop_time_s"] + 0.002, :7]
    assert np.all(sent == sent[0])
    assert np.abs(r["proposed_command"][-1, :7] - sent[0]).max() > 0.01


def test_supervised_acceleration_passes_holds_and_blends():
    fields = SafetySupervisor.STATUS_FIELDS
    system = SupervisedAcceleration(3, 20, rest_time=2.0)
    context = system.CreateDefaultContext()
    a = np.array([1.0, -2.0, 0.5])
    system.GetInputPort("acceleration").FixValue(context, a)
    status = np.zeros(20)
    port = system.GetInputPort("safety_status")
    for mode, clock, expected in [(0.0, 0.0, a), (1.0, 5.0, 0 * a), (2.0, 4.0, a / 2), (2.0, 6.0, a)]:
        status[fields.index("mode")], status[fields.index("event_time")] = mode, 3.0
        status[fields.index("clock")] = clock
        port.FixValue(context, status)
        assert np.allclose(system.get_output_port().Eval(context), expected)


@pytest.mark.parametrize(
    "line, field",
    [
        ("workspace_margin: 0.5", "workspace_margin"),
        ("safety: {time_step: 0.0015}", "safety.time_step"),
        ("safety: {region: knee}", "region"),
        (
            "faults: [{type: nan, onset: 1.0, duration: 0.5, magnitude: 0.0, channels: []}]",
            "faults need the force/torque sensor",
        ),
        (
            "experiment: walls\n"
            "faults: [{type: spike, onset: 1.0, duration: 0.1, magnitude: 9.0, channels: [6]}]",
            "channels",
        ),
        (
            "experiment: walls\n"
            "faults: [{type: wobble, onset: 1.0, duration: 0.1, magnitude: 0.0, channels: []}]",
            "type",
        ),
    ],
)
def test_a_bad_safety_or_fault_setting_names_the_field(line, field):
    """(The passive square and the comparison have no sensor to inject faults into.)"""
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        LoadEtsMarseVdcScenario(data=line)


def test_with_the_supervisor_the_admittance_saturates_inside_its_window():
    """The admittance's joint limits lie within the supervisor's (the joints' limits less
    workspace_margin), so holding a joint at its limit is not a workspace violation; the
    bare reproduction keeps the scenario's own margin."""
    import dataclasses as dc

    from rehab_drake.diagrams.ets_marse_vdc.diagram import MakeEtsMarseVdcDiagram

    experiment = GetExperiment("ets-marse-vdc")
    scenario = experiment.load_scenario(
        filename=experiment.scenario_file.parent / "ets_marse_vdc_wall_mode2.yaml"
    )
    assert scenario.safety.enabled and scenario.workspace_margin == 0.02
    built = MakeEtsMarseVdcDiagram(scenario)
    assert built.admittance.params.limit_margin == scenario.workspace_margin
    assert built.admittance.params.limit_deceleration == ADMITTANCE_LIMIT_DECELERATION
    bare = dc.replace(scenario, safety=dc.replace(scenario.safety, enabled=False))
    bare_params = MakeEtsMarseVdcDiagram(bare).admittance.params
    assert bare_params.limit_margin == 0.0 and bare_params.limit_deceleration is None


def test_fig14_goes_past_joint_3s_limit_without_a_protective_stop():
    """The packaged Fig. 14 run (wall mode 1) to 10.4 s: on the way to line_end joint 3
    reaches its limit (at about 10.1 s). Stopped dead there it swung wrist joint 5 to 2 rad/s
    and the supervisor stopped the run at 10.17 s (command_rate); braked softly onto it, the
    run goes on (measured: the fastest command after 9.9 s 0.58 rad/s, the run's 0.88)."""
    scenario = LoadEtsMarseVdcScenario(VARIANTS["fig14"], data="duration: 10.4\nlog_period: 0.001")
    r = RunEtsMarseVdcOnce(scenario)
    assert r.meta["safety_stops"] == 0 and r.meta["safety_reason"] == "none", r.meta
    # the situation is reached: joint 3's command braked onto its limit and held there
    assert r.meta["admittance_brake_steps"] > 0 and r.meta["admittance_limit_steps"] > 0
    late = r["time"] > 9.9
    assert r["command"][late, 2].min() == pytest.approx(r["command_lower"][2], abs=1e-12)
    rate = np.abs(np.diff(r["command"][:, :7], axis=0)) / np.diff(r["time"])[:, None]
    assert rate[late[1:]].max() < 1.0 and rate.max() < 0.9 * scenario.safety.rate_limit
    # the paper's behaviour before it: held at the wall (within the VDC's 5.6 mm), released
    held = (r["time"] > 2.0) & (r["time"] < 6.0)
    assert np.all(r["phase"][held] == 1) and 0 < r["wall_distance"][held].max() < 8e-3
    assert r["wall_distance"][r["time"] > 8.0].max() < -0.05  # back inside, 5 cm or more


def test_the_wall_test_draws_its_wall_and_path():
    """DrawWallTest: the wall's pane lies on the wall's plane (in the world, through link_0's
    pose) beside the line, the path's rod and end spheres on the line."""
    from pydrake.geometry import Box, Cylinder
    from pydrake.systems.framework import DiagramBuilder

    from rehab_drake.diagrams.ets_marse_vdc.diagram import DrawWallTest
    from rehab_drake.diagrams.stations import AddEtsMarseStation

    class Recorder:
        def __init__(self):
            self.objects, self.poses = {}, {}

        def SetObject(self, path, shape, rgba):
            self.objects[path] = (shape, rgba)

        def SetTransform(self, path, X):
            self.poses[path] = X

    station = AddEtsMarseStation(DiagramBuilder(), LoadEtsMarseVdcScenario().plant_config)
    plant, robot = station.plant, station.robot
    walls = LoadEtsMarseVdcScenario(VARIANTS["fig14"]).walls
    mc = Recorder()
    DrawWallTest(mc, plant, robot, walls)
    assert (
        set(mc.objects)
        == set(mc.poses)
        == {"/wall_test/wall", "/wall_test/line", "/wall_test/line_start", "/wall_test/line_end"}
    )
    X_W0 = plant.GetBodyByName("link_0", robot).EvalPoseInWorld(plant.CreateDefaultContext())
    X_0P = X_W0.inverse() @ mc.poses["/wall_test/wall"]
    wall = walls.wall
    normal = np.asarray(wall.normal) / np.linalg.norm(wall.normal)
    assert (X_0P.translation() - wall.point) @ normal == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(X_0P.rotation().matrix()[:, 1], normal, atol=1e-12)  # thin along n
    box = mc.objects["/wall_test/wall"][0]
    assert isinstance(box, Box) and box.depth() < 0.01 and box.width() > 0.12
    rod = mc.objects["/wall_test/line"][0]
    assert isinstance(rod, Cylinder) and rod.length() == pytest.approx(0.12, abs=1e-12)
    X_0L = X_W0.inverse() @ mc.poses["/wall_test/line"]
    np.testing.assert_allclose(X_0L.translation(), np.add(walls.line_start, walls.line_end) / 2, atol=1e-12)
    for name in ("line_start", "line_end"):
        p_0 = X_W0.inverse() @ mc.poses[f"/wall_test/{name}"].translation()
        np.testing.assert_allclose(p_0, getattr(walls, name), atol=1e-12)
