"""The diagram of paper 002's control architecture (Figs. 5-6) on the ETS-MARSE.

    planner (PlanCubicJointTrajectory / MakeSquareJointTrajectory, eq. 22) -> [q_d; qdot_d]
    passive (Fig. 10):   [q_d; qdot_d], qddot_d -> inner loop -> plant
    band (Figs. 11-13):  sensor wrench -> TaskWrench -> JointAdmittance (eq. 26, assistive)
                         -> [q_a; qdot_a] -> inner loop
    walls (Figs. 14-15): UserScript -> UserIntentForce on the handle; sensor -> TaskWrench ->
                         JointAdmittance (eq. 27, active) -> VirtualWalls -> inner loop, the
                         walls' command and refusal back to the admittance (anti-windup)
    inner loop: VirtualDecompositionController (1 ms; torque -> the plant's applied
        generalized force), or the PID (the plant's PD + JointPidIntegral, AddJointPid), or
        Drake's InverseDynamicsController on a control plant holding the nominal model
        (torque, clipped to the effort limits, -> the applied generalized force).
    safety (``scenario.safety``, on by default): [q; qdot] -> SafetySupervisor -> inner loop,
        the planner's acceleration through SupervisedAcceleration (zero while stopped); the
        supervisor watches the user's force at the grip and the raw reading; sensor
        [-> SensorFaultInjector (``scenario.faults``, none by default)] -> TaskWrench and
        the supervisor.

The three systems written here are glue, not algorithms: ``TaskWrench`` turns the sensor's
reading (in the sensor frame, at its origin; what the sensor and the handle exert on link_7)
into the user's wrench at the grip centre in frame 0, the wrench JointAdmittance takes, by
removing the weight of the sensor and handle (0.13 kg; a real sensor's payload
compensation) and shifting and rotating it; ``UserScript`` is the user's plan in the wall
test (where the user's intent force aims); ``SupervisedAcceleration`` the planner's
feedforward acceleration as the supervised command's (zero while a stop holds the pose).
"""

import copy
import dataclasses as dc
import typing

import numpy as np
from pydrake.geometry import Box, Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    Saturation,
    TrajectorySource,
)

from rehab_drake.common.simulation import AddSignalLog, SignalLog
from rehab_drake.diagrams.ets_marse_vdc.scenario import EtsMarseVdcScenario
from rehab_drake.diagrams.stations import AddEtsMarseStation
from rehab_drake.limbs.arm_band import AddUserIntentForce
from rehab_drake.limbs.arm_mass import ArmMassParams, SetArmMass
from rehab_drake.models import AddRobot
from rehab_drake.models.cubic_planner import SolveJointPosition
from rehab_drake.models.ets_marse.exercises import REST_POSTURE, MakeSquareJointTrajectory
from rehab_drake.systems.fault_injection import AddSensorFaults
from rehab_drake.systems.joint_admittance import JointAdmittance
from rehab_drake.systems.joint_control import AddJointPid
from rehab_drake.systems.safety_supervisor import (
    AddSafetyButtons,
    AddSafetyStatusDisplay,
    SafetySupervisor,
)
from rehab_drake.systems.vdc import VirtualDecompositionController
from rehab_drake.systems.virtual_wall import PHASE_FREE, VirtualWalls

N = 7
#: With the supervisor on, the largest deceleration (rad/s^2) with which the admittance's
#: command approaches a joint limit (JointAdmittanceParams.limit_deceleration): it brakes
#: from v over v^2 / (2 a), 36 mrad from 0.6 rad/s (joint 3 in Fig. 14), 77 mrad from the
#: packaged runs' fastest command, 0.88 rad/s. Chosen by measurement on Fig. 14's run: with 5
#: the fastest command after joint 3 reaches its limit is 0.59 rad/s (the bare loop's,
#: safety off: 0.64 rad/s); with 20, 1.31 rad/s (wrist joint 5 swung); with no braking,
#: 2 rad/s and a command_rate stop at 10.17 s.
ADMITTANCE_LIMIT_DECELERATION = 5.0


