"""The diagram of paper 003's control scheme (Fig. 3) on the H-MAN with the user's arm: the
robot's station and paper 003's controller, joined by port name alone
(``rehab_drake.diagrams.seam``).

    station:    plant (H-MAN; the user's f_h of eq. 11 and the disturbance f_d of eq. 12 from
                    C++ primitives) -> [X, Xdot] (MatrixGain) -> hman.state_estimated
                f_h [-> SensorFaultInjector, supervised] -> ft_sensor.force
                hman.force_commanded -> effort limit (50 N) + f_h + f_d -> the joints x, y
                hman.state_reference -> f_d (eq. 12)
                [hman.state_desired, ft_sensor.force_peak -> SafetySupervisor (its scripted
                    buttons) -> safety.status]
    controller: hman.state_estimated -> PathFrame on eq. 25's circle X_od
                    -> e = R (X - X_od), e_dot, R, e_n
                PathTrajectoryLearner (eq. 24; adaptive only): from f_h and R, the tangential
                    offset delta_t and the learned desired state [X_d, Xdot_d],
                    X_d = X_od + delta_t m
                e' = e - [delta_t, 0], e_dot' = e_dot - [delta_t_dot, 0] (MatrixGain): the
                    errors against X_d in the same frame
                u1 = M_d Xdd_d + B_d Xdot_d - f_h (eq. 14; MatrixGain), Xdd_d the learned path's
                AdaptiveImpedanceController (eqs. 13-20) -> u (world) -> hman.force_commanded
                [X_d, Xdot_d] -> hman.state_reference (supervised: -> hman.state_desired, and
                    the stop layer's reference -> hman.state_reference)

The fixed-impedance comparison (section 4.5) is the same loop with the learner replaced by
the circle itself ([X_od, Xdot_od] from a TrajectorySource) and the adaptation off.

With ``scenario.safety`` (on by default) the measured f_h passes the scenario's sensor faults
(``scenario.faults``, none by default: then nothing is added) in the station and
HmanStopLayer's guard in the controller on its way to the learner and u1; the station's
SafetySupervisor watches the measured force (the layer's peak) against the hand's ISO/TS
15066 limit and the reference [X_d, Xdot_d] against the handle's workspace, and the layer
hands the impedance controller its inputs, the paper's loop's while running, the soft stop's
on a protective stop:

    ft_sensor.force -> HmanStopLayer.guarded_force -> learner, u1
    [X_d, Xdot_d] -> hman.state_desired -> SafetySupervisor (force: ft_sensor.force_peak,
        the layer's peak) -> safety.status -> HmanStopLayer -> [R, e, e_dot, u1]
        -> AdaptiveImpedanceController; [X_r, V_r] -> hman.state_reference -> eq. 12

The seam (``HmanPortNames``; sizes in brackets):

    station -> controller
        hman.state_estimated [4]  [X; Xdot]: the x, y joints' positions and velocities, which
                                  are eq. 10's plane coordinates (identity Jacobian)
        ft_sensor.force [2]       f_h as the handle's sensor gives it (N, world x, y), faults
                                  and all
        safety.status [20]        the supervisor's status (with the supervisor: status_size)
    controller -> station
        hman.force_commanded [2]  u (N, world x, y: the x, y actuators), before the
                                  actuators' effort limit
        hman.state_reference [4]  [X_r; V_r], the reference the controller tracks (X_d but
                                  on a stop), which eq. 12's disturbance reads
        hman.state_desired [4]    [X_d; Xdot_d], the command the supervisor checks (with it)
        ft_sensor.force_peak [1]  the largest |f_h| of the control samples since the
                                  supervisor's last check (HmanStopLayer's
                                  ``supervised_force``; with the supervisor)

Why there. The controller reads the robot, not the plant: [X; Xdot] is the H-MAN's joint
state [q; v] in actuator order (the x, y joints are the plane coordinates), the seam's
``state_estimated``, selected in the station (``StateSelector``) rather than the plant's
whole state (the same four values today, but a plant with more bodies, the user's arm or a
handle that turns, leaves the controller as it is). f_h crosses as the plane force, not a wrench: the paper
uses only the plane force of its Mini-40 (eqs. 11, 14, 24), this station models no 6-axis
sensor (the user's forces are C++ primitives added to the generalized force) and the faults
act on the force's two channels. The force command crosses before the effort limit, which is
the actuators'. The reference crosses back because eq. 12's disturbance, the simulation's
stand-in for the unknown dynamics, depends on it; and the supervisor, which decides whether
the robot stops, is the station's (as in every experiment), so what it checks crosses too.

HmanStopLayer is the controller's: the supervisor decides *whether* the robot stops, the
layer *how* paper 003's impedance loop carries the stop out (a soft stop along the
reference's own motion). It reads the controller's PathFrame (its frame at the stop's and
the reset's times, as a Python call), the controller's gains K_d, M_d and B_d, its live
inputs [R, e, e_dot, u1] and its adapted damping D, and writes the AdaptiveImpedanceController's
inputs: on the station's side all of these would cross the seam both ways (20 values out, 14
back, on top of the path itself), and the station would hold paper 003's path. The price:
the supervisor's force input, the layer's peak, crosses back (``ft_sensor.force_peak``), and
the guard that keeps a non-finite sample out of u1 is the controller's. No algebraic loop:
what the station offers comes from the plant's and the supervisor's discrete states and
from f_h (a function of the plant's state and time), and the layer's peak reaches only the
supervisor's update.

The loggers: the station's (``HmanStation.log``) the plant's handle state X, Xdot, the arm's
true f_h, the disturbance f_d, the supervisor's status and, with faults, the force as
measured; the controller's (``HmanController.log``) the rest. ``HmanPathDiagram.log`` reads
both as one (``MergedSignalLog``): the same sample times, the same names.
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

from rehab_drake.common.simulation import AddSignalLog, MergedSignalLog, SignalLog
from rehab_drake.diagrams.hman_path.safety import HmanStopLayer, HmanWorkspace
from rehab_drake.diagrams.hman_path.scenario import HmanPathScenario
from rehab_drake.diagrams.seam import ConnectByPortName, PortNames
from rehab_drake.diagrams.stations import AddHmanStation, AddStationScene
from rehab_drake.models.hman.kinematics import JOINT_NAMES
from rehab_drake.systems import (
    AdaptiveImpedanceController,
    AddSafetyButtons,
    AddSensorFaults,
    CirclePath,
    PathFrame,
    PathTrajectoryLearner,
    SafetySupervisor,
)

#: Every logged signal, in the order ``HmanPathDiagram.log.Read`` gives them (the station's
#: and the controller's interleaved, as the single log of the diagram before the seam).
LOGGED_SIGNALS = (
    "X",
    "Xdot",
    "X_d",
    "X_od",
    "rotation",
    "e",
    "e_path",
    "contouring_error",
    "f_h",
    "f_d",
    "u",
    "u1",
    "K",
    "D",
    "cycle",
    "offset",
    "force_error",
    "cycle_rms",
    "learning",
    "X_ref",
    "safety",
    "f_h_sensed",
)


@dc.dataclass(frozen=True)
class HmanPortNames(PortNames):
    """The seam's names (``PortNames``) and the H-MAN's own: a robot driven by force, with a
    plane force sensor and a reference the station's disturbance and supervisor read (see
    the module)."""

    robot: str = "hman"

    @property
    def force(self) -> str:
        """The station's output: f_h as its sensor gives it (2, N, world x, y)."""
        return f"{self.sensor}.force"

    @property
    def force_peak(self) -> str:
        """The station's input: the largest |f_h| of the control samples since the
        supervisor's last check (1, N; NaN if one was not finite)."""
        return f"{self.sensor}.force_peak"

    @property
    def force_commanded(self) -> str:
        """The station's input: the controller's force u (2, N, world x, y), before the
        actuators' effort limit."""
        return f"{self.robot}.force_commanded"

    @property
    def state_desired(self) -> str:
        """The station's input: [X_d; Xdot_d] (4), the command the supervisor checks."""
        return f"{self.robot}.state_desired"

    @property
    def state_reference(self) -> str:
        """The station's input: [X_r; V_r] (4), the reference the controller tracks."""
        return f"{self.robot}.state_reference"


