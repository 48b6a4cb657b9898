"""The diagram of paper 003's control scheme (Fig. 3) on the H-MAN with the user's arm.

    plant state -> [X, Xdot] (MatrixGain) -> PathFrame on eq. 25's circle X_od
        -> e = R (X - X_od), e_dot, R, e_n
    PathTrajectoryLearner (eq. 24; adaptive only): from f_h and R, the tangential offset
        delta_t and the learned desired state [X_d, Xdot_d], X_d = X_od + delta_t m
    e' = e - [delta_t, 0], e_dot' = e_dot - [delta_t_dot, 0] (MatrixGain): the errors against
        X_d in the same frame
    u1 = M_d Xdd_d + B_d Xdot_d - f_h (eq. 14; MatrixGain), Xdd_d the learned path's
    AdaptiveImpedanceController (eqs. 13-20) -> u (world) -> the plant's actuation (x, y)
    [X_d, Xdot_d] -> eq. 12's disturbance; f_h of eq. 11 measured from the human's system.

The fixed-impedance comparison (section 4.5) is the same loop with the learner replaced by
the circle itself ([X_od, Xdot_od] from a TrajectorySource) and the adaptation off.

With ``scenario.safety`` (on by default) the measured f_h passes the scenario's sensor faults
(``scenario.faults``, none by default: then nothing is added) and HmanStopLayer's guard on
its way to the learner and u1; a SafetySupervisor watches the measured force against the
hand's ISO/TS 15066 limit and the reference [X_d, Xdot_d] against the handle's workspace, and
the layer hands the controller its inputs, the paper's loop's while running, the soft stop's
on a protective stop:

    f_h -> [SensorFaultInjector] -> HmanStopLayer.guarded_force -> learner, u1
    [X_d, Xdot_d] -> SafetySupervisor (force: the layer's peak) -> HmanStopLayer
        -> [R, e, e_dot, u1] -> AdaptiveImpedanceController; [X_r, V_r] -> eq. 12
"""

import copy
import dataclasses as dc
import typing

import numpy as np
from pydrake.geometry import Rgba
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    Demultiplexer,
    MatrixGain,
    Multiplexer,
    Saturation,
    TrajectorySource,
)

from rehab_drake.common.simulation import AddSignalLog, SignalLog
from rehab_drake.diagrams.hman_path.safety import HmanStopLayer, HmanWorkspace
from rehab_drake.diagrams.hman_path.scenario import HmanPathScenario
from rehab_drake.diagrams.stations import AddHmanStation
from rehab_drake.models.hman.kinematics import JOINT_NAMES
from rehab_drake.systems import AdaptiveImpedanceController, CirclePath, PathFrame, PathTrajectoryLearner
from rehab_drake.systems.fault_injection import AddSensorFaults
from rehab_drake.systems.safety_supervisor import (
    AddSafetyButtons,
    AddSafetyStatusDisplay,
    SafetySupervisor,
)


@dc.dataclass
class HmanPathDiagram:
    """What MakeHmanPathDiagram built: the diagram, its parts and the logged signals
    (``log``, a SignalLog: ``log.Read(root_context)``)."""

    diagram: object
    station: object
    frame: PathFrame
    controller: AdaptiveImpedanceController
    learner: object  # PathTrajectoryLearner, or None for the fixed impedance
    path: object
    log: SignalLog
    supervisor: typing.Optional[SafetySupervisor] = None
    stop_layer: typing.Optional[HmanStopLayer] = None
    workspace: tuple = ()  # (lower, upper) of the reference, m


#: The meshcat path of the desired path's line (``DrawDesiredPath``) and its colour.
DESIRED_PATH = "/desired_path"
DESIRED_PATH_RGBA = Rgba(0.95, 0.8, 0.1, 1.0)


