"""Paper 000's self-paced gate on the 3-PRS, built only from the package's systems: the
robot's station and the paper's controller joined by port name alone
(``rehab_drake.diagrams.seam``):

    station:    plant (robot + foot) -> ForceTorqueSensor [-> SensorFaultInjector]
                    -> ft_sensor.wrench
                ankle_3prs.position, .velocity [-> SafetySupervisor] -> joint control -> plant
    controller: ft_sensor.wrench -> dorsiflexion moment (MatrixGain) -> GmrZScoreGate
                    -> ReversibleDmp (joint space) -> ankle_3prs.position, .velocity

The supervisor (``scenario.safety``, on by default) watches the sensor's (possibly faulty)
wrench and the RDMP's joint command; the injector (``scenario.faults``, none by default) is
added only when faults are listed.
"""

import copy
import dataclasses as dc
import typing

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, MatrixGain

from rehab_drake.common.simulation import AddLoggers
from rehab_drake.diagrams.ankle_self_paced.scenario import AnkleSelfPacedScenario
from rehab_drake.diagrams.seam import AddCommandInputs, ConnectByPortName, ExportCommanded, PortNames
from rehab_drake.diagrams.stations import AddAnkle3PrsStation, AddStationScene
from rehab_drake.learning import fit_rdmp
from rehab_drake.models.ankle_3prs.exercises import RepetitionPoses
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics
from rehab_drake.systems import (
    AddAnkle3PrsJointControl,
    AddSensorFaults,
    AddWrenchSupervisor,
    GmrZScoreGate,
    ReversibleDmp,
    SafetySupervisor,
)

#: The patient's dorsiflexion moment (N m) from the sensor's wrench on the robot (SpatialForce
#: order, the boot's frame): minus tau_x, the moment about the foot's medio-lateral axis, the
#: roll gamma's (as ``ankle_ilc``'s per-degree-of-freedom force).
MOMENT_FROM_WRENCH = -np.array([[1.0, 0, 0, 0, 0, 0]])

#: The 3-PRS's rest pose [heave z m, pitch beta rad, roll gamma rad]: the one paper 001's soft
#: emergency stop goes to (heave 0.3 m, roll = pitch = 0; the robot's home pose, where this
#: exercise starts and ends).
REST_POSE = (0.3, 0.0, 0.0)


@dc.dataclass
class AnkleSelfPacedDiagram:
    """What ``MakeAnkleSelfPacedDiagram`` built: the diagram of the station and the
    controller joined by port name, their parts and every logger by signal name."""

    diagram: object
    station: object
    dmp: ReversibleDmp
    gate: typing.Optional[GmrZScoreGate]
    loggers: dict
    supervisor: typing.Optional[SafetySupervisor] = None
    station_diagram: object = None
    controller_diagram: object = None


def FitAnkleRdmp(scenario: AnkleSelfPacedScenario):
    """The exercise in joint space (the IK of ``RepetitionPoses``) and its RDMP: (q, model)."""
    dt = scenario.rdmp.time_step
    t = np.arange(0.0, scenario.duration + dt / 2, dt)
    q = Ankle3PrsKinematics().inverse(RepetitionPoses(t, scenario.duration, scenario.amplitude))
    return q, fit_rdmp(q, dt, n_basis=scenario.n_basis, alpha_x=scenario.rdmp.alpha_x)


