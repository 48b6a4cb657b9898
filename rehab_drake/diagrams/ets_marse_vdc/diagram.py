"""The diagram of paper 002's control architecture (Figs. 5-6) on the ETS-MARSE: the robot's
station and paper 002's controller, joined by port name alone (``rehab_drake.diagrams.seam``).

    station:    plant (the ETS-MARSE, the user's arm in its context [, the elastic band])
                [-> ForceTorqueSensor [-> SensorFaultInjector] -> TaskWrench -> ft_sensor.wrench]
                ets_marse.position, .velocity [-> SafetySupervisor] -> ets_marse.position_commanded
                [ets_marse.acceleration [-> SupervisedAcceleration] -> .acceleration_commanded]
                ets_marse.torque -> plant;  plant -> ets_marse.state_estimated
                [walls.phase -> UserScript -> UserIntentForce -> plant (the wall test's user)]
    controller: passive (Fig. 10):   planner (eq. 22) -> [q_d; qdot_d], qddot_d
                band (Figs. 11-13):  planner -> JointAdmittance (eqs. 25-26, assistive) <-
                                     ft_sensor.wrench
                walls (Figs. 14-15): JointAdmittance (eq. 27, active) <-> VirtualWalls
                                     -> walls.phase
                -> ets_marse.position, .velocity [, .acceleration]
                ets_marse.position_commanded [, .acceleration_commanded], .state_estimated
                -> inner loop -> ets_marse.torque
    inner loop: VirtualDecompositionController (eqs. 1-20, 1 ms), or the PID (its integral,
        JointPidIntegral, here; its P and D the plant's own PD in the station), or Drake's
        InverseDynamicsController on the nominal model (clipped to the effort limits).

The seam, and why it runs there. The SafetySupervisor is the robot side's (a protective stop
must not depend on the controller it guards against), and it watches the joint command
[q; qdot] that enters the inner loop, as it did before the split; the inner loop (the VDC, or
a comparison controller) is paper 002's algorithm. So the command crosses the seam twice:
the controller sends its command (the planner's, the admittance's or the walls') and the
planner's acceleration, the station's supervisor returns what it lets through, and the
controller's inner loop sends its torque back::

    controller -> station                      station -> controller
    ets_marse.position      (7) q_d            ets_marse.state_estimated     (14) [q; v]
    ets_marse.velocity      (7) qdot_d         ets_marse.position_commanded  (14) [q; qdot]
    ets_marse.acceleration  (7) qddot_d *      ets_marse.acceleration_commanded (7) *
    ets_marse.torque        (7) tau **         ft_sensor.wrench      (6) [m; f] (band, walls)
    walls.phase             (1) (walls)        safety.status (status_size) (supervisor on)

(* with the planner, passive, band and the comparison, to an inner loop that takes it: VDC
and computed torque; ** with the PID its integral action, see below.)
``position_commanded`` is the supervisor's ``safe_command`` (without it, the command
itself), ``acceleration_commanded`` the acceleration as SupervisedAcceleration passes it
(zero while a stop holds the pose). No algebraic loop: the supervisor's command
feeds through, but the VDC's torque is state (held over the 1 ms step) and the computed
torque's enters the plant's force input, which has no feedthrough to its state.

``ft_sensor.wrench`` is the user's wrench at the grip centre in frame 0 (``link_0``), the
sensor's load taken out (TaskWrench), from the reading as the station's faults leave it: a
real sensor's payload compensation, on the robot's side, because the supervisor watches that
force (the user's force at the grip), and it needs the bodies' poses, which the controller
does not get. The user (the limb systems: the elastic band, the wall test's UserScript and
UserIntentForce) is the station's; the scripted user watches the walls' phase (the user
sees the robot hold at the wall and return, Fig. 15), the one signal of the controller the
station reads besides the command and the torque.

The PID: its P and D are the plant's own PD (implicit in the discrete solver, as a drive's
position servo), armed in the station with ``scenario.pid``'s kp and kd and the safe
command as its desired state; its I part (JointPidIntegral) is the controller's, its
actuation sent as ``ets_marse.torque``, which the station puts on the actuation input,
beside the PD (Drake's hardware stations' ``iiwa.torque``). With VDC and computed torque
the PD is unarmed and ``ets_marse.torque`` is the joints' applied generalized force.

The controller's own model. The VDC reads the chain's geometry and its nominal parameters
(the arm of ``scenario.arm`` at scale 1, ``NominalPlantContext``) at construction, the
computed torque runs inverse dynamics on one, the admittance (its Jacobian), the walls
(the handle's position) and the planner (inverse kinematics) need the robot's kinematics:
the controller holds a model of its own (``MakeEtsMarseControllerModel``: a plant of the
ETS-MARSE alone, at REST_POSTURE like the simulated one, and its EtsMarseKinematics), never
the simulated plant. Its numbers are the simulated plant's to the bit (the same model file,
the same chain; measured: the VDC's geometry and nominal parameters, the IK solutions, the
plan's samples and the Jacobians all equal), so the runs are those of before the split.

Each side logs its own signals (``AddSignalLog``, every ``log_period``): the station what
only it has, the plant's state, the wrenches (the user's at the grip, the true reading, with
faults the faulty reading and the true wrench at the grip), the user's force, the command it
got and the command it passed on and the supervisor's status, and with the PID the plant's
net actuation; the controller its plan, the admittance's deflection and torque, the walls'
phase and refusal and the inner loop's torque. ``MergedSignalLog`` reads both as one.

The systems: ``TaskWrench`` (``rehab_drake.systems.task_wrench``) and
``SupervisedAcceleration`` (``rehab_drake.systems.supervised_acceleration``) serve any
experiment with a handle's wrist sensor or a supervised feedforward acceleration;
``UserScript`` (here) is this experiment's own (its docstring says why).
"""