def StateSelector(plant, robot) -> np.ndarray:
    """The 4 x n matrix taking the plant's state to [X, Xdot] of eq. 10: H-MAN's plane
    coordinates are its prismatic joints' positions x, y (``models.hman.kinematics``)."""
    nq = plant.num_positions()
    S = np.zeros((4, plant.num_multibody_states()))
    for i, name in enumerate(JOINT_NAMES):
        joint = plant.GetJointByName(name, robot)
        S[i, joint.position_start()] = 1.0
        S[2 + i, nq + joint.velocity_start()] = 1.0
    return S


def ForceSelector(plant, robot) -> np.ndarray:
    """The n_v x 2 matrix taking the world force [u_x, u_y] to the plant's generalized
    forces: the joints x, y are along world x, y (identity Jacobian)."""
    B = np.zeros((plant.num_velocities(), 2))
    for k, name in enumerate(JOINT_NAMES):
        B[plant.GetJointByName(name, robot).velocity_start(), k] = 1.0
    return B


def FeedForward(scenario: HmanPathScenario) -> MatrixGain:
    """u1 = M_d Xdd_d + B_d Xdot_d - f_h (eq. 14) from [X_d, Xdot_d, Xdd_d, f_h] (8): the
    desired acceleration is the learned path's own (PathTrajectoryLearner's
    ``desired_acceleration``, with the offset's rate and its change; the circle's for the
    fixed impedance). Leaving out the offset's terms (2 omega delta_t_dot n + delta_t_ddot m)
    costs, for a user whose circle is 1 cm off the robot's (the offset then swings by +-1 cm
    each cycle), a mean |e_n| of 0.17 cm instead of 0.04 (measured, assistive, cycle 3)."""
    m, b = scenario.model_mass, scenario.model_damping
    return MatrixGain(np.hstack([np.zeros((2, 2)), b * np.eye(2), m * np.eye(2), -np.eye(2)]))