@dc.dataclass
class HmanPathDiagram:
    """What MakeHmanPathDiagram built: the diagram of the station and the controller joined
    by port name, their parts (``station`` the H-MAN's ``Station``, ``controller`` the
    AdaptiveImpedanceController), the logged signals (``log``: ``log.Read(root_context)``)
    and the two sides' Diagrams."""

    diagram: object
    station: object
    frame: PathFrame
    controller: AdaptiveImpedanceController
    learner: object  # PathTrajectoryLearner, or None for the fixed impedance
    path: object
    log: MergedSignalLog
    supervisor: typing.Optional[SafetySupervisor] = None
    stop_layer: typing.Optional[HmanStopLayer] = None
    workspace: tuple = ()  # (lower, upper) of the reference, m
    station_diagram: object = None
    controller_diagram: object = None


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


def HmanDesiredPath(scenario: HmanPathScenario):
    """The robot's desired path X_od: eq. 25's circle at the robot's omega, one cycle longer
    than the run (``CirclePath``)."""
    return CirclePath(scenario.amplitude, scenario.robot_omega, scenario.cycles + 1)


@dc.dataclass
class HmanStation:
    """What ``MakeHmanStation`` built: the station's Diagram, its parts (``Station``), the
    supervisor (None when off), its SignalLog (``X``, ``Xdot``, ``f_h``, ``f_d``; with the
    supervisor ``safety``; with faults ``f_h_sensed``), the seam's names, the reference's
    workspace (lower, upper; m) and the supervisor's ``status_size`` (None when off)."""

    diagram: object
    parts: object
    supervisor: typing.Optional[SafetySupervisor]
    log: SignalLog
    ports: HmanPortNames
    workspace: tuple
    status_size: typing.Optional[int] = None