import copy
import dataclasses as dc
import typing

import numpy as np
from pydrake.geometry import Box, Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    Multiplexer,
    PassThrough,
    Saturation,
    TrajectorySource,
)

from rehab_drake.common.simulation import AddSignalLog, MergedSignalLog, SignalLog
from rehab_drake.diagrams.ets_marse_vdc.scenario import EtsMarseVdcScenario
from rehab_drake.diagrams.seam import ConnectByPortName, PortNames
from rehab_drake.diagrams.stations import AddEtsMarseStation, AddStationScene, Station
from rehab_drake.limbs.arm_band import AddUserIntentForce
from rehab_drake.limbs.arm_mass import ArmMassParams, SetArmMass
from rehab_drake.models import AddRobot
from rehab_drake.models.cubic_planner import SolveJointPosition
from rehab_drake.models.ets_marse.exercises import REST_POSTURE, MakeSquareJointTrajectory
from rehab_drake.models.ets_marse.kinematics import EtsMarseKinematics
from rehab_drake.systems import (
    PHASE_FREE,
    AddSafetyButtons,
    AddSensorFaults,
    JointAdmittance,
    JointPidIntegral,
    SafetySupervisor,
    SupervisedAcceleration,
    TaskWrench,
    VirtualDecompositionController,
    VirtualWalls,
)

N = 7
#: With the supervisor on, the largest deceleration (rad/s^2) with which the admittance's
#: command approaches a joint limit (JointAdmittanceParams.limit_deceleration): it brakes
#: from v over v^2 / (2 a), 36 mrad from 0.6 rad/s (joint 3 in Fig. 14), 77 mrad from the
#: packaged runs' fastest command, 0.88 rad/s. Chosen by measurement on Fig. 14's run: with 5
#: the fastest command after joint 3 reaches its limit is 0.59 rad/s (the bare loop's,
#: safety off: 0.64 rad/s); with 20, 1.31 rad/s (wrist joint 5 swung); with no braking,
#: 2 rad/s and a command_rate stop at 10.17 s.
ADMITTANCE_LIMIT_DECELERATION = 5.0

#: The walls' phase (VirtualWalls' ``phase``), as the controller sends it to the wall test's
#: scripted user in the station.
WALL_PHASE = "walls.phase"


@dc.dataclass(frozen=True)
class EtsPortNames(PortNames):
    """The seam's names (``PortNames``) and the ETS-MARSE's own: the acceleration the
    controller sends and the station returns, the torque, the walls' phase."""

    @property
    def acceleration(self) -> str:
        """The station's input: the feedforward joint acceleration qddot_d (the planner's)."""
        return f"{self.robot}.acceleration"

    @property
    def acceleration_commanded(self) -> str:
        """The station's output: the acceleration as the supervisor passes it."""
        return f"{self.robot}.acceleration_commanded"

    @property
    def torque(self) -> str:
        """The station's input: the inner loop's joint torque (velocity order)."""
        return f"{self.robot}.torque"

    @property
    def wall_phase(self) -> str:
        """The station's input in the wall test: VirtualWalls' phase."""
        return WALL_PHASE


#: The seam's names of the experiment.
ETS_PORTS = EtsPortNames("ets_marse", sensor="ft_sensor")