def MakeAnkleSelfPacedStation(
    scenario: AnkleSelfPacedScenario,
    foot,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    log_safety: bool = False,
):
    """The 3-PRS station of this experiment (``rehab_drake.diagrams.seam``): the robot and
    the foot ``foot`` (``AddAnkle3PrsStation``), the boot's force/torque sensor with the
    scenario's faults, the SafetySupervisor (``scenario.safety``: on a stop the platform
    comes to ``REST_POSE``) between the command and the joint control, the scripted
    emergency button, and with ``meshcat`` the scene and the supervisor's light.

    Inputs ``ankle_3prs.position`` and ``.velocity`` (the joint command q1, q6, q8);
    outputs ``ft_sensor.wrench`` (faults and all), ``ankle_3prs.position_commanded``,
    ``ankle_3prs.state_estimated`` and, with the supervisor, ``safety.status``. With
    ``log_safety`` it logs the sensor's true ``wrench``, the supervisor's ``safety`` and
    ``safe_command`` and, with faults, ``sensed_wrench``. Returns (diagram, parts,
    supervisor or None, loggers, names)."""
    b = DiagramBuilder()
    names = PortNames("ankle_3prs")
    station = AddAnkle3PrsStation(b, scenario.plant_config, foot, sensor_params=scenario.sensor)
    position, velocity = AddCommandInputs(b, names, len(station.plant.GetJointActuatorIndices(station.robot)))
    # the sensor's reading as its consumers get it: with the scenario's faults, if any
    sensed = AddSensorFaults(
        b, station.ports["wrench"], scenario.faults, scenario.sensor.time_step, scenario.random_seed
    )
    supervisor = None
    if scenario.safety.enabled:
        supervisor = _AddSupervisor(b, scenario, station, sensed, position, velocity, emergency_button_time)
        n = position.size()
        split = b.AddNamedSystem("safe_command_split", Demultiplexer([n, n]))
        b.Connect(supervisor.GetOutputPort("safe_command"), split.get_input_port())
        position, velocity = split.get_output_port(0), split.get_output_port(1)
        b.ExportOutput(supervisor.GetOutputPort("status"), names.status)
    elif emergency_button_time is not None:
        raise ValueError("emergency_button_time needs the supervisor (safety.enabled)")
    AddAnkle3PrsJointControl(b, station, position, velocity, scenario.joint_control)
    b.ExportOutput(sensed, names.wrench)
    ExportCommanded(b, names, position, velocity)
    b.ExportOutput(station.plant.get_state_output_port(station.robot), names.state_estimated)
    ports = {}
    if log_safety:
        ports["wrench"] = station.ports["wrench"]
        if supervisor is not None:
            ports["safety"] = supervisor.GetOutputPort("status")
            ports["safe_command"] = supervisor.GetOutputPort("safe_command")
        if scenario.faults:
            ports["sensed_wrench"] = sensed
    loggers = AddLoggers(b, ports, scenario.rdmp.time_step)
    if meshcat is not None:
        AddStationScene(b, meshcat, station, scenario.visualization, supervisor, _LightPosition(station))
    diagram = b.Build()
    diagram.set_name("station")
    return diagram, station, supervisor, loggers, names


def MakeAnkleSelfPacedController(
    scenario: AnkleSelfPacedScenario, rdmp_model, gmr, names: PortNames, log_command: bool = False
):
    """Paper 000's controller on the 3-PRS: the dorsiflexion moment of the sensed wrench
    (``MOMENT_FROM_WRENCH``) -> GmrZScoreGate (with ``gmr``; without it nu = 1) ->
    ReversibleDmp in joint space. Input ``<sensor>.wrench``; outputs ``<robot>.position``
    and ``<robot>.velocity``. Logs ``phase``, ``force`` (the moment), ``nu``, with the gate
    ``z`` and with ``log_command`` the joint command ``q_ref``. Returns (diagram, dmp, gate
    or None, loggers)."""
    b = DiagramBuilder()
    dmp = b.AddNamedSystem("rdmp", ReversibleDmp(rdmp_model, scenario.rdmp))
    moment = b.AddNamedSystem("dorsiflexion_moment", MatrixGain(MOMENT_FROM_WRENCH))
    b.ExportInput(moment.get_input_port(), names.wrench)
    gate = None
    if gmr is not None:
        gate = b.AddNamedSystem("gate", GmrZScoreGate(gmr, scenario.gate))
        b.Connect(dmp.GetOutputPort("phase"), gate.GetInputPort("phase"))
        b.Connect(moment.get_output_port(), gate.GetInputPort("force"))
        nu = gate.GetOutputPort("relative_velocity")
    else:
        nu = b.AddNamedSystem("nominal_velocity", ConstantVectorSource([1.0])).get_output_port()
    b.Connect(nu, dmp.GetInputPort("relative_velocity"))
    b.ExportOutput(dmp.GetOutputPort("position"), names.position)
    b.ExportOutput(dmp.GetOutputPort("velocity"), names.velocity)
    ports = {"phase": dmp.GetOutputPort("phase"), "force": moment.get_output_port(), "nu": nu}
    if gate is not None:
        ports["z"] = gate.GetOutputPort("z_score")
    if log_command:
        ports["q_ref"] = dmp.GetOutputPort("position")
    loggers = AddLoggers(b, ports, scenario.rdmp.time_step)
    diagram = b.Build()
    diagram.set_name("controller")
    return diagram, dmp, gate, loggers