def MakeHmanStation(
    scenario: HmanPathScenario,
    initial_reference,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    reset_time: typing.Optional[float] = None,
) -> HmanStation:
    """The H-MAN experiment's station (see the module): the H-MAN and the user's arm
    (``AddHmanStation``: f_h of eq. 11 and f_d of eq. 12 from C++ primitives), the measured
    f_h with the scenario's faults, the actuators' effort limit on the force command and,
    with ``scenario.safety.enabled``, the SafetySupervisor (holding ``initial_reference``,
    X_d(0) (2), until its first check) and its scripted buttons.

    Inputs ``hman.force_commanded``, ``hman.state_reference`` and, with the supervisor,
    ``hman.state_desired`` and ``ft_sensor.force_peak``; outputs ``hman.state_estimated``,
    ``ft_sensor.force`` and, with the supervisor, ``safety.status``.

    The plant's own PD (``drake:controller_gains``) is left disarmed (its desired-state
    input unconnected); the force command, clamped to the actuators' 50 N effort limit,
    enters with the user's forces as the generalized force on the joints x, y.

    ``emergency_button_time`` (s) presses the supervisor's emergency button then, held to the
    end, or, with ``reset_time`` (s, later), released 0.05 s before a reset at
    ``reset_time``. With ``meshcat`` the robot and the user are drawn, and the supervisor's
    state is a light beside the handle's workspace (``SafetyLightPosition``; green running,
    red on a stop, named after its reason)."""
    safety = scenario.safety.enabled
    if not safety and emergency_button_time is not None:
        raise ValueError("emergency_button_time needs the supervisor (safety.enabled)")
    if reset_time is not None and (
        emergency_button_time is None or reset_time <= emergency_button_time + 0.05
    ):
        raise ValueError("reset_time must come more than 0.05 s after emergency_button_time")
    names = HmanPortNames()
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
    S = StateSelector(plant, robot)  # [X, Xdot] from the plant's state, X and Xdot apart
    pos = b.AddNamedSystem("handle_position", MatrixGain(S[:2]))
    vel = b.AddNamedSystem("handle_velocity", MatrixGain(S[2:]))
    b.Connect(station.ports["state"], pos.get_input_port())
    b.Connect(station.ports["state"], vel.get_input_port())
    handle = b.AddNamedSystem("handle_state", Multiplexer([2, 2]))
    b.Connect(pos.get_output_port(), handle.get_input_port(0))
    b.Connect(vel.get_output_port(), handle.get_input_port(1))
    b.ExportOutput(handle.get_output_port(), names.state_estimated)
    human_force = station.ports["human_force"]
    lower, upper = HmanWorkspace(plant, robot, JOINT_NAMES, scenario.workspace_margin)
    # the force as the controller measures it: f_h itself, or with the supervisor, with the
    # scenario's faults
    sensed, supervisor = human_force, None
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
                initial_command=initial_reference,
            ),
        )
        b.Connect(sensed, supervisor.GetInputPort("sample"))
        b.ExportInput(supervisor.GetInputPort("force"), names.force_peak)
        # the supervisor watches the reference [X_d, Xdot_d]
        command = b.AddNamedSystem("command_split", Demultiplexer([2, 2]))
        b.ExportInput(command.get_input_port(), names.state_desired)
        b.Connect(command.get_output_port(0), supervisor.GetInputPort("command"))
        b.Connect(command.get_output_port(1), supervisor.GetInputPort("command_velocity"))
        AddSafetyButtons(b, supervisor, emergency_button_time, reset_time)
        b.ExportOutput(supervisor.GetOutputPort("status"), names.status)
    b.ExportOutput(sensed, names.force)
    b.ExportInput(station.ports["disturbance_desired_state"], names.state_reference)
    # the force as the generalized force on the joints x, y (the identity Jacobian), clamped
    # to the actuators' effort limit: with the desired-state input unconnected, Drake 1.51's
    # plant ignores the actuation input of PD-controlled actuators (measured: 10 N on the
    # x actuator, no motion), so the actuation port cannot carry it
    limit = np.array(
        [plant.get_joint_actuator(a).effort_limit() for a in plant.GetJointActuatorIndices(robot)]
    )
    saturation = b.AddNamedSystem("effort_limit", Saturation(-limit, limit))
    b.ExportInput(saturation.get_input_port(), names.force_commanded)
    # with the user's forces (f_h + f_d, at the grip centre: the same generalized force)
    total = b.AddNamedSystem("plane_force", Adder(2, 2))
    to_joints = b.AddNamedSystem("joint_force", MatrixGain(ForceSelector(plant, robot)))
    b.Connect(saturation.get_output_port(), total.get_input_port(0))
    b.Connect(station.ports["user_force"], total.get_input_port(1))
    b.Connect(total.get_output_port(), to_joints.get_input_port())
    b.Connect(to_joints.get_output_port(), plant.get_applied_generalized_force_input_port())
    ports = {
        "X": pos.get_output_port(),
        "Xdot": vel.get_output_port(),
        "f_h": human_force,
        "f_d": station.ports["disturbance_force"],
    }
    if safety:
        ports["safety"] = supervisor.GetOutputPort("status")
        if scenario.faults:
            ports["f_h_sensed"] = sensed
    # one hold and one sink for all signals (rather than one pair per signal): the same
    # samples, fewer systems (benchmarks/bench_hman_path.py)
    log = AddSignalLog(b, ports, scenario.log_period)
    if meshcat is not None:
        light = SafetyLightPosition(station)
        AddStationScene(b, meshcat, station, scenario.visualization, supervisor, light, light_radius=0.02)
    diagram = b.Build()
    diagram.set_name("station")
    status_size = None if supervisor is None else supervisor.status_size
    return HmanStation(diagram, station, supervisor, log, names, (lower, upper), status_size)