class TaskWrench(LeafSystem):
    """The user's wrench at the grip centre in frame 0 from the sensor's reading.

    .. pydrake_system::

        name: TaskWrench
        input_ports:
        - sensor_wrench
        - body_poses
        output_ports:
        - wrench

    ``sensor_wrench`` is ForceTorqueSensor's reading [m; f] (what the load, the sensor body
    and the handle, exerts on link_7, in the weld's child frame at its origin); ``wrench``
    is [m; f] about the grip centre (``handle_point``), in frame 0 (``link_0``), with the
    load's weight (its mass at its centre, at the present pose) taken out: what the user
    (or the band) applies, as JointAdmittance's ``handle_wrench`` takes it. The load's
    inertial forces (0.13 kg times the handle's acceleration, < 0.1 N here) are not removed.
    A reading of exactly zero (ForceTorqueSensor's ZeroOrderHold before its first sample, at
    t = 0) gives zero: otherwise the first step would read minus the load's weight (-1.28 N).
    """

    def __init__(self, plant, robot, weld_name: str = "ft_sensor_weld"):
        super().__init__()
        ctx = plant.CreateDefaultContext()
        joint = plant.GetJointByName(weld_name, robot)
        self._sensor_body = joint.child_body().index()
        self._X_SJ = joint.frame_on_child().CalcPoseInBodyFrame(ctx)
        handle = plant.GetFrameByName("handle_point", robot)
        self._handle_body = handle.body().index()
        self._p_HQ = handle.GetFixedPoseInBodyFrame().translation().copy()
        self._base_body = plant.GetBodyByName("link_0", robot).index()
        # the load: the bodies welded beyond the sensor weld (sensor + handle), in S
        m, h = 0.0, np.zeros(3)
        X_WS = plant.get_body(self._sensor_body).EvalPoseInWorld(ctx)
        for name in ("ft_sensor", "handle"):
            body = plant.GetBodyByName(name, robot)
            X_SB = X_WS.inverse() @ body.EvalPoseInWorld(ctx)
            m += body.default_mass()
            h += body.default_mass() * (X_SB @ np.asarray(body.default_com()))
        self._weight = m * np.asarray(plant.gravity_field().gravity_vector(), float)
        self._p_SC = h / m
        self.load_mass = m
        self._sensor = self.DeclareVectorInputPort("sensor_wrench", 6)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        self.DeclareVectorOutputPort("wrench", 6, self._calc)

    def _calc(self, context, output):
        w = self._sensor.Eval(context)
        if not np.any(w):
            # the sensor's hold before its first sample (t = 0) reads exactly zero, which a
            # loaded sensor never does: no reading yet, no force (not minus the weight)
            output.SetFromVector(np.zeros(6))
            return
        poses = self._poses.Eval(context)
        X_WS = poses[int(self._sensor_body)]
        X_WJ = X_WS @ self._X_SJ
        R_WJ = X_WJ.rotation().matrix()
        f = R_WJ @ w[3:]
        p_WQ = poses[int(self._handle_body)] @ self._p_HQ
        m = R_WJ @ w[:3] + np.cross(X_WJ.translation() - p_WQ, f)
        p_WC = X_WS @ self._p_SC
        f = f - self._weight
        m = m - np.cross(p_WC - p_WQ, self._weight)
        R_0W = poses[int(self._base_body)].rotation().matrix().T
        output.SetFromVector(np.concatenate([R_0W @ m, R_0W @ f]))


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