def MakeAnkleSelfPacedDiagram(
    scenario: AnkleSelfPacedScenario,
    rdmp_model,
    gmr=None,
    injured: bool = False,
    foot=None,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    log_safety: bool = False,
) -> AnkleSelfPacedDiagram:
    """One stage's diagram: the station (``MakeAnkleSelfPacedStation``) and the controller
    (``MakeAnkleSelfPacedController``) joined by port name alone. With ``gmr`` the gate
    closes the loop (stage 3), without it nu = 1 (stage 1). ``foot`` overrides the
    scenario's (a demonstration's moment scale).

    Args:
        meshcat: a Meshcat to draw the robot, the foot and the seated patient in, with the
            supervisor's state as a light above the boot (green; red on a stop, named after
            its reason).
        emergency_button_time: when the supervisor's emergency button is pressed (and held),
            s; None: never.
        log_safety: log, besides the phase, moment, nu and z, the sensor's true wrench
            (``wrench``), the RDMP's joint command (``q_ref``), the supervisor's ``status``
            (``safety``) and the command it sends (``safe_command``, [q; q_dot]), and with
            faults the wrench as its consumers got it (``sensed_wrench``).
    """
    scenario = copy.deepcopy(scenario)
    foot = dc.replace(scenario.foot if foot is None else foot, injured=injured)
    station, parts, supervisor, station_loggers, names = MakeAnkleSelfPacedStation(
        scenario, foot, meshcat, emergency_button_time, log_safety
    )
    controller, dmp, gate, loggers = MakeAnkleSelfPacedController(
        scenario, rdmp_model, gmr, names, log_safety
    )
    b = DiagramBuilder()
    b.AddSystem(station)
    b.AddSystem(controller)
    ConnectByPortName(b, station, controller)
    return AnkleSelfPacedDiagram(
        b.Build(), parts, dmp, gate, {**loggers, **station_loggers}, supervisor, station, controller
    )


def AnkleCommandLimits(scenario: AnkleSelfPacedScenario, station):
    """(lower, upper): the prismatic joints' limits (actuator order, legs 1-3) less the
    scenario's ``workspace_margin``, m: where the supervisor lets the joint command go."""
    plant = station.plant
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices(station.robot)]
    lower = np.array([j.position_lower_limits()[0] for j in joints]) + scenario.workspace_margin
    upper = np.array([j.position_upper_limits()[0] for j in joints]) - scenario.workspace_margin
    return lower, upper


def AnkleRestCommand() -> np.ndarray:
    """The rest pose ``REST_POSE`` in joint space (q1, q6, q8 through
    ``Ankle3PrsKinematics.inverse``; the home pose, q = 0), m."""
    return Ankle3PrsKinematics().inverse(np.array([REST_POSE]))[0]


def _AddSupervisor(b, scenario, station, sensed, position, velocity, emergency_button_time):
    """The SafetySupervisor on the RDMP's joint command, watching the sensed wrench (its force
    part's norm against the region's limit, the whole sample's finiteness and freshness), and
    coming to the rest pose on a stop."""

    params = scenario.safety
    if not any(scenario.sensor.noise_std):
        params = dc.replace(params, stale_time=None)  # a noiseless reading may stand still
    lower, upper = AnkleCommandLimits(scenario, station)
    return AddWrenchSupervisor(
        b, params, lower, upper, sensed, position, velocity, emergency_button_time, rest=AnkleRestCommand()
    )


def _LightPosition(station):
    """Where the safety light hangs: beside the boot, on the side away from the chair, in
    the camera's view."""
    plant = station.plant
    frame = plant.GetFrameByName("ft_sensor", station.robot)
    return frame.CalcPoseInWorld(plant.CreateDefaultContext()).translation() + np.array([0.0, 0.3, 0.4])