@dc.dataclass
class HmanController:
    """What ``MakeHmanController`` built: the controller's Diagram, its parts (the PathFrame,
    the AdaptiveImpedanceController, the learner (None for the fixed impedance), the stop
    layer (None without the supervisor)) and its SignalLog (``X_d``, ``X_od``, ``rotation``,
    ``e``, ``e_path``, ``contouring_error``, ``u``, ``u1``, ``K``, ``D``; with the learner
    ``cycle``, ``offset``, ``force_error``, ``cycle_rms``, ``learning``; with the stop layer
    ``X_ref``)."""

    diagram: object
    frame: PathFrame
    impedance: AdaptiveImpedanceController
    learner: typing.Optional[PathTrajectoryLearner]
    stop_layer: typing.Optional[HmanStopLayer]
    log: SignalLog


def MakeHmanController(
    scenario: HmanPathScenario,
    path,
    names: HmanPortNames,
    workspace: typing.Optional[tuple] = None,
    status_size: typing.Optional[int] = None,
) -> HmanController:
    """Paper 003's controller (Fig. 3; see the module) on the desired path ``path``
    (``HmanDesiredPath``): the PathFrame, the trajectory learner (``scenario.controller``
    "adaptive"; the circle itself for "fixed"), u1 (eq. 14) and the AdaptiveImpedanceController,
    and, with ``scenario.safety.enabled``, HmanStopLayer between them and the supervisor's
    status, keeping the reference inside ``workspace`` ((lower, upper), m; the station's)
    and reading a status of ``status_size`` (the station's supervisor's).

    Inputs ``hman.state_estimated``, ``ft_sensor.force`` and, with the stop layer,
    ``safety.status``; outputs ``hman.force_commanded``, ``hman.state_reference`` and, with
    the stop layer, ``hman.state_desired`` and ``ft_sensor.force_peak`` (``names``)."""
    safety = scenario.safety.enabled
    if safety and (workspace is None or status_size is None):
        raise ValueError("the stop layer (safety.enabled) needs the station's workspace and status_size")
    b = DiagramBuilder()
    # tabulated at the control step: the controller's and the logger's samples read a row
    frame = b.AddNamedSystem("path_frame", PathFrame(path, sample_period=scenario.time_step))
    handle = b.AddNamedSystem("handle_state_split", Demultiplexer([2, 2]))
    b.ExportInput(handle.get_input_port(), names.state_estimated)
    b.Connect(handle.get_output_port(0), frame.GetInputPort("position"))
    b.Connect(handle.get_output_port(1), frame.GetInputPort("velocity"))
    impedance = b.AddNamedSystem("adaptive_impedance", AdaptiveImpedanceController(scenario.impedance_params))
    # the force as the learner and u1 measure it: ft_sensor.force itself, or with the
    # supervisor, through the stop layer's guard
    force = []  # the inputs ft_sensor.force feeds
    layer = None
    if safety:
        lower, upper = workspace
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
                status_size,
            ),
        )
        force.append(layer.GetInputPort("sensed_force"))
        b.ExportOutput(layer.GetOutputPort("supervised_force"), names.force_peak)
        b.ExportInput(layer.GetInputPort("status"), names.status)
        guard = b.AddNamedSystem("guarded_force_split", Demultiplexer([2, 2]))
        b.Connect(layer.GetOutputPort("guarded_force"), guard.get_input_port())
        force_for_feedforward, force_for_learner = guard.get_output_port(0), guard.get_output_port(1)
    # R, e and e_dot, read every step, from PathFrame's one combined port (one call into
    # Python a step instead of three), split in C++
    split = b.AddNamedSystem("path_frame_split", Demultiplexer([4, 2, 2]))
    b.Connect(frame.GetOutputPort("rotation_and_errors"), split.get_input_port())
    rotation, e_path, e_path_rate = (split.get_output_port(i) for i in range(3))
    learner = None
    if scenario.controller == "adaptive":
        learner = b.AddNamedSystem("learner", PathTrajectoryLearner(scenario.learner_params, path))
        if safety:
            b.Connect(force_for_learner, learner.GetInputPort("force"))
        else:
            force.append(learner.GetInputPort("force"))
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
    else:
        source = b.AddNamedSystem("desired_state", TrajectorySource(path, output_derivative_order=1))
        accel_source = b.AddNamedSystem("desired_acceleration", TrajectorySource(path.MakeDerivative(2)))
        desired, acceleration = source.get_output_port(), accel_source.get_output_port()
        e, e_dot = e_path, e_path_rate
    ff_in = b.AddNamedSystem("feedforward_inputs", Multiplexer([4, 2, 2]))
    ff = b.AddNamedSystem("feedforward", FeedForward(scenario))
    b.Connect(desired, ff_in.get_input_port(0))
    b.Connect(acceleration, ff_in.get_input_port(1))
    if safety:
        b.Connect(force_for_feedforward, ff_in.get_input_port(2))
    else:
        force.append(ff_in.get_input_port(2))
    b.Connect(ff_in.get_output_port(), ff.get_input_port())
    b.ExportInput(force[0], names.force)
    for port in force[1:]:
        b.ConnectInput(names.force, port)
    reference = desired  # what the controller tracks, [X_r, V_r]
    u1 = ff.get_output_port()
    if safety:
        # the supervisor (the station's) watches the reference; the layer hands the
        # controller its inputs
        b.ExportOutput(desired, names.state_desired)
        b.Connect(desired, layer.GetInputPort("desired_state"))
        b.Connect(acceleration, layer.GetInputPort("desired_acceleration"))
        live = b.AddNamedSystem("controller_live_inputs", Multiplexer([4, 2, 2, 2]))
        for i, port in enumerate((rotation, e, e_dot, u1)):
            b.Connect(port, live.get_input_port(i))
        b.Connect(live.get_output_port(), layer.GetInputPort("live"))
        b.ConnectInput(names.state_estimated, layer.GetInputPort("handle_state"))
        b.Connect(impedance.GetOutputPort("damping"), layer.GetInputPort("damping"))
        inputs = b.AddNamedSystem("controller_inputs_split", Demultiplexer([4, 2, 2, 2]))
        b.Connect(layer.GetOutputPort("controller_inputs"), inputs.get_input_port())
        rotation_in, e_in, e_dot_in, u1_in = (inputs.get_output_port(i) for i in range(4))
        reference = layer.GetOutputPort("reference")
    else:
        rotation_in, e_in, e_dot_in, u1_in = rotation, e, e_dot, u1
    b.ExportOutput(reference, names.state_reference)
    b.Connect(e_in, impedance.GetInputPort("task_error"))
    b.Connect(e_dot_in, impedance.GetInputPort("task_error_rate"))
    b.Connect(rotation_in, impedance.GetInputPort("rotation"))
    b.Connect(u1_in, impedance.GetInputPort("feedforward"))
    b.ExportOutput(impedance.GetOutputPort("force"), names.force_commanded)
    ports = {
        "X_d": desired,
        "X_od": frame.GetOutputPort("desired_position"),
        "rotation": rotation,
        "e": e,
        "e_path": e_path,
        "contouring_error": frame.GetOutputPort("contouring_error"),
        "u": impedance.GetOutputPort("force"),
        "u1": ff.get_output_port(),
        "K": impedance.GetOutputPort("stiffness"),
        "D": impedance.GetOutputPort("damping"),
    }
    if learner is not None:
        ports.update(
            cycle=learner.GetOutputPort("cycle"),
            offset=learner.GetOutputPort("tangential_offset"),
            force_error=learner.GetOutputPort("force_error"),
            cycle_rms=learner.GetOutputPort("cycle_force_error_rms"),
            learning=learner.GetOutputPort("learning"),
        )
    if safety:
        ports["X_ref"] = reference
    # one hold and one sink for all signals (rather than one pair per signal): the same
    # samples, 34 systems fewer (measured on the diagram before the seam: 2.6x -> 3.1x real
    # time before the Python systems were sped up; benchmarks/bench_hman_path.py)
    log = AddSignalLog(b, ports, scenario.log_period)
    diagram = b.Build()
    diagram.set_name("controller")
    return HmanController(diagram, frame, impedance, learner, layer, log)