class UserScript(LeafSystem):
    """Where the user's intent force aims in the wall test (``WallTestParams``' script).

    .. pydrake_system::

        name: UserScript
        input_ports:
        - phase
        - body_poses
        output_ports:
        - target

    ``target`` (3, world): before ``push_start`` and, in mode 2, from the wall hit until
    control is given back (VirtualWalls' ``phase`` back to free), the grip centre itself
    (no force but the user's damping); otherwise the push point beyond the wall; in mode 1
    from ``release_time`` ``line_start`` and from ``continue_time`` (in mode 2 after the
    return) ``line_end``. The stage is
    discrete state updated every ``time_step`` from the phase: 0 pushing, 1 relaxed (mode 2
    after a hit), 2 going to line_end (mode 2 after the return).

    The experiment's own, not a ``rehab_drake.systems`` system: it is the script of paper
    002's wall test (Figs. 14-15: ``WallTestParams``' times, line and push point beyond the
    wall, the user relaxing while mode 2 holds and returns), which no other experiment runs.
    It is the station's (the simulated user), and reads the walls' phase from the
    controller (``walls.phase``).
    """

    def __init__(self, plant, robot, walls, time_step: float):
        super().__init__()
        ctx = plant.CreateDefaultContext()
        X_W0 = plant.GetBodyByName("link_0", robot).EvalPoseInWorld(ctx)
        push = np.add(walls.line_start, (0.0, walls.offset + walls.push_overshoot, 0.0))
        self._push = X_W0 @ push
        self._end = X_W0 @ np.asarray(walls.line_end)
        self._start = X_W0 @ np.asarray(walls.line_start)
        self._walls = walls
        handle = plant.GetFrameByName("handle_point", robot)
        self._handle_body = handle.body().index()
        self._p_HQ = handle.GetFixedPoseInBodyFrame().translation().copy()
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        self._stage = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=time_step, offset_sec=0.0, update=self._update)
        self.DeclareVectorOutputPort("target", 3, self._calc)

    def _update(self, context, state):
        stage = context.get_discrete_state(self._stage).GetAtIndex(0)
        phase = self._phase.Eval(context)[0]
        if self._walls.mode == 2:
            if stage == 0 and phase != PHASE_FREE:
                stage = 1
            elif stage == 1 and phase == PHASE_FREE:
                stage = 2
        state.set_value(self._stage, [stage])

    def _calc(self, context, output):
        t = context.get_time()
        w = self._walls
        stage = context.get_discrete_state(self._stage).GetAtIndex(0)
        if t < w.push_start or stage == 1:
            target = self._poses.Eval(context)[int(self._handle_body)] @ self._p_HQ
        elif (w.mode == 1 and t >= w.continue_time) or stage == 2:
            target = self._end
        elif w.mode == 1 and t >= w.release_time:
            target = self._start
        else:
            target = self._push
        output.SetFromVector(target)


#: The logged signals in a run's order (``MergedSignalLog.Read``): the station's and the
#: controller's interleaved as they were logged before the seam.
SIGNAL_ORDER = (
    "state",
    "plan",
    "wrench",
    "sensor_wrench",
    "delta_q",
    "admittance_torque",
    "sensed_wrench",
    "true_wrench",
    "phase",
    "refused",
    "user_force",
    "proposed_command",
    "safety",
    "command",
    "torque",
)


@dc.dataclass
class EtsMarseVdcDiagram:
    """What MakeEtsMarseVdcDiagram built: the diagram of the station and the controller
    joined by port name, their parts, the initial joint angles ``q0``, the planned
    trajectory ``plan`` (None in the wall test) and the logged signals (``log``, an
    MergedSignalLog: ``log.Read(root_context)``).

    Attributes:
        station: the station's parts (``Station``: the simulated plant, the robot, its
            kinematics).
        controller: the inner loop (the VDC, the PID's JointPidIntegral or the
            InverseDynamicsController).
        admittance, walls: the controller's JointAdmittance and VirtualWalls, or None.
        supervisor: the station's SafetySupervisor, or None.
        station_diagram, controller_diagram: the two sub-diagrams.
    """

    diagram: object
    station: object
    controller: object
    admittance: object
    walls: object
    plan: object
    q0: np.ndarray
    log: MergedSignalLog
    nominal_arm: ArmMassParams
    subject_arm: ArmMassParams
    supervisor: typing.Optional[SafetySupervisor] = None
    station_diagram: object = None
    controller_diagram: object = None

    def SetSubject(self, root_context) -> None:
        """Puts the subject's arm (``subject_arm``) into the plant's context (after
        ``SetRandomContext``, which resets body parameters)."""
        plant = self.station.plant
        SetArmMass(
            plant, plant.GetMyMutableContextFromRoot(root_context), self.station.robot, self.subject_arm
        )


def NominalPlantContext(plant, robot, arm: ArmMassParams):
    """A context of ``plant`` holding the nominal arm (the arm's body mass at scale 1): the
    model the controllers are given."""
    ctx = plant.CreateDefaultContext()
    SetArmMass(plant, ctx, robot, dc.replace(arm, scale=1.0))
    return ctx


def EtsCommandLimits(scenario: EtsMarseVdcScenario, kinematics):
    """(lower, upper): the joints' limits less the scenario's ``workspace_margin``, rad:
    where the supervisor lets the joint command go."""
    lower = np.asarray(kinematics.lower, float) + scenario.workspace_margin
    upper = np.asarray(kinematics.upper, float) - scenario.workspace_margin
    return lower, upper


def EtsInitialPosition(scenario: EtsMarseVdcScenario, kinematics) -> np.ndarray:
    """The run's initial joint angles: the wall test's line start (inverse kinematics from
    REST_POSTURE), else REST_POSTURE."""
    if scenario.experiment == "walls":
        return SolveJointPosition(
            kinematics, scenario.walls.line_start, REST_POSTURE, label="walls.line_start"
        )
    return np.asarray(REST_POSTURE, float)


def SendsAcceleration(scenario: EtsMarseVdcScenario, controller: typing.Optional[str] = None) -> bool:
    """Whether the seam carries the planner's acceleration (``ets_marse.acceleration`` and
    ``.acceleration_commanded``): with the planner (passive, band, comparison) to an inner
    loop that takes it (VDC, computed torque; not the PID)."""
    kind = scenario.controller if controller is None else controller
    return scenario.experiment != "walls" and kind != "pid"