def MakeHmanPathDiagram(
    scenario: HmanPathScenario,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    reset_time: typing.Optional[float] = None,
) -> HmanPathDiagram:
    """Builds the diagram of paper 003's Fig. 3 for ``scenario`` (copied, never changed).

    The plant's own PD (``drake:controller_gains``) is left disarmed (its desired-state
    input unconnected); the controller's force, clamped to the actuators' 50 N effort limit,
    enters as the generalized force on the joints x, y.

    With ``scenario.safety.enabled`` (the default) the supervisor and HmanStopLayer join the
    loop (see the module); ``emergency_button_time`` (s) presses its emergency button then,
    held to the end, or, with ``reset_time`` (s, later), released 0.05 s before a reset at
    ``reset_time``. With ``meshcat`` the desired path is drawn (``DrawDesiredPath``) and the
    supervisor's state is a light beside the handle's workspace (``SafetyLightPosition``;
    green running, red on a stop, named after its reason)."""
    scenario = copy.deepcopy(scenario)
    safety = scenario.safety.enabled
    if not safety and emergency_button_time is not None:
        raise ValueError("emergency_button_time needs the supervisor (safety.enabled)")
    if reset_time is not None and (
        emergency_button_time is None or reset_time <= emergency_button_time + 0.05
    ):
        raise ValueError("reset_time must come more than 0.05 s after emergency_button_time")
    omega = scenario.robot_omega
    b = DiagramBuilder()
    # the user's forces from C++ primitives (limbs.arm_path.AddHmanUserPrimitives: the laws
    # of HumanPathForce and PathDisturbanceForce), added to the generalized force below; the
    # user's body (visual geometry) only with meshcat
    station = AddHmanStation(
        b,
        scenario.plant_config,
        human=scenario.human_params,
        disturbance=scenario.disturbance,
        user_forces="primitives",
        hand_visual=meshcat is not None,  # the user's drawing, for meshcat only (2.6 us a step)
    )
    plant, robot = station.plant, station.robot
    path = CirclePath(scenario.amplitude, omega, scenario.cycles + 1)
    # tabulated at the control step: the controller's and the logger's samples read a row
    frame = b.AddNamedSystem("path_frame", PathFrame(path, sample_period=scenario.time_step))
    S = StateSelector(plant, robot)  # [X, Xdot] from the plant's state, X and Xdot apart
    pos = b.AddNamedSystem("handle_position", MatrixGain(S[:2]))
    vel = b.AddNamedSystem("handle_velocity", MatrixGain(S[2:]))
    b.Connect(station.ports["state"], pos.get_input_port())
    b.Connect(station.ports["state"], vel.get_input_port())
    b.Connect(pos.get_output_port(), frame.GetInputPort("position"))
    b.Connect(vel.get_output_port(), frame.GetInputPort("velocity"))
    controller = b.AddNamedSystem("controller", AdaptiveImpedanceController(scenario.impedance_params))
    human_force = station.ports["human_force"]
    # the force as the learner and u1 measure it: f_h itself, or with the supervisor, with the
    # scenario's faults and through the stop layer's guard
    force_for_learner = force_for_feedforward = human_force
    supervisor = layer = sensed = None
    lower, upper = HmanWorkspace(plant, robot, JOINT_NAMES, scenario.workspace_margin)
    if safety:
        sensed = AddSensorFaults(b, human_force, scenario.faults, scenario.time_step, scenario.random_seed)
        supervisor = b.AddNamedSystem(
            "safety_supervisor",
            SafetySupervisor(
                scenario.safety,
                lower,
                upper,
                force_size=1,
                sample_size=2,
                with_velocity=True,
                initial_command=path.value(0.0)[:2, 0],
            ),
        )
        layer = b.AddNamedSystem(
            "stop_layer",
            HmanStopLayer(
                scenario.safety,
                frame,
                lower,
                upper,
                scenario.stop_time,
                scenario.time_step,
                scenario.model_mass,
                scenario.model_damping,
                scenario.impedance_params.kd,
                supervisor.status_size,
            ),
        )
        b.Connect(sensed, layer.GetInputPort("sensed_force"))
        b.Connect(sensed, supervisor.GetInputPort("sample"))
        b.Connect(layer.GetOutputPort("supervised_force"), supervisor.GetInputPort("force"))
        b.Connect(supervisor.GetOutputPort("status"), layer.GetInputPort("status"))
        guard = b.AddNamedSystem("guarded_force_split", Demultiplexer([2, 2]))
        b.Connect(layer.GetOutputPort("guarded_force"), guard.get_input_port())
        force_for_feedforward, force_for_learner = guard.get_output_port(0), guard.get_output_port(1)
        AddSafetyButtons(b, supervisor, emergency_button_time, reset_time)
    # R, e and e_dot, read every step, from PathFrame's one combined port (one call into
    # Python a step instead of three), split in C++
    split = b.AddNamedSystem("path_frame_split", Demultiplexer([4, 2, 2]))
    b.Connect(frame.GetOutputPort("rotation_and_errors"), split.get_input_port())
    rotation, e_path, e_path_rate = (split.get_output_port(i) for i in range(3))
    learner = None
    if scenario.controller == "adaptive":
        learner = b.AddNamedSystem("learner", PathTrajectoryLearner(scenario.learner_params, path))
        b.Connect(force_for_learner, learner.GetInputPort("force"))
        b.Connect(rotation, learner.GetInputPort("rotation"))
        desired = learner.GetOutputPort("desired_state")
        acceleration = learner.GetOutputPort("desired_acceleration")
        # the errors against X_d = X_od + delta_t m in PathFrame's frame: e - [delta_t, 0]
        shift = np.array([[1.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        errors = []
        for name, e_port, d_port in (
            ("task_error", e_path, "tangential_offset"),
            ("task_error_rate", e_path_rate, "tangential_offset_rate"),
        ):
            mux = b.AddNamedSystem(f"{name}_and_offset", Multiplexer([2, 1]))
            gain = b.AddNamedSystem(f"learned_{name}", MatrixGain(shift))
            b.Connect(e_port, mux.get_input_port(0))
            b.Connect(learner.GetOutputPort(d_port), mux.get_input_port(1))
            b.Connect(mux.get_output_port(), gain.get_input_port())
            errors.append(gain.get_output_port())
        e, e_dot = errors
        cycle = learner.GetOutputPort("cycle")
    else:
        source = b.AddNamedSystem("desired_state", TrajectorySource(path, output_derivative_order=1))
        accel_source = b.AddNamedSystem("desired_acceleration", TrajectorySource(path.MakeDerivative(2)))
        desired, acceleration = source.get_output_port(), accel_source.get_output_port()
        e, e_dot = e_path, e_path_rate
        cycle = None
    ff_in = b.AddNamedSystem("feedforward_inputs", Multiplexer([4, 2, 2]))
    ff = b.AddNamedSystem("feedforward", FeedForward(scenario))
    b.Connect(desired, ff_in.get_input_port(0))
    b.Connect(acceleration, ff_in.get_input_port(1))
    b.Connect(force_for_feedforward, ff_in.get_input_port(2))
    b.Connect(ff_in.get_output_port(), ff.get_input_port())
    reference = desired  # what the controller tracks, [X_r, V_r]
    u1 = ff.get_output_port()
    if safety:
        # the supervisor watches the reference; the layer hands the controller its inputs
        command = b.AddNamedSystem("command_split", Demultiplexer([2, 2]))
        b.Connect(desired, command.get_input_port())
        b.Connect(command.get_output_port(0), supervisor.GetInputPort("command"))
        b.Connect(command.get_output_port(1), supervisor.GetInputPort("command_velocity"))
        b.Connect(desired, layer.GetInputPort("desired_state"))
        b.Connect(acceleration, layer.GetInputPort("desired_acceleration"))
        live = b.AddNamedSystem("controller_live_inputs", Multiplexer([4, 2, 2, 2]))
        for i, port in enumerate((rotation, e, e_dot, u1)):
            b.Connect(port, live.get_input_port(i))
        b.Connect(live.get_output_port(), layer.GetInputPort("live"))
        handle = b.AddNamedSystem("handle_state", Multiplexer([2, 2]))
        b.Connect(pos.get_output_port(), handle.get_input_port(0))
        b.Connect(vel.get_output_port(), handle.get_input_port(1))
        b.Connect(handle.get_output_port(), layer.GetInputPort("handle_state"))
        b.Connect(controller.GetOutputPort("damping"), layer.GetInputPort("damping"))
        inputs = b.AddNamedSystem("controller_inputs_split", Demultiplexer([4, 2, 2, 2]))
        b.Connect(layer.GetOutputPort("controller_inputs"), inputs.get_input_port())
        rotation_in, e_in, e_dot_in, u1_in = (inputs.get_output_port(i) for i in range(4))
        reference = layer.GetOutputPort("reference")
    else:
        rotation_in, e_in, e_dot_in, u1_in = rotation, e, e_dot, u1
    b.Connect(reference, station.ports["disturbance_desired_state"])
    b.Connect(e_in, controller.GetInputPort("task_error"))
    b.Connect(e_dot_in, controller.GetInputPort("task_error_rate"))
    b.Connect(rotation_in, controller.GetInputPort("rotation"))
    b.Connect(u1_in, controller.GetInputPort("feedforward"))
    # the force as the generalized force on the joints x, y (the identity Jacobian), clamped
    # to the actuators' effort limit: with the desired-state input unconnected, Drake 1.51's
    # plant ignores the actuation input of PD-controlled actuators (measured: 10 N on the
    # x actuator, no motion), so the actuation port cannot carry it
    limit = np.array(
        [plant.get_joint_actuator(a).effort_limit() for a in plant.GetJointActuatorIndices(robot)]
    )
    saturation = b.AddNamedSystem("effort_limit", Saturation(-limit, limit))
    # with the user's forces (f_h + f_d, at the grip centre: the same generalized force)
    total = b.AddNamedSystem("plane_force", Adder(2, 2))
    to_joints = b.AddNamedSystem("joint_force", MatrixGain(ForceSelector(plant, robot)))
    b.Connect(controller.GetOutputPort("force"), saturation.get_input_port())
    b.Connect(saturation.get_output_port(), total.get_input_port(0))
    b.Connect(station.ports["user_force"], total.get_input_port(1))
    b.Connect(total.get_output_port(), to_joints.get_input_port())
    b.Connect(to_joints.get_output_port(), plant.get_applied_generalized_force_input_port())
    ports = {
        "X": pos.get_output_port(),
        "Xdot": vel.get_output_port(),
        "X_d": desired,
        "X_od": frame.GetOutputPort("desired_position"),
        "rotation": rotation,
        "e": e,
        "e_path": e_path,
        "contouring_error": frame.GetOutputPort("contouring_error"),
        "f_h": human_force,
        "f_d": station.ports["disturbance_force"],
        "u": controller.GetOutputPort("force"),
        "u1": ff.get_output_port(),
        "K": controller.GetOutputPort("stiffness"),
        "D": controller.GetOutputPort("damping"),
    }
    if learner is not None:
        ports.update(
            cycle=cycle,
            offset=learner.GetOutputPort("tangential_offset"),
            force_error=learner.GetOutputPort("force_error"),
            cycle_rms=learner.GetOutputPort("cycle_force_error_rms"),
            learning=learner.GetOutputPort("learning"),
        )
    if safety:
        ports.update(X_ref=reference, safety=supervisor.GetOutputPort("status"))
        if scenario.faults:
            ports["f_h_sensed"] = sensed
    # one hold and one sink for all signals (rather than one pair per signal): the same
    # samples, 34 systems fewer (measured: 2.6x -> 3.1x real time before the Python systems
    # were sped up; benchmarks/bench_hman_path.py)
    log = AddSignalLog(b, ports, scenario.log_period)
    if meshcat is not None:
        from rehab_drake.common.visualization import ApplyVisualization

        ApplyVisualization(b, meshcat, scenario.visualization, plant, station.scene_graph, station.drawings)
        # static (drawn now, before the recording starts): in every frame of it
        DrawDesiredPath(meshcat, path, station.kinematics.p_WOrigin, 2 * np.pi / omega)
        if supervisor is not None:
            AddSafetyStatusDisplay(
                b,
                meshcat,
                supervisor,
                SafetyLightPosition(station),
                scenario.visualization.publish_period,
                radius=0.02,
            )
        station.FrameCamera(meshcat)
    return HmanPathDiagram(
        b.Build(), station, frame, controller, learner, path, log, supervisor, layer, (lower, upper)
    )


def DrawDesiredPath(meshcat, path, p_WOrigin, period: float, points: int = 201) -> np.ndarray:
    """Draws the robot's desired path, ``path`` (plane coordinates X_od, 2 rows: the circle of
    eq. 25) sampled at ``points`` times over one cycle (``period`` s from its start), as a
    static line at ``DESIRED_PATH`` in ``meshcat``: in the world at the grip centre's height,
    X = 0 at ``p_WOrigin`` (``HmanKinematics.p_WOrigin``), where the handle should go.
    Returns the line's points (3, points), world frame, m."""
    t = path.start_time() + np.linspace(0.0, period, points)
    X = path.vector_values(list(t))
    vertices = np.asarray(p_WOrigin, float).reshape(3, 1) + np.vstack([X, np.zeros((1, points))])
    meshcat.SetLine(DESIRED_PATH, vertices, 3.0, DESIRED_PATH_RGBA)
    return vertices


def SafetyLightPosition(station) -> np.ndarray:
    """Where the safety light sits (world, m): level with the grip centre, at the corner of
    the handle's travel (the x, y joints' limits) nearest the user, on the user's left. The
    user sits at -x facing +x and holds the handle with the right hand (on -y): the corner
    (x lower, y upper) is in front of the user, beside the circle and clear of the arm, and
    the handle reaches it only at both joints' limits."""
    plant, robot = station.plant, station.robot
    x, y = (plant.GetJointByName(name, robot) for name in JOINT_NAMES)
    corner = np.array([x.position_lower_limits()[0], y.position_upper_limits()[0], 0.0])
    return station.kinematics.p_WOrigin + corner
