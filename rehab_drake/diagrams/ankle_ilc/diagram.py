"""The diagram of paper 001's framework (Fig. 6) on the 3-PRS with the patient's foot: the
robot's station and the paper's controller joined by port name alone
(``rehab_drake.diagrams.seam``).

    station:    plant (robot + foot) -> ForceTorqueSensor [-> SensorFaultInjector]
                    -> ft_sensor.wrench
                ankle_3prs.position, .velocity [-> SafetySupervisor -> safety.stopped]
                    -> joint control at 100 Hz -> plant
    controller: ft_sensor.wrench -> DesiredForceProfile (e = F_d - F, eq. 13) -> force per
                    degree of freedom (MatrixGain) -> IlcOffsetMemory (eqs. 14, 17-19)
                    -> Ankle3PrsWorkspaceCommand (inverse kinematics, clamped to the
                    workspace) -> SoftEmergencyStop (joint space; its button pressed by
                    paper 001's button or safety.stopped) -> ankle_3prs.position, .velocity
                PhaseStoppingDmp (eqs. 9-12, 15) -> q_DMP and the phase; the ILC's excess
                    over the threshold slows the phase (eq. 15), the emergency stop's nu
                    holds it.

The supervisor (``scenario.safety``, on by default) watches the sensor's (possibly faulty)
wrench and the soft stop's joint command; its ``stopped`` presses the soft stop's button
too. The injector (``scenario.faults``, none by default) is added only when faults are
listed.
"""

import copy
import dataclasses as dc
import typing

import numpy as np
from pydrake.symbolic import Variable
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    Demultiplexer,
    MatrixGain,
    Multiplexer,
    PassThrough,
    SymbolicVectorSystem,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.common.simulation import AddLoggers
from rehab_drake.diagrams.ankle_ilc.scenario import AnkleIlcScenario
from rehab_drake.diagrams.seam import AddCommandInputs, ConnectByPortName, ExportCommanded, PortNames
from rehab_drake.diagrams.stations import AddAnkle3PrsStation, AddStationScene
from rehab_drake.learning import fit_dmp
from rehab_drake.models.ankle_3prs.exercises import RepetitionPoses
from rehab_drake.models.ankle_3prs.kinematics import SENSOR_WELD, Ankle3PrsKinematics
from rehab_drake.systems import (
    AddAnkle3PrsJointControl,
    AddForceTorqueSensor,
    AddSensorFaults,
    AddWrenchSupervisor,
    Ankle3PrsWorkspaceCommand,
    DesiredForceProfile,
    IlcOffsetMemory,
    PhaseStoppingDmp,
    SafetySupervisor,
    SensorFaultInjector,
    SoftEmergencyStop,
)

#: The force per degree of freedom [f_z, m_beta, m_gamma] that the robot exerts on the
#: patient, from the sensor's wrench on the robot in SpatialForce order [tau_x, tau_y, tau_z,
#: f_x, f_y, f_z] (the boot's frame): minus f_z, minus tau_y (about the foot's long axis, the
#: pitch beta's) and minus tau_x (about the medio-lateral axis, the roll gamma's). The boot
#: turns with the platform, so these are the moments about the platform's own axes; for
#: the exercise's angles (up to 0.3 rad) the difference from the Euler rates' dual is a
#: second-order effect, a choice stated here.
DOF_FROM_WRENCH = -np.array([[0, 0, 0, 0, 0, 1], [0, 1, 0, 0, 0, 0], [1, 0, 0, 0, 0, 0]], dtype=float)


@dc.dataclass
class AnkleIlcDiagram:
    """What MakeAnkleIlcDiagram built: the diagram of the station and the controller joined
    by port name, their parts and every logger (by name)."""

    diagram: object
    station: object
    dmp: PhaseStoppingDmp
    ilc: IlcOffsetMemory
    command: Ankle3PrsWorkspaceCommand
    estop: SoftEmergencyStop
    loggers: dict
    supervisor: typing.Optional[SafetySupervisor] = None
    injector: typing.Optional[SensorFaultInjector] = None
    station_diagram: object = None
    controller_diagram: object = None


#: The station's output of the supervisor's ``stopped`` (1 while a protective stop is
#: latched): the controller's soft stop reads it as a press of paper 001's button.
SAFETY_STOPPED = "safety.stopped"