def _Experiment(scenario: EtsMarseVdcScenario) -> str:
    """The run's experiment: the comparison's runs are passive runs."""
    return "passive" if scenario.experiment == "comparison" else scenario.experiment


@dc.dataclass
class EtsMarseVdcStation:
    """What ``MakeEtsMarseVdcStation`` built: the station's Diagram, its parts (``Station``),
    the supervisor (None when off), its log (a SignalLog), its names (``EtsPortNames``), the
    initial joint angles and the subject's arm."""

    diagram: object
    parts: Station
    supervisor: typing.Optional[SafetySupervisor]
    log: SignalLog
    ports: EtsPortNames
    q0: np.ndarray
    subject_arm: ArmMassParams


def MakeEtsMarseVdcStation(
    scenario: EtsMarseVdcScenario,
    controller: typing.Optional[str] = None,
    arm_scale: typing.Optional[float] = None,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    names: EtsPortNames = ETS_PORTS,
) -> EtsMarseVdcStation:
    """The experiment's station (see the module's docstring): the ETS-MARSE
    (``AddEtsMarseStation``) with the elastic band (band), the force/torque sensor, the
    scenario's faults and TaskWrench (band, walls), the wall test's user (walls), the
    SafetySupervisor (``scenario.safety``) on the command and SupervisedAcceleration on the
    acceleration, the scripted emergency button (``emergency_button_time``, s; None never)
    and, for the inner loop ``controller`` "pid" (default ``scenario.controller``), the
    plant's PD armed with ``scenario.pid``'s gains. The subject's arm (``arm_scale``, default
    ``scenario.arm.scale``) is put into the plant's context by ``SetSubject``. With
    ``meshcat`` the robot, the user's arm, the band, the wall test's scene and the
    supervisor's light (beside the handle) are drawn."""
    kind = scenario.controller if controller is None else controller
    experiment = _Experiment(scenario)
    subject = dc.replace(scenario.arm, scale=scenario.arm.scale if arm_scale is None else arm_scale)
    safety = scenario.safety.enabled
    if emergency_button_time is not None and not safety:
        raise ValueError("emergency_button_time needs the supervisor (safety.enabled)")
    sensing = experiment in ("band", "walls")
    b = DiagramBuilder()
    station = AddEtsMarseStation(
        b,
        scenario.plant_config,
        band=scenario.band.Params() if experiment == "band" else None,
        arm_visuals=meshcat is not None and subject.body_mass > 0,
        sensor_params=scenario.sensor if sensing else None,
    )
    plant, robot, kin = station.plant, station.robot, station.kinematics
    q0 = EtsInitialPosition(scenario, kin)
    position = b.AddNamedSystem("position_command", PassThrough(N))
    velocity = b.AddNamedSystem("velocity_command", PassThrough(N))
    b.ExportInput(position.get_input_port(), names.position)
    b.ExportInput(velocity.get_input_port(), names.velocity)
    command = b.AddNamedSystem("command", Multiplexer([N, N]))  # [q; qdot] as the station got it
    b.Connect(position.get_output_port(), command.get_input_port(0))
    b.Connect(velocity.get_output_port(), command.get_input_port(1))
    ports = {"state": station.ports["state"]}
    force = sensed = None
    if sensing:
        # the sensor's reading as its consumers get it: with the scenario's faults, if any
        sensed = AddSensorFaults(
            b, station.ports["wrench"], scenario.faults, scenario.sensor.time_step, scenario.random_seed
        )
        task = b.AddNamedSystem("task_wrench", TaskWrench(plant, robot))
        b.Connect(sensed, task.GetInputPort("sensor_wrench"))
        b.Connect(station.ports["body_poses"], task.GetInputPort("body_poses"))
        force = task.get_output_port()
        b.ExportOutput(force, names.wrench)
        ports.update(wrench=force, sensor_wrench=station.ports["wrench"])
        if scenario.faults:
            # the user's true wrench (before the faults), for the fault matrix's measures
            true = b.AddNamedSystem("true_task_wrench", TaskWrench(plant, robot))
            b.Connect(station.ports["wrench"], true.GetInputPort("sensor_wrench"))
            b.Connect(station.ports["body_poses"], true.GetInputPort("body_poses"))
            ports.update(sensed_wrench=sensed, true_wrench=true.get_output_port())
    if experiment == "walls":
        user_params = scenario.walls.user.Params(scenario.walls.push_start)
        user = AddUserIntentForce(b, plant, robot, user_params, target_from_input=True)
        script = b.AddNamedSystem("user_script", UserScript(plant, robot, scenario.walls, scenario.time_step))
        b.ExportInput(script.GetInputPort("phase"), names.wall_phase)
        b.Connect(station.ports["body_poses"], script.GetInputPort("body_poses"))
        b.Connect(script.get_output_port(), user.GetInputPort("target_position"))
        ports["user_force"] = user.GetOutputPort("force")
    supervisor = None
    commanded = command.get_output_port()
    if safety:
        supervisor = _AddSupervisor(
            b,
            scenario,
            kin,
            position.get_output_port(),
            velocity.get_output_port(),
            force,
            sensed,
            q0,
            emergency_button_time,
        )
        ports.update(proposed_command=commanded, safety=supervisor.GetOutputPort("status"))
        commanded = supervisor.GetOutputPort("safe_command")
        b.ExportOutput(supervisor.GetOutputPort("status"), names.status)
    if SendsAcceleration(scenario, kind):
        acceleration = b.AddNamedSystem("acceleration_command", PassThrough(N))
        b.ExportInput(acceleration.get_input_port(), names.acceleration)
        accepted = acceleration.get_output_port()
        if supervisor is not None:
            gate = b.AddNamedSystem(
                "supervised_acceleration",
                SupervisedAcceleration(N, supervisor.status_size, scenario.safety.rest_time),
            )
            b.Connect(accepted, gate.GetInputPort("acceleration"))
            b.Connect(supervisor.GetOutputPort("status"), gate.GetInputPort("safety_status"))
            accepted = gate.GetOutputPort("acceleration")
        b.ExportOutput(accepted, names.acceleration_commanded)
    if kind == "pid":
        # the drives' position servo: the plant's own PD on the command the supervisor passed;
        # the controller's integral action adds to the actuation
        _ArmPlantPd(plant, robot, scenario.pid)
        b.Connect(commanded, plant.get_desired_state_input_port(robot))
        b.ExportInput(plant.get_actuation_input_port(robot), names.torque)
    else:
        b.ExportInput(plant.get_applied_generalized_force_input_port(), names.torque)
    b.ExportOutput(commanded, names.position_commanded)
    b.ExportOutput(plant.get_state_output_port(robot), names.state_estimated)
    ports["command"] = commanded
    if kind == "pid":
        ports["torque"] = plant.get_net_actuation_output_port(robot)
    log = AddSignalLog(b, ports, scenario.log_period)
    if meshcat is not None:
        light = _LightPosition(plant, robot, q0)
        AddStationScene(b, meshcat, station, scenario.visualization, supervisor, light, light_radius=0.02)
        if experiment == "walls":
            DrawWallTest(meshcat, plant, robot, scenario.walls)
    diagram = b.Build()
    diagram.set_name("station")
    return EtsMarseVdcStation(diagram, station, supervisor, log, names, q0, subject)