def _Quintic(s: float) -> float:
    """10 s^3 - 15 s^4 + 6 s^5 on [0, 1] (clipped): the supervisor's ramp shape."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


class SupervisedAcceleration(LeafSystem):
    """The planner's joint acceleration as the supervised command's: passed through while
    the SafetySupervisor runs, zero while it holds a stop.

    .. pydrake_system::

        name: SupervisedAcceleration
        input_ports:
        - acceleration
        - safety_status
        output_ports:
        - acceleration

    ``safety_status`` is the supervisor's ``status`` (SafetySupervisor.STATUS_FIELDS first:
    mode, reason, event time, ..., the ramps' clock). Running (mode 0), ``acceleration`` is
    the input itself, the same numbers, so the supervisor costs the inner loop nothing; stopped
    (mode 1) it is zero, the acceleration of the held pose (the supervisor holds the position
    with zero velocity: feeding the planned acceleration forward would push the robot off the
    hold); resuming after a reset (mode 2) it is w(t) times the input, w the supervisor's
    quintic blend weight from the hold to the live command over ``rest_time`` (the blend's own
    terms, of order |command - hold| / rest_time^2, are left out: they vanish at both ends).
    Direct feedthrough of both inputs (the status is state), no state of its own.

    Args:
        size: the number of joints.
        status_size: the supervisor's ``status_size``.
        rest_time: the supervisor's ``params.rest_time``, s.
    """

    def __init__(self, size: int, status_size: int, rest_time: float):
        super().__init__()
        self._n = int(size)
        self._rest_time = float(rest_time)
        fields = SafetySupervisor.STATUS_FIELDS
        self._mode, self._event, self._clock = (fields.index(k) for k in ("mode", "event_time", "clock"))
        self._acceleration = self.DeclareVectorInputPort("acceleration", self._n)
        self._status = self.DeclareVectorInputPort("safety_status", int(status_size))
        self._zeros = np.zeros(self._n)
        self.DeclareVectorOutputPort("acceleration", self._n, self._calc)

    def _calc(self, context, output):
        status = self._status.Eval(context)
        mode = status[self._mode]
        if mode == 0.0:
            output.SetFromVector(self._acceleration.Eval(context))
        elif mode == 1.0:
            output.SetFromVector(self._zeros)
        else:
            w = _Quintic((status[self._clock] - status[self._event]) / self._rest_time)
            output.SetFromVector(w * self._acceleration.Eval(context))


@dc.dataclass
class EtsMarseVdcDiagram:
    """What MakeEtsMarseVdcDiagram built: the diagram, its parts, the initial joint angles
    ``q0``, the planned trajectory ``plan`` (None in the wall test) and the logged signals
    (``log``, a SignalLog: ``log.Read(root_context)``)."""

    diagram: object
    station: object
    controller: object
    admittance: object
    walls: object
    plan: object
    q0: np.ndarray
    log: SignalLog
    nominal_arm: ArmMassParams
    subject_arm: ArmMassParams
    supervisor: typing.Optional[SafetySupervisor] = None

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


def _AddInnerLoop(b, station, scenario, kind, desired, acceleration, nominal):
    """The inner position loop ``kind`` from ``desired`` [q_d; qdot_d] and ``acceleration``
    (or None); returns (system, torque port to log)."""
    plant, robot = station.plant, station.robot
    if kind == "vdc":
        vdc = b.AddNamedSystem(
            "vdc", VirtualDecompositionController(plant, robot, scenario.vdc.Params(), plant_context=nominal)
        )
        b.Connect(station.ports["state"], vdc.GetInputPort("state"))
        b.Connect(desired, vdc.GetInputPort("desired_state"))
        if acceleration is not None:
            b.Connect(acceleration, vdc.GetInputPort("desired_acceleration"))
        b.Connect(vdc.GetOutputPort("torque"), plant.get_applied_generalized_force_input_port())
        return vdc, vdc.GetOutputPort("torque")
    if kind == "pid":
        split = b.AddNamedSystem("pid_desired_split", Demultiplexer([N, N]))
        b.Connect(desired, split.get_input_port())
        integral = AddJointPid(
            b, plant, robot, split.get_output_port(0), split.get_output_port(1), scenario.pid, name="pid"
        )
        return integral, plant.get_net_actuation_output_port(robot)
    # computed torque: a control plant of the robot alone, its context holding the nominal arm
    control = MultibodyPlant(scenario.plant_config.time_step)
    control_robot = AddRobot(control, "ets_marse")
    control.Finalize()
    ctx = NominalPlantContext(control, control_robot, scenario.arm)
    kp = np.full(N, scenario.computed_torque_kp)
    kd = np.full(N, scenario.computed_torque_kd)
    ct = b.AddNamedSystem(
        "computed_torque", InverseDynamicsController(control, kp, np.zeros(N), kd, True, plant_context=ctx)
    )
    ct._control_plant = control  # the controller keeps a reference only: keep the plant alive
    b.Connect(station.ports["state"], ct.get_input_port_estimated_state())
    b.Connect(desired, ct.get_input_port_desired_state())
    if acceleration is None:
        acceleration = b.AddNamedSystem(
            "zero_acceleration", ConstantVectorSource(np.zeros(N))
        ).get_output_port()
    b.Connect(acceleration, ct.get_input_port_desired_acceleration())
    limit = np.array(
        [plant.get_joint_actuator(a).effort_limit() for a in plant.GetJointActuatorIndices(robot)]
    )
    clip = b.AddNamedSystem("effort_limit", Saturation(-limit, limit))
    b.Connect(ct.get_output_port_control(), clip.get_input_port())
    b.Connect(clip.get_output_port(), plant.get_applied_generalized_force_input_port())
    return ct, clip.get_output_port()


def EtsCommandLimits(scenario: EtsMarseVdcScenario, kinematics):
    """(lower, upper): the joints' limits less the scenario's ``workspace_margin``, rad:
    where the supervisor lets the joint command go."""
    lower = np.asarray(kinematics.lower, float) + scenario.workspace_margin
    upper = np.asarray(kinematics.upper, float) - scenario.workspace_margin
    return lower, upper


def MakeEtsMarseVdcDiagram(
    scenario: EtsMarseVdcScenario,
    controller: str = None,
    help: str = "high",
    arm_scale: float = None,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
) -> EtsMarseVdcDiagram:
    """Builds one run of ``scenario`` (copied, never changed): its experiment with the inner
    loop ``controller`` (default ``scenario.controller``), the admittance ``help`` ("high" or
    "low"; band experiment) and the subject's arm at ``arm_scale`` (default
    ``scenario.arm.scale``). The comparison's runs are passive runs of each controller and
    subject. The plant's own PD is armed only for the PID (its desired-state input is
    connected there alone).

    With ``scenario.safety.enabled`` (the default) the SafetySupervisor sits on the joint
    command that enters the inner loop (``_AddSupervisor``); ``emergency_button_time`` (s)
    presses its emergency button then (and holds it), None never. ``scenario.faults`` puts a
    SensorFaultInjector between the sensor and its consumers (none: nothing is added). With
    ``meshcat`` the supervisor's state is a light beside the handle (SafetyStatusDisplay)."""
    scenario = copy.deepcopy(scenario)
    kind = scenario.controller if controller is None else controller
    experiment = "passive" if scenario.experiment == "comparison" else scenario.experiment
    subject = dc.replace(scenario.arm, scale=scenario.arm.scale if arm_scale is None else arm_scale)
    b = DiagramBuilder()
    sensing = experiment in ("band", "walls")
    station = AddEtsMarseStation(
        b,
        scenario.plant_config,
        band=scenario.band.Params() if experiment == "band" else None,
        arm_visuals=meshcat is not None and subject.body_mass > 0,
        sensor_params=scenario.sensor if sensing else None,
    )
    plant, robot, kin = station.plant, station.robot, station.kinematics
    nominal = NominalPlantContext(plant, robot, scenario.arm)
    ports = {"state": station.ports["state"]}
    admittance = walls = plan = None
    if experiment == "walls":
        q0 = SolveJointPosition(kin, scenario.walls.line_start, REST_POSTURE, label="walls.line_start")
    else:
        sq = scenario.square
        plan = MakeSquareJointTrajectory(kin, sq.segment_time, sq.approach_time, sq.hold_time)
        q0 = np.asarray(REST_POSTURE, float)
        source = b.AddNamedSystem("planner", TrajectorySource(plan, output_derivative_order=1))
        accel = b.AddNamedSystem("planner_acceleration", TrajectorySource(plan.MakeDerivative(2)))
        ports["plan"] = source.get_output_port()
    acceleration = None
    safety = scenario.safety.enabled
    if emergency_button_time is not None and not safety:
        raise ValueError("emergency_button_time needs the supervisor (safety.enabled)")
    sensed = None
    if sensing:
        # the sensor's reading as its consumers get it: with the scenario's faults, if any
        sensed = AddSensorFaults(
            b, station.ports["wrench"], scenario.faults, scenario.sensor.time_step, scenario.random_seed
        )
        task = b.AddNamedSystem("task_wrench", TaskWrench(plant, robot))
        b.Connect(sensed, task.GetInputPort("sensor_wrench"))
        b.Connect(station.ports["body_poses"], task.GetInputPort("body_poses"))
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
        b.Connect(station.ports["state"], admittance.GetInputPort("state"))
        b.Connect(task.get_output_port(), admittance.GetInputPort("handle_wrench"))
        ports.update(
            wrench=task.get_output_port(),
            sensor_wrench=station.ports["wrench"],
            delta_q=admittance.GetOutputPort("delta_q"),
            admittance_torque=admittance.GetOutputPort("joint_torque"),
        )
        if scenario.faults:
            # the user's true wrench (before the faults), for the fault matrix's measures
            true = b.AddNamedSystem("true_task_wrench", TaskWrench(plant, robot))
            b.Connect(station.ports["wrench"], true.GetInputPort("sensor_wrench"))
            b.Connect(station.ports["body_poses"], true.GetInputPort("body_poses"))
            ports.update(sensed_wrench=sensed, true_wrench=true.get_output_port())
    if experiment == "passive":
        desired, acceleration = source.get_output_port(), accel.get_output_port()
    elif experiment == "band":
        b.Connect(source.get_output_port(), admittance.GetInputPort("desired_state"))
        desired, acceleration = admittance.GetOutputPort("desired_state"), accel.get_output_port()
    else:
        hold = b.AddNamedSystem("line_start", ConstantVectorSource(np.concatenate([q0, np.zeros(N)])))
        b.Connect(hold.get_output_port(), admittance.GetInputPort("desired_state"))
        walls = b.AddNamedSystem("walls", VirtualWalls(kin, scenario.walls.WallsParams(scenario.time_step)))
        b.Connect(station.ports["state"], walls.GetInputPort("state"))
        b.Connect(admittance.GetOutputPort("desired_state"), walls.GetInputPort("proposed_desired_state"))
        b.Connect(walls.GetOutputPort("desired_state"), admittance.GetInputPort("accepted_desired_state"))
        b.Connect(walls.GetOutputPort("refused"), admittance.GetInputPort("command_refused"))
        desired = walls.GetOutputPort("desired_state")
        user_params = scenario.walls.user.Params(scenario.walls.push_start)
        user = AddUserIntentForce(b, plant, robot, user_params, target_from_input=True)
        script = b.AddNamedSystem("user_script", UserScript(plant, robot, scenario.walls, scenario.time_step))
        b.Connect(walls.GetOutputPort("phase"), script.GetInputPort("phase"))
        b.Connect(station.ports["body_poses"], script.GetInputPort("body_poses"))
        b.Connect(script.get_output_port(), user.GetInputPort("target_position"))
        ports.update(
            phase=walls.GetOutputPort("phase"),
            refused=walls.GetOutputPort("refused"),
            user_force=user.GetOutputPort("force"),
        )
    supervisor = None
    if safety:
        force = task.get_output_port() if sensing else None
        supervisor = _AddSupervisor(b, scenario, kin, desired, force, sensed, q0, emergency_button_time)
        ports.update(proposed_command=desired, safety=supervisor.GetOutputPort("status"))
        desired = supervisor.GetOutputPort("safe_command")
        if acceleration is not None:
            gate = b.AddNamedSystem(
                "supervised_acceleration",
                SupervisedAcceleration(N, supervisor.status_size, scenario.safety.rest_time),
            )
            b.Connect(acceleration, gate.GetInputPort("acceleration"))
            b.Connect(supervisor.GetOutputPort("status"), gate.GetInputPort("safety_status"))
            acceleration = gate.GetOutputPort("acceleration")
    inner, torque = _AddInnerLoop(b, station, scenario, kind, desired, acceleration, nominal)
    ports.update(command=desired, torque=torque)
    log = AddSignalLog(b, ports, scenario.log_period)
    if meshcat is not None:
        from rehab_drake.common.visualization import ApplyVisualization

        ApplyVisualization(b, meshcat, scenario.visualization, plant, station.scene_graph, station.drawings)
        if supervisor is not None:
            AddSafetyStatusDisplay(
                b,
                meshcat,
                supervisor,
                _LightPosition(plant, robot, q0),
                scenario.visualization.publish_period,
                radius=0.02,
            )
        if walls is not None:
            DrawWallTest(meshcat, plant, robot, scenario.walls)
        station.FrameCamera(meshcat)
    return EtsMarseVdcDiagram(
        b.Build(), station, inner, admittance, walls, plan, q0, log, scenario.arm, subject, supervisor
    )