def ExercisePoses(scenario: AnkleIlcScenario, kinematics=None) -> np.ndarray:
    """The therapist's demonstrated repetition, poses (T, 3) every dmp.time_step s."""
    dt = scenario.dmp.time_step
    t = np.arange(0.0, scenario.repetition_time + dt / 2, dt)
    return RepetitionPoses(t, scenario.repetition_time, scenario.amplitude, kinematics)


def FitAnkleExerciseDmp(scenario: AnkleIlcScenario):
    """The DMP of the demonstrated repetition in task coordinates [z, beta, gamma] (eq. 12)."""
    p = scenario.dmp
    return fit_dmp(
        ExercisePoses(scenario), p.time_step, n_basis=scenario.n_basis, alpha_z=p.alpha_z, alpha_x=p.alpha_x
    )


def _ButtonSource(presses, end: float):
    """The button as a piecewise-constant trajectory: 1 during each press, 0 otherwise."""
    times, values = [0.0], [0.0]
    for press in presses:
        times += [press.start, press.end]
        values += [1.0, 0.0]
    times.append(max(end, times[-1]) + 1.0)
    values.append(0.0)
    if presses and presses[0].start == 0.0:
        times, values = times[1:], values[1:]
    return TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, np.array([values])))


def MakeAnkleIlcStation(
    scenario: AnkleIlcScenario,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    fault_logs: bool = False,
):
    """The 3-PRS station of paper 001's experiment (``rehab_drake.diagrams.seam``): the robot
    and the scenario's foot (``AddAnkle3PrsStation``), the boot's force/torque sensor with
    the scenario's faults, the SafetySupervisor (``scenario.safety``) between the command
    and the joint control at 100 Hz, its scripted (latching) emergency button, and with
    ``meshcat`` the scene and the supervisor's light.

    Inputs ``ankle_3prs.position`` and ``.velocity`` (the joint command q1, q6, q8);
    outputs ``ft_sensor.wrench`` (faults and all), ``ankle_3prs.position_commanded``,
    ``ankle_3prs.state_estimated`` and, with the supervisor, ``safety.status`` and
    ``safety.stopped``. Logs ``plant_state``, with the supervisor ``safety`` and
    ``safe_command``, with faults ``sensed_wrench``, with ``fault_logs`` ``wrench`` and
    ``contact_wrench`` (see ``MakeAnkleIlcDiagram``). Returns (diagram, parts, supervisor or
    None, injector or None, loggers, names)."""
    b = DiagramBuilder()
    names = PortNames("ankle_3prs")
    station = AddAnkle3PrsStation(b, scenario.plant_config, scenario.foot, sensor_params=scenario.sensor)
    position, velocity = AddCommandInputs(b, names, len(station.plant.GetJointActuatorIndices(station.robot)))
    # the sensor's reading as its consumers get it: with the scenario's faults, if any
    wrench = AddSensorFaults(
        b, station.ports["wrench"], scenario.faults, scenario.sensor.time_step, scenario.random_seed
    )
    injector = b.GetSubsystemByName("sensor_faults") if scenario.faults else None
    supervisor = None
    if scenario.safety.enabled:
        rest = np.zeros(3)  # the soft stop's rest pose heave 0.3 m, roll = pitch = 0, in joint space
        supervisor = _AddSupervisor(
            b, scenario, station, wrench, position, velocity, rest, emergency_button_time
        )
        split = b.AddNamedSystem("safe_command_split", Demultiplexer([3, 3]))
        b.Connect(supervisor.GetOutputPort("safe_command"), split.get_input_port())
        position, velocity = split.get_output_port(0), split.get_output_port(1)
        b.ExportOutput(supervisor.GetOutputPort("status"), names.status)
        b.ExportOutput(supervisor.GetOutputPort("stopped"), SAFETY_STOPPED)
    AddAnkle3PrsJointControl(b, station, position, velocity, scenario.joint_control)
    b.ExportOutput(wrench, names.wrench)
    ExportCommanded(b, names, position, velocity)
    b.ExportOutput(station.plant.get_state_output_port(station.robot), names.state_estimated)
    ports = {"plant_state": station.ports["state"]}
    if supervisor is not None:
        ports["safety"] = supervisor.GetOutputPort("status")
        ports["safe_command"] = supervisor.GetOutputPort("safe_command")
    if fault_logs:
        ports["wrench"] = station.ports["wrench"]
        contact = AddForceTorqueSensor(
            b,
            station.plant,
            station.plant.GetJointByName(SENSOR_WELD, station.robot),
            dc.replace(scenario.sensor, cutoff_hz=None),
            "contact_sensor",
        )
        ports["contact_wrench"] = contact.GetOutputPort("wrench")
    if scenario.faults:
        ports["sensed_wrench"] = wrench
    loggers = AddLoggers(b, ports, scenario.dmp.time_step)
    if meshcat is not None:
        AddStationScene(b, meshcat, station, scenario.visualization, supervisor, _LightPosition(station))
    diagram = b.Build()
    diagram.set_name("station")
    return diagram, station, supervisor, injector, loggers, names