def _ArmPlantPd(plant, robot, pid) -> None:
    """Sets ``pid``'s kp and kd (JointPidParams, by actuator name) on the plant's PD of
    ``robot``'s actuators, as ``AddJointPid`` does."""
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(robot)]
    for actuator, g in zip(actuators, pid.For([a.name() for a in actuators]), strict=True):
        actuator.set_controller_gains(PdControllerGains(p=g.kp, d=g.kd))


def _AddSupervisor(b, scenario, kin, position, velocity, force, sensed, q0, emergency_button_time):
    """The SafetySupervisor on the joint command (``position``, ``velocity``) that enters the
    inner loop, with the joints' limits less ``workspace_margin`` as its workspace; with the
    sensor, watching the user's force at the grip (TaskWrench's force part, ``force``) and the
    (possibly faulty) raw reading ``sensed``; without (passive, comparison) the command and the
    button only (a zero force, no sensor checks)."""

    params = scenario.safety
    if force is None:
        params = dc.replace(params, stale_time=None, sensor_range=None)
        zero = b.AddNamedSystem("no_sensor", ConstantVectorSource([0.0])).get_output_port()
        force = sensed = zero
    lower, upper = EtsCommandLimits(scenario, kin)
    supervisor = b.AddNamedSystem(
        "safety_supervisor",
        SafetySupervisor(
            params,
            lower,
            upper,
            force_size=force.size(),
            sample_size=sensed.size(),
            force_indices=(3, 4, 5) if force.size() == 6 else (),
            with_velocity=True,
            initial_command=np.clip(q0, lower, upper),
        ),
    )
    b.Connect(position, supervisor.GetInputPort("command"))
    b.Connect(velocity, supervisor.GetInputPort("command_velocity"))
    b.Connect(force, supervisor.GetInputPort("force"))
    b.Connect(sensed, supervisor.GetInputPort("sample"))
    AddSafetyButtons(b, supervisor, emergency_button_time)
    return supervisor


@dc.dataclass
class EtsMarseControllerModel:
    """The controller's own model of the robot (``MakeEtsMarseControllerModel``): a plant of
    the ETS-MARSE alone, its model instance and its EtsMarseKinematics."""

    plant: MultibodyPlant
    robot: object
    kinematics: EtsMarseKinematics


def MakeEtsMarseControllerModel(scenario: EtsMarseVdcScenario) -> EtsMarseControllerModel:
    """The model the controller computes with, not the simulated plant: a MultibodyPlant
    (``scenario.plant_config.time_step``) holding the ETS-MARSE alone, at REST_POSTURE by
    default as the station's is, and its kinematics. The nominal arm goes into a context of
    it (``NominalPlantContext``) where a controller needs the dynamics."""
    plant = MultibodyPlant(scenario.plant_config.time_step)
    robot = AddRobot(plant, "ets_marse")
    plant.Finalize()
    plant.SetDefaultPositions(robot, np.asarray(REST_POSTURE, float))
    return EtsMarseControllerModel(plant, robot, EtsMarseKinematics(plant, robot))