def MakeHmanPathDiagram(
    scenario: HmanPathScenario,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    reset_time: typing.Optional[float] = None,
) -> HmanPathDiagram:
    """Builds the diagram of paper 003's Fig. 3 for ``scenario`` (copied, never changed): the
    station (``MakeHmanStation``) and the controller (``MakeHmanController``) on eq. 25's
    circle (``HmanDesiredPath``), joined by port name alone (``ConnectByPortName``; see the
    module for the seam).

    With ``scenario.safety.enabled`` (the default) the supervisor and HmanStopLayer join the
    loop (see the module); ``emergency_button_time`` (s) presses its emergency button then,
    held to the end, or, with ``reset_time`` (s, later), released 0.05 s before a reset at
    ``reset_time``. With ``meshcat`` the desired path is drawn (``DrawDesiredPath``) and the
    supervisor's state is a light beside the handle's workspace (``SafetyLightPosition``;
    green running, red on a stop, named after its reason)."""
    scenario = copy.deepcopy(scenario)
    path = HmanDesiredPath(scenario)
    station = MakeHmanStation(scenario, path.value(0.0)[:2, 0], meshcat, emergency_button_time, reset_time)
    controller = MakeHmanController(scenario, path, station.ports, station.workspace, station.status_size)
    if meshcat is not None:
        # static (drawn now, before the recording starts): in every frame of it
        DrawDesiredPath(meshcat, path, station.parts.kinematics.p_WOrigin, 2 * np.pi / scenario.robot_omega)
    b = DiagramBuilder()
    b.AddSystem(station.diagram)
    b.AddSystem(controller.diagram)
    ConnectByPortName(b, station.diagram, controller.diagram)
    logs = (station.log, controller.log)
    logged = {name for log in logs for name in log.signals}
    log = MergedSignalLog(logs, tuple(name for name in LOGGED_SIGNALS if name in logged))
    return HmanPathDiagram(
        b.Build(),
        station.parts,
        controller.frame,
        controller.impedance,
        controller.learner,
        path,
        log,
        station.supervisor,
        controller.stop_layer,
        station.workspace,
        station.diagram,
        controller.diagram,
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
