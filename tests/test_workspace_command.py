"""Ankle3PrsWorkspaceCommand: paper 001, Fig. 6 and section 3.1 (IK kept in the workspace)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics
from rehab_drake.systems.workspace_command import (
    Ankle3PrsWorkspaceCommand,
    Ankle3PrsWorkspaceCommandParams,
)

KIN = Ankle3PrsKinematics()
HOME = KIN.home_pose
FAST = Ankle3PrsWorkspaceCommandParams(max_joint_speed=1e3)  # rate limit out of the way


def _reachable(pose) -> bool:
    try:
        KIN.inverse(pose)
        return True
    except ValueError:
        return False


def _step(system, context, pose):
    """One periodic update with ``pose`` on the input."""
    system.get_input_port().FixValue(context, np.asarray(pose, float))
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))


def _out(system, context, name):
    return system.GetOutputPort(name).Eval(context).copy()


def _on_segment(a, b, c):
    """The fraction s of c = a + s (b - a), asserting c is on the segment to 1e-12."""
    d = b - a
    s = float((c - a) @ d / (d @ d))
    assert 0.0 <= s <= 1.0
    np.testing.assert_allclose(c, a + s * d, atol=1e-12)
    return s


def test_initial_state_is_the_home_pose_at_rest():
    system = Ankle3PrsWorkspaceCommand()
    context = system.CreateDefaultContext()
    np.testing.assert_array_equal(_out(system, context, "commanded_pose"), HOME)
    np.testing.assert_array_equal(_out(system, context, "position"), KIN.inverse(HOME))
    np.testing.assert_array_equal(_out(system, context, "velocity"), np.zeros(3))
    assert system.kinematics is not None and system.params == Ankle3PrsWorkspaceCommandParams()


def test_reachable_poses_pass_through_exactly():
    system = Ankle3PrsWorkspaceCommand(params=FAST)
    context = system.CreateDefaultContext()
    q_prev = KIN.inverse(HOME)
    for pose in ([0.31, 0.02, -0.02], [0.28, -0.1, 0.15], [0.35, 0.2, 0.0]):
        _step(system, context, pose)
        q = KIN.inverse(pose)
        np.testing.assert_allclose(_out(system, context, "position"), q, atol=1e-12, rtol=0)
        np.testing.assert_array_equal(_out(system, context, "commanded_pose"), pose)
        np.testing.assert_allclose(
            _out(system, context, "velocity"), (q - q_prev) / FAST.time_step, atol=1e-9
        )
        q_prev = q
    assert system.GetClampCount(context) == system.GetRateLimitCount(context) == 0
    assert system.GetFaultCount(context) == 0


@pytest.mark.parametrize("target", [HOME + [1.0, 0.0, 0.0], HOME + [-0.5, 0.3, 0.0], [0.3, 0.0, 3.0]])
def test_unreachable_pose_is_clamped_to_the_edge_along_the_segment(target):
    system = Ankle3PrsWorkspaceCommand(params=FAST)
    context = system.CreateDefaultContext()
    target = np.asarray(target, float)
    assert not _reachable(target)
    _step(system, context, target)
    pose = _out(system, context, "commanded_pose")
    assert _reachable(pose)
    np.testing.assert_allclose(_out(system, context, "position"), KIN.inverse(pose), atol=1e-12, rtol=0)
    s = _on_segment(HOME, target, pose)
    further = HOME + (s + 2.0**-FAST.bisection_steps) * (target - HOME)
    assert not _reachable(further), "one bisection step further must leave the workspace"
    assert system.GetClampCount(context) == 1 and system.GetRateLimitCount(context) == 0
    # Held there: the next clamp starts from the edge and stays within the workspace.
    _step(system, context, target)
    assert _reachable(_out(system, context, "commanded_pose"))
    assert system.GetClampCount(context) == 2


def test_nan_pose_holds_the_command_and_is_counted():
    system = Ankle3PrsWorkspaceCommand(params=FAST)
    context = system.CreateDefaultContext()
    _step(system, context, [0.32, 0.05, 0.0])
    q, pose = _out(system, context, "position"), _out(system, context, "commanded_pose")
    for bad in ([np.nan, 0.0, 0.0], [0.3, np.inf, 0.0]):
        _step(system, context, bad)
        np.testing.assert_array_equal(_out(system, context, "position"), q)
        np.testing.assert_array_equal(_out(system, context, "commanded_pose"), pose)
        np.testing.assert_array_equal(_out(system, context, "velocity"), np.zeros(3))
    assert system.GetFaultCount(context) == 2 and system.GetClampCount(context) == 0


def test_rate_limit_bounds_the_joint_step_and_is_counted():
    params = Ankle3PrsWorkspaceCommandParams()  # 0.5 m/s: 5 mm per 10 ms step
    system = Ankle3PrsWorkspaceCommand(params=params)
    context = system.CreateDefaultContext()
    target = np.array([0.34, 0.15, -0.1])
    dq_max = params.max_joint_speed * params.time_step
    assert np.max(np.abs(KIN.inverse(target) - KIN.inverse(HOME))) > 5 * dq_max
    steps = 0
    while not np.array_equal(_out(system, context, "commanded_pose"), target):
        q_prev, p_prev = _out(system, context, "position"), _out(system, context, "commanded_pose")
        _step(system, context, target)
        steps += 1
        q, pose = _out(system, context, "position"), _out(system, context, "commanded_pose")
        assert np.max(np.abs(q - q_prev)) <= dq_max + 1e-12
        np.testing.assert_allclose(
            _out(system, context, "velocity"), (q - q_prev) / params.time_step, atol=1e-9
        )
        np.testing.assert_allclose(q, KIN.inverse(pose), atol=1e-12, rtol=0)
        _on_segment(p_prev, target, pose)
        assert steps < 100
    assert system.GetRateLimitCount(context) == steps - 1  # the last step arrives unlimited
    assert system.GetClampCount(context) == 0


def test_clamp_and_rate_limit_together_creep_to_the_edge():
    params = Ankle3PrsWorkspaceCommandParams()
    system = Ankle3PrsWorkspaceCommand(params=params)
    context = system.CreateDefaultContext()
    target = HOME + [1.0, 0.0, 0.0]  # pure heave: q = z - 0.3 on every leg, edge at z = 0.55
    for _ in range(60):  # 0.25 m at 5 mm per step: 50 steps and some
        _step(system, context, target)
    pose = _out(system, context, "commanded_pose")
    edge = HOME[0] + KIN.geometry.stroke_upper
    assert _reachable(pose) and edge - 1e-5 < pose[0] <= edge + 1e-12
    assert system.GetClampCount(context) == 60 and system.GetRateLimitCount(context) >= 50


def test_set_pose():
    system = Ankle3PrsWorkspaceCommand()
    context = system.CreateDefaultContext()
    _step(system, context, [np.nan] * 3)
    system.SetPose(context, [0.33, 0.1, 0.0])
    np.testing.assert_array_equal(_out(system, context, "position"), KIN.inverse([0.33, 0.1, 0.0]))
    assert system.GetFaultCount(context) == 0
    with pytest.raises(ValueError, match=r"pose \[1\.3, 0\.0, 0\.0\] is outside the workspace"):
        system.SetPose(context, [1.3, 0.0, 0.0])
    with pytest.raises(ValueError, match="pose"):
        system.SetPose(context, [0.3, 0.0])


def _diagram(source):
    builder = DiagramBuilder()
    src = builder.AddSystem(source)
    system = builder.AddSystem(Ankle3PrsWorkspaceCommand())
    builder.Connect(src.get_output_port(), system.GetInputPort("pose"))
    logs = {
        name: LogVectorOutput(system.GetOutputPort(name), builder, 0.01)
        for name in ("position", "velocity", "commanded_pose")
    }
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    root = simulator.get_context()
    return system, system.GetMyContextFromRoot(root), {k: v.FindLog(root).data().T for k, v in logs.items()}


def test_diagram_with_trajectory_source_stays_in_the_workspace():
    # Heave swings 0.3 -> 0.7 m (beyond the 0.55 m edge) and back, pitch with it.
    t = np.linspace(0.0, 1.0, 21)
    poses = np.stack([0.3 + 0.4 * np.sin(np.pi * t), 0.3 * np.sin(2 * np.pi * t), 0.0 * t])
    system, context, logs = _diagram(TrajectorySource(PiecewisePolynomial.CubicShapePreserving(t, poses)))
    dq_max = system.params.max_joint_speed * system.params.time_step
    assert len(logs["position"]) >= 100
    for q, pose in zip(logs["position"], logs["commanded_pose"], strict=True):
        np.testing.assert_allclose(q, KIN.inverse(pose), atol=1e-12, rtol=0)
    assert np.max(np.abs(np.diff(logs["position"], axis=0))) <= dq_max + 1e-12
    assert np.max(np.abs(logs["velocity"])) <= system.params.max_joint_speed + 1e-9
    assert system.GetClampCount(context) > 0 and system.GetFaultCount(context) == 0


def test_diagram_with_constant_source_arrives():
    target = np.array([0.32, -0.05, 0.08])
    system, context, logs = _diagram(ConstantVectorSource(target))
    np.testing.assert_array_equal(logs["commanded_pose"][-1], target)
    np.testing.assert_allclose(logs["position"][-1], KIN.inverse(target), atol=1e-12, rtol=0)
    np.testing.assert_array_equal(logs["velocity"][-1], np.zeros(3))


@pytest.mark.parametrize(
    "field, value",
    [
        ("time_step", 0.0),
        ("time_step", 0.5),
        ("bisection_steps", 0),
        ("bisection_steps", 2.5),
        ("max_joint_speed", 0.0),
        ("max_joint_speed", float("nan")),
    ],
)
def test_bad_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        Ankle3PrsWorkspaceCommandParams(**{field: value})


def test_constructor_errors():
    with pytest.raises(ValueError, match="kinematics"):
        Ankle3PrsWorkspaceCommand(kinematics="ankle")
    with pytest.raises(ValueError, match="params"):
        Ankle3PrsWorkspaceCommand(params={"time_step": 0.01})
    with pytest.raises(ValueError, match="initial_pose .* outside the workspace"):
        Ankle3PrsWorkspaceCommand(initial_pose=[1.3, 0.0, 0.0])
    with pytest.raises(ValueError, match="initial_pose"):
        Ankle3PrsWorkspaceCommand(initial_pose=[0.3, np.nan, 0.0])