@dc.dataclass
class EtsMarseVdcController:
    """What ``MakeEtsMarseVdcController`` built: the controller's Diagram, its model
    (``EtsMarseControllerModel``), the inner loop (``inner``), the admittance and the walls
    (or None), the plan (None in the wall test), the initial joint angles and its log (a
    SignalLog)."""

    diagram: object
    model: EtsMarseControllerModel
    inner: object
    admittance: typing.Optional[JointAdmittance]
    walls: typing.Optional[VirtualWalls]
    plan: object
    q0: np.ndarray
    log: SignalLog


def MakeEtsMarseVdcController(
    scenario: EtsMarseVdcScenario,
    controller: typing.Optional[str] = None,
    help: str = "high",
    names: EtsPortNames = ETS_PORTS,
) -> EtsMarseVdcController:
    """Paper 002's controller (see the module's docstring) with the inner loop
    ``controller`` (default ``scenario.controller``) and the admittance ``help`` ("high" or
    "low"; band experiment), on its own model (``MakeEtsMarseControllerModel``). With the
    supervisor on (``scenario.safety``) the admittance saturates inside the supervisor's
    window and brakes onto it (``ADMITTANCE_LIMIT_DECELERATION``). Its inputs and outputs
    are the seam's (``names``)."""
    kind = scenario.controller if controller is None else controller
    experiment = _Experiment(scenario)
    safety = scenario.safety.enabled
    model = MakeEtsMarseControllerModel(scenario)
    kin = model.kinematics
    q0 = EtsInitialPosition(scenario, kin)
    b = DiagramBuilder()
    exported = set()

    def Feed(name, port):
        """Feeds ``port`` from the controller's input ``name`` (exported at its first use)."""
        if name in exported:
            b.ConnectInput(name, port)
        else:
            b.ExportInput(port, name)
            exported.add(name)

    ports = {}
    admittance = walls = plan = None
    if experiment != "walls":
        sq = scenario.square
        plan = MakeSquareJointTrajectory(kin, sq.segment_time, sq.approach_time, sq.hold_time)
        source = b.AddNamedSystem("planner", TrajectorySource(plan, output_derivative_order=1))
        accel = b.AddNamedSystem("planner_acceleration", TrajectorySource(plan.MakeDerivative(2)))
        ports["plan"] = source.get_output_port()
    if experiment in ("band", "walls"):
        params = scenario.AdmittanceParams(help, "active" if experiment == "walls" else "assistive")
        if safety and params.limit_margin < scenario.workspace_margin:
            # the admittance saturates inside the supervisor's window (the joints' limits
            # less workspace_margin), so a user who pushes a joint to its limit is held
            # there without wind-up instead of tripping a workspace stop: measured, the
            # active admittance carried the free wrist joints to their limits in the wall
            # runs (Figs. 14-15), which stopped at 10.05 and 12.06 s with a limit margin of 0
            params = dc.replace(params, limit_margin=scenario.workspace_margin)
        dec = ADMITTANCE_LIMIT_DECELERATION
        if safety and (params.limit_deceleration is None or params.limit_deceleration > dec):
            # and it approaches those limits softly, so a joint stopped there does not fling
            # the others: measured, the hard stop of joint 3 at its limit (0.6 rad/s to rest
            # in one step) swung wrist joint 5 to 2 rad/s and stopped Fig. 14's run at
            # 10.17 s (command_rate); see ADMITTANCE_LIMIT_DECELERATION
            params = dc.replace(params, limit_deceleration=dec)
        admittance = b.AddNamedSystem("admittance", JointAdmittance(kin, params, wrench_size=6))
        Feed(names.state_estimated, admittance.GetInputPort("state"))
        Feed(names.wrench, admittance.GetInputPort("handle_wrench"))
        ports.update(
            delta_q=admittance.GetOutputPort("delta_q"),
            admittance_torque=admittance.GetOutputPort("joint_torque"),
        )
    if experiment == "passive":
        desired, acceleration = source.get_output_port(), accel.get_output_port()
    elif experiment == "band":
        b.Connect(source.get_output_port(), admittance.GetInputPort("desired_state"))
        desired, acceleration = admittance.GetOutputPort("desired_state"), accel.get_output_port()
    else:
        hold = b.AddNamedSystem("line_start", ConstantVectorSource(np.concatenate([q0, np.zeros(N)])))
        b.Connect(hold.get_output_port(), admittance.GetInputPort("desired_state"))
        walls = b.AddNamedSystem("walls", VirtualWalls(kin, scenario.walls.WallsParams(scenario.time_step)))
        Feed(names.state_estimated, walls.GetInputPort("state"))
        b.Connect(admittance.GetOutputPort("desired_state"), walls.GetInputPort("proposed_desired_state"))
        b.Connect(walls.GetOutputPort("desired_state"), admittance.GetInputPort("accepted_desired_state"))
        b.Connect(walls.GetOutputPort("refused"), admittance.GetInputPort("command_refused"))
        desired, acceleration = walls.GetOutputPort("desired_state"), None
        b.ExportOutput(walls.GetOutputPort("phase"), names.wall_phase)
        ports.update(phase=walls.GetOutputPort("phase"), refused=walls.GetOutputPort("refused"))
    split = b.AddNamedSystem("command_split", Demultiplexer([N, N]))
    b.Connect(desired, split.get_input_port())
    b.ExportOutput(split.get_output_port(0), names.position)
    b.ExportOutput(split.get_output_port(1), names.velocity)
    sends = SendsAcceleration(scenario, kind)
    if sends:
        b.ExportOutput(acceleration, names.acceleration)
    inner, torque = _AddInnerLoop(b, model, scenario, kind, Feed, names, sends)
    b.ExportOutput(torque, names.torque)
    if kind != "pid":  # the PID's torque is the plant's net actuation, the station's
        ports["torque"] = torque
    log = AddSignalLog(b, ports, scenario.log_period)
    diagram = b.Build()
    diagram.set_name("controller")
    return EtsMarseVdcController(diagram, model, inner, admittance, walls, plan, q0, log)