def MakeAnkleIlcController(
    scenario: AnkleIlcScenario, dmp_model, profile, names: PortNames, supervised: bool
):
    """Paper 001's framework (Fig. 6) as the controller: the force per degree of freedom
    of the sensed wrench, its error against the desired profile (eq. 13) -> IlcOffsetMemory
    (eqs. 14, 17-19) -> Ankle3PrsWorkspaceCommand -> SoftEmergencyStop (paper 001's button,
    ``scenario.button_presses``, and, when ``supervised``, the station's ``safety.stopped``)
    -> the joint command; PhaseStoppingDmp (eqs. 9-12, 15) -> q_DMP and the phase.

    Input ``<sensor>.wrench`` (and ``safety.stopped`` when ``supervised``); outputs
    ``<robot>.position`` and ``<robot>.velocity``. Logs the memory's and the DMP's signals
    (see ``MakeAnkleIlcDiagram``). Returns (diagram, dmp, ilc, command, estop, loggers)."""
    kin = Ankle3PrsKinematics()
    b = DiagramBuilder()
    dmp = b.AddNamedSystem("dmp", PhaseStoppingDmp(dmp_model, scenario.dmp))
    force = b.AddNamedSystem("force_per_dof", MatrixGain(DOF_FROM_WRENCH))
    ilc = b.AddNamedSystem("ilc", IlcOffsetMemory(scenario.ilc, initial_position=kin.home_pose))
    command = b.AddNamedSystem("workspace_command", Ankle3PrsWorkspaceCommand(kin))
    rest = np.zeros(3)  # the rest pose heave 0.3 m, roll = pitch = 0, in joint space
    estop = b.AddNamedSystem("emergency_stop", SoftEmergencyStop(rest, scenario.estop, np.zeros(3)))
    button = b.AddNamedSystem("button", _ButtonSource(scenario.button_presses, scenario.duration))
    wrench = b.AddNamedSystem("wrench", PassThrough(6))
    b.ExportInput(wrench.get_input_port(), names.wrench)
    wrench = wrench.get_output_port()
    b.Connect(wrench, force.get_input_port())
    if profile is None:  # F_d = 0: e_q = -F, a C++ gain on the wrench, no Python system
        to_dof = b.AddNamedSystem("force_error_per_dof", MatrixGain(-DOF_FROM_WRENCH))
        b.Connect(wrench, to_dof.get_input_port())
    else:
        desired = b.AddNamedSystem("desired_force_profile", DesiredForceProfile(profile))
        to_dof = b.AddNamedSystem("force_error_per_dof", MatrixGain(DOF_FROM_WRENCH))
        b.Connect(dmp.GetOutputPort("phase"), desired.GetInputPort("phase"))
        b.Connect(wrench, desired.GetInputPort("wrench"))
        b.Connect(desired.GetOutputPort("force_error"), to_dof.get_input_port())
    b.Connect(dmp.GetOutputPort("phase"), ilc.GetInputPort("phase"))
    b.Connect(dmp.GetOutputPort("position"), ilc.GetInputPort("reference_position"))
    b.Connect(to_dof.get_output_port(), ilc.GetInputPort("force_error"))
    b.Connect(ilc.GetOutputPort("error_norm"), dmp.GetInputPort("error_norm"))
    b.Connect(ilc.GetOutputPort("commanded_position"), command.GetInputPort("pose"))
    b.Connect(command.GetOutputPort("position"), estop.GetInputPort("exercise_position"))
    if supervised:
        # the protective stop presses paper 001's button too: button + stopped (+ 0 while
        # running, the same numbers)
        pressed = b.AddNamedSystem("button_or_protective_stop", Adder(2, 1))
        b.Connect(button.get_output_port(), pressed.get_input_port(0))
        b.ExportInput(pressed.get_input_port(1), SAFETY_STOPPED)
        b.Connect(pressed.get_output_port(), estop.GetInputPort("button"))
    else:
        b.Connect(button.get_output_port(), estop.GetInputPort("button"))
    # the exercise waits settle_time at home (the sensor is tared meanwhile), then the
    # emergency stop's nu holds it while the button is pressed
    start = b.AddNamedSystem(
        "exercise_start",
        TrajectorySource(
            PiecewisePolynomial.ZeroOrderHold(
                [0.0, scenario.settle_time, scenario.settle_time + 1.0], np.array([[0.0, 1.0, 1.0]])
            )
        ),
    )
    # nu = nu_estop * start: the emergency stop's nu once the exercise has started, 0 before
    u = [Variable("nu_estop"), Variable("start")]
    gate = b.AddNamedSystem("exercise_nu", SymbolicVectorSystem(input=u, output=[u[0] * u[1]]))
    both = b.AddNamedSystem("exercise_nu_inputs", Multiplexer([1, 1]))
    b.Connect(estop.GetOutputPort("relative_velocity"), both.get_input_port(0))
    b.Connect(start.get_output_port(), both.get_input_port(1))
    b.Connect(both.get_output_port(), gate.get_input_port())
    b.Connect(gate.get_output_port(), dmp.GetInputPort("relative_velocity"))
    b.Connect(gate.get_output_port(), ilc.GetInputPort("relative_velocity"))
    b.ExportOutput(estop.GetOutputPort("position"), names.position)
    b.ExportOutput(estop.GetOutputPort("velocity"), names.velocity)
    ports = {
        "phase": dmp.GetOutputPort("phase"),
        "q_dmp": dmp.GetOutputPort("position"),
        "q_c": ilc.GetOutputPort("commanded_position"),
        "offset": ilc.GetOutputPort("offset"),
        "error_norm": ilc.GetOutputPort("error_norm"),
        "repetition": ilc.GetOutputPort("repetition"),
        "force": force.get_output_port(),
        "force_error": to_dof.get_output_port(),
        "pose_command": command.GetOutputPort("commanded_pose"),
        "joint_command": estop.GetOutputPort("position"),
        "estop_mode": estop.GetOutputPort("mode"),
        "button": button.get_output_port(),
        "nu": gate.get_output_port(),
    }
    loggers = AddLoggers(b, ports, scenario.dmp.time_step)
    diagram = b.Build()
    diagram.set_name("controller")
    return diagram, dmp, ilc, command, estop, loggers