def _AddSupervisor(b, scenario, kin, desired, force, sensed, q0, emergency_button_time):
    """The SafetySupervisor on the joint command [q; qdot] ``desired`` that enters the inner
    loop, with the joints' limits less ``workspace_margin`` as its workspace; with the sensor,
    watching the user's force at the grip (TaskWrench's force part, ``force``) and the (possibly
    faulty) raw reading ``sensed``; without (passive, comparison) the command and the button
    only (a zero force, no sensor checks)."""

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
    split = b.AddNamedSystem("command_split", Demultiplexer([N, N]))
    b.Connect(desired, split.get_input_port())
    b.Connect(split.get_output_port(0), supervisor.GetInputPort("command"))
    b.Connect(split.get_output_port(1), supervisor.GetInputPort("command_velocity"))
    b.Connect(force, supervisor.GetInputPort("force"))
    b.Connect(sensed, supervisor.GetInputPort("sample"))
    AddSafetyButtons(b, supervisor, emergency_button_time)
    return supervisor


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
    "WALL_TEST_PATH",
    "DrawWallTest",
    "EtsCommandLimits",
    "EtsMarseVdcDiagram",
    "MakeEtsMarseVdcDiagram",
    "NominalPlantContext",
    "SupervisedAcceleration",
    "TaskWrench",
    "UserScript",
]