def _AddInnerLoop(b, model, scenario, kind, feed, names, with_acceleration):
    """The inner position loop ``kind`` on the controller's ``model``, fed (``feed``) the
    seam's state, safe command and (``with_acceleration``) acceleration; returns (system,
    torque port to send)."""
    plant, robot = model.plant, model.robot
    if kind == "vdc":
        vdc = b.AddNamedSystem(
            "vdc",
            VirtualDecompositionController(
                plant,
                robot,
                scenario.vdc.Params(),
                plant_context=NominalPlantContext(plant, robot, scenario.arm),
            ),
        )
        feed(names.state_estimated, vdc.GetInputPort("state"))
        feed(names.position_commanded, vdc.GetInputPort("desired_state"))
        if with_acceleration:
            feed(names.acceleration_commanded, vdc.GetInputPort("desired_acceleration"))
        return vdc, vdc.GetOutputPort("torque")
    if kind == "pid":
        # the PID's integral action (AddJointPid's JointPidIntegral): its P and D are the
        # plant's own PD, armed in the station
        actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(robot)]
        gains = scenario.pid.For([a.name() for a in actuators])
        split = b.AddNamedSystem("pid_desired_split", Demultiplexer([N, N]))
        feed(names.position_commanded, split.get_input_port())
        integral = b.AddNamedSystem(
            "pid_integral",
            JointPidIntegral(
                [a.joint().position_start() for a in actuators],
                plant.num_multibody_states(),
                [g.ki for g in gains],
                scenario.pid.integral_limit,
                scenario.pid.time_step,
            ),
        )
        b.Connect(split.get_output_port(0), integral.GetInputPort("desired_position"))
        feed(names.state_estimated, integral.GetInputPort("plant_state"))
        return integral, integral.GetOutputPort("actuation")
    # computed torque: the model's context holding the nominal arm
    ctx = NominalPlantContext(plant, robot, scenario.arm)
    kp = np.full(N, scenario.computed_torque_kp)
    kd = np.full(N, scenario.computed_torque_kd)
    ct = b.AddNamedSystem(
        "computed_torque", InverseDynamicsController(plant, kp, np.zeros(N), kd, True, plant_context=ctx)
    )
    ct._control_plant = plant  # the controller keeps a reference only: keep the plant alive
    feed(names.state_estimated, ct.get_input_port_estimated_state())
    feed(names.position_commanded, ct.get_input_port_desired_state())
    if with_acceleration:
        feed(names.acceleration_commanded, ct.get_input_port_desired_acceleration())
    else:
        zero = b.AddNamedSystem("zero_acceleration", ConstantVectorSource(np.zeros(N)))
        b.Connect(zero.get_output_port(), ct.get_input_port_desired_acceleration())
    limit = np.array(
        [plant.get_joint_actuator(a).effort_limit() for a in plant.GetJointActuatorIndices(robot)]
    )
    clip = b.AddNamedSystem("effort_limit", Saturation(-limit, limit))
    b.Connect(ct.get_output_port_control(), clip.get_input_port())
    return ct, clip.get_output_port()