def MakeAnkleIlcDiagram(
    scenario: AnkleIlcScenario,
    dmp_model=None,
    profile=None,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    fault_logs: bool = False,
) -> AnkleIlcDiagram:
    """Builds the diagram of paper 001's Fig. 6 for ``scenario`` (copied, never changed): the
    station (``MakeAnkleIlcStation``) and the controller (``MakeAnkleIlcController``) joined
    by port name alone (``ConnectByPortName``).

    Args:
        scenario: the experiment.
        dmp_model: the exercise's DMP; default ``FitAnkleExerciseDmp(scenario)``.
        profile: the desired wrench profile F_d(chi), M_d(chi) (``fit_force_profile``),
            through ``DesiredForceProfile``; None (the default) is F_d = M_d = 0, the
            desired force of paper 001's Figs. 8-10, as a gain on the wrench (the same
            error as ``DesiredForceProfile`` of a zero profile, without its Python system).
        meshcat: a Meshcat to draw the robot, the foot and the seated patient in (and the
            supervisor's state, a light above the boot: green, or red on a stop).
        emergency_button_time: when the supervisor's emergency button (a latching one,
            not paper 001's soft-stop button of ``scenario.button_presses``) is pressed
            and held, s; None: never. Needs ``scenario.safety.enabled``.
        fault_logs: log what the fault matrix measures as well: ``wrench`` (the sensor's
            reading before any injected fault), ``contact_wrench`` (the same sensor's tared
            reading without its low-pass, from a second, fault-free sensor model at the
            same weld: the force the foot gets at each sample).

    Logged every 10 ms (``loggers``): the memory's and the DMP's signals, ``joint_command``
    (the soft stop's output), with the supervisor ``safety`` (its ``status``) and
    ``safe_command`` (its [q; q_dot], what the joint control gets: the same numbers as the
    soft stop's while no stop is latched), with faults ``sensed_wrench`` (the reading as
    its consumers got it).

    The supervisor (``scenario.safety.enabled``, the station's) is the last system before
    the joint control, so its guarantee (a finite command within the joints' stroke less
    ``workspace_margin``, moving at most ``rate_limit``) holds for exactly what the plant
    gets, whatever the systems before it send. On a stop it brings the command along a
    quintic over ``rest_time`` to the soft stop's rest pose in joint space (q = 0), and its
    ``stopped`` (the station's ``safety.stopped``) is added to paper 001's button at the
    controller's soft stop (pressed at >= 0.5): the soft
    stop's nu goes to 0, which holds the DMP's phase and suspends the memory's learning (its
    ``relative_velocity``), and the soft stop's own command travels to the same rest pose.
    The choice: the soft stop alone cannot be the protective stop, since it sits before
    the supervisor's check and a fault of its input (a non-finite command) holds its output
    rather than resting; the supervisor's own ramp alone would leave the exercise running
    (the phase and the memory would go on against a robot at rest). The held command's
    position is continuous at the stop; its velocity goes to 0 there and follows the
    quintic (zero velocity and acceleration at both ends).

    The repetition in progress at a stop is abandoned: the phase is held, so it never
    reaches the boundary at which the memory fits its samples (eq. 19), and the offset
    stays the one learned from the last finished repetition. The stop is latched (the
    supervisor's ``reset`` is held at 0 here), so it ends the session (``RunAnkleIlc``).
    """
    scenario = copy.deepcopy(scenario)
    if emergency_button_time is not None and not scenario.safety.enabled:
        raise ValueError("emergency_button_time needs the supervisor (safety.enabled)")
    dmp_model = FitAnkleExerciseDmp(scenario) if dmp_model is None else dmp_model
    station, parts, supervisor, injector, station_loggers, names = MakeAnkleIlcStation(
        scenario, meshcat, emergency_button_time, fault_logs
    )
    controller, dmp, ilc, command, estop, loggers = MakeAnkleIlcController(
        scenario, dmp_model, profile, names, supervised=supervisor is not None
    )
    b = DiagramBuilder()
    b.AddSystem(station)
    b.AddSystem(controller)
    ConnectByPortName(b, station, controller)
    return AnkleIlcDiagram(
        b.Build(),
        parts,
        dmp,
        ilc,
        command,
        estop,
        {**loggers, **station_loggers},
        supervisor,
        injector,
        station,
        controller,
    )