def MakeEtsMarseVdcDiagram(
    scenario: EtsMarseVdcScenario,
    controller: str = None,
    help: str = "high",
    arm_scale: float = None,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
) -> EtsMarseVdcDiagram:
    """Builds one run of ``scenario`` (copied, never changed): the station
    (``MakeEtsMarseVdcStation``) and the controller (``MakeEtsMarseVdcController``) joined
    by port name alone (``ConnectByPortName``). Its experiment runs with the inner loop
    ``controller`` (default ``scenario.controller``), the admittance ``help`` ("high" or
    "low"; band experiment) and the subject's arm at ``arm_scale`` (default
    ``scenario.arm.scale``). The comparison's runs are passive runs of each controller and
    subject. The plant's own PD is armed only for the PID (its desired-state input is
    connected there alone).

    With ``scenario.safety.enabled`` (the default) the SafetySupervisor sits on the joint
    command that enters the inner loop (the station's, on the controller's command);
    ``emergency_button_time`` (s) presses its emergency button then (and holds it), None
    never. ``scenario.faults`` puts a SensorFaultInjector between the sensor and its
    consumers (none: nothing is added). With ``meshcat`` the supervisor's state is a light
    beside the handle (SafetyStatusDisplay)."""
    scenario = copy.deepcopy(scenario)
    station = MakeEtsMarseVdcStation(scenario, controller, arm_scale, meshcat, emergency_button_time)
    control = MakeEtsMarseVdcController(scenario, controller, help, station.ports)
    b = DiagramBuilder()
    b.AddSystem(station.diagram)
    b.AddSystem(control.diagram)
    ConnectByPortName(b, station.diagram, control.diagram)
    return EtsMarseVdcDiagram(
        b.Build(),
        station.parts,
        control.inner,
        control.admittance,
        control.walls,
        control.plan,
        station.q0,
        MergedSignalLog((station.log, control.log), SIGNAL_ORDER),
        scenario.arm,
        station.subject_arm,
        station.supervisor,
        station.diagram,
        control.diagram,
    )


#: Where DrawWallTest draws, in meshcat's tree.
WALL_TEST_PATH = "/wall_test"


def DrawWallTest(meshcat, plant, robot, walls, path: str = WALL_TEST_PATH) -> None:
    """Draws the wall test's scene into ``meshcat``, static (the objects are set once, before
    the recording starts, so every frame of it shows them): the virtual wall (``walls.wall``)
    as a translucent red pane 3 mm thick, spanning the line's length plus 10 cm at each end
    and 12 cm above and below it (the wall itself is a plane); the planned path, the line from
    ``line_start`` to ``line_end``, as a green rod (3 mm) with a sphere at each end. Both are in
    frame 0 (``link_0``), placed in the world by link_0's pose. Paths: ``<path>/wall``,
    ``<path>/line``, ``<path>/line_start``, ``<path>/line_end``."""
    ctx = plant.CreateDefaultContext()
    X_W0 = plant.GetBodyByName("link_0", robot).EvalPoseInWorld(ctx)
    start, end = np.asarray(walls.line_start, float), np.asarray(walls.line_end, float)
    wall = walls.wall
    normal = np.asarray(wall.normal, float) / np.linalg.norm(wall.normal)
    along = end - start
    along = along - (along @ normal) * normal  # the line's direction within the wall's plane
    along /= np.linalg.norm(along)
    up = np.cross(normal, along)
    R_0P = np.column_stack([along, normal, up])  # the pane's axes in frame 0
    ends = [(p - start) @ along for p in (start, end)]
    centre = (
        start
        + ((np.asarray(wall.point, float) - start) @ normal) * normal
        + 0.5 * (ends[0] + ends[1]) * along
    )
    length = abs(ends[1] - ends[0]) + 0.2
    X_0P = RigidTransform(RotationMatrix(R_0P), centre)
    meshcat.SetObject(f"{path}/wall", Box(length, 0.003, 0.24), Rgba(0.9, 0.2, 0.15, 0.35))
    meshcat.SetTransform(f"{path}/wall", X_W0 @ X_0P)
    # the path as a thin cylinder (a meshcat line is 1 pixel wide whatever its width says)
    axis = end - start
    R_0L = RotationMatrix.MakeFromOneVector(axis, 2)  # the cylinder's z along the line
    X_0L = RigidTransform(R_0L, 0.5 * (start + end))
    green = Rgba(0.1, 0.75, 0.2, 1.0)
    meshcat.SetObject(f"{path}/line", Cylinder(0.003, float(np.linalg.norm(axis))), green)
    meshcat.SetTransform(f"{path}/line", X_W0 @ X_0L)
    for name, p in (("line_start", start), ("line_end", end)):
        meshcat.SetObject(f"{path}/{name}", Sphere(0.01), green)
        meshcat.SetTransform(f"{path}/{name}", RigidTransform(X_W0 @ p))


def _LightPosition(plant, robot, q0):
    """Where the safety light hangs: 15 cm above the grip centre's start (world), beside
    the handle and clear of the arm."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, robot, q0)
    p_WQ = plant.GetFrameByName("handle_point", robot).CalcPoseInWorld(ctx).translation()
    return p_WQ + np.array([0.0, 0.0, 0.15])


__all__ = [
    "ADMITTANCE_LIMIT_DECELERATION",
    "ETS_PORTS",
    "SIGNAL_ORDER",
    "WALL_PHASE",
    "WALL_TEST_PATH",
    "DrawWallTest",
    "EtsCommandLimits",
    "EtsInitialPosition",
    "EtsMarseControllerModel",
    "EtsMarseVdcController",
    "EtsMarseVdcDiagram",
    "EtsMarseVdcStation",
    "EtsPortNames",
    "MakeEtsMarseControllerModel",
    "MakeEtsMarseVdcController",
    "MakeEtsMarseVdcDiagram",
    "MakeEtsMarseVdcStation",
    "NominalPlantContext",
    "SendsAcceleration",
    "UserScript",
]