def AnkleCommandLimits(scenario: AnkleIlcScenario, station):
    """(lower, upper): the prismatic joints' limits (actuator order, q1, q6, q8) less the
    scenario's ``workspace_margin``, m: where the supervisor lets the joint command go."""
    plant = station.plant
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices(station.robot)]
    lower = np.array([j.position_lower_limits()[0] for j in joints]) + scenario.workspace_margin
    upper = np.array([j.position_upper_limits()[0] for j in joints]) - scenario.workspace_margin
    return lower, upper


def _AddSupervisor(b, scenario, station, wrench, position, velocity, rest, emergency_button_time):
    """The SafetySupervisor on the soft stop's joint command, watching the sensed wrench
    (its force part's norm against the region's limit, the whole sample's freshness), with
    the soft stop's rest pose ``rest`` (joint space) to come to on a stop; before its first
    update it holds the robot's home (the same pose)."""
    lower, upper = AnkleCommandLimits(scenario, station)
    return AddWrenchSupervisor(
        b,
        scenario.safety,
        lower,
        upper,
        wrench,
        position,
        velocity,
        emergency_button_time,
        rest=rest,
        button_name="protective_stop_button",
    )


def _LightPosition(station):
    """Where the safety light hangs: 0.35 m above the sensor under the boot, to the side."""
    plant = station.plant
    frame = plant.GetJointByName(SENSOR_WELD, station.robot).frame_on_child()
    p = frame.CalcPoseInWorld(plant.CreateDefaultContext()).translation()
    return p + np.array([0.0, -0.2, 0.35])
