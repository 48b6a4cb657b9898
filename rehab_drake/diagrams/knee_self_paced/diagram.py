"""The diagram of one stage of the self-paced knee extension (paper 000, section IV-B, Fig. 2):
the robot's station and paper 000's controller, joined by port name alone
(``rehab_drake.diagrams.seam``).

    station:    plant (robot + leg) -> ForceTorqueSensor [-> SensorFaultInjector]
                    -> ft_sensor.wrench
                lower_limb_pr4.position, .velocity [-> SafetySupervisor] -> joint PID
                    (plant PD + JointPidIntegral) -> plant
    controller: ft_sensor.wrench -> RepresentativeForce -> GmrZScoreGate -> ReversibleDmp
                    -> lower_limb_pr4.position, .velocity

The supervisor (``scenario.safety``, on by default) watches the sensor's (possibly faulty)
wrench and the RDMP's command; the injector (``scenario.faults``, none by default) is added
only when faults are listed.
"""

import copy
import dataclasses as dc
import typing

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
)

from rehab_drake.common.simulation import AddLoggers
from rehab_drake.diagrams.knee_self_paced.scenario import KneeSelfPacedScenario
from rehab_drake.diagrams.seam import AddCommandInputs, ConnectByPortName, ExportCommanded, PortNames
from rehab_drake.diagrams.stations import AddLowerLimbPr4Station, AddSensorForceArrow, AddStationScene
from rehab_drake.learning import fit_rdmp
from rehab_drake.models.lower_limb_pr4.exercises import KneeExtensionPath
from rehab_drake.systems import (
    AddJointPid,
    AddSensorFaults,
    AddWrenchSupervisor,
    GmrZScoreGate,
    RepresentativeForce,
    ReversibleDmp,
    SafetySupervisor,
)


@dc.dataclass
class KneeSelfPacedDiagram:
    """What ``MakeKneeSelfPacedDiagram`` built: the diagram of the station and the
    controller joined by port name, their parts and every logger (the station's and the
    controller's, by signal name)."""

    diagram: object
    station: object
    dmp: ReversibleDmp
    gate: typing.Optional[GmrZScoreGate]
    loggers: dict
    supervisor: typing.Optional[SafetySupervisor] = None
    station_diagram: object = None
    controller_diagram: object = None


@dc.dataclass
class KneeStation:
    """What ``MakeKneeStation`` built: the station's Diagram, its parts (``Station``) and the
    supervisor (None when off), and its loggers by signal name: ``wrench`` (the sensor's true
    reading), ``plant_state``, with a patient whose attempts vary ``leg_attempt``, with the
    supervisor ``safety`` (and ``safe_command``), with faults ``sensed_wrench``."""

    diagram: object
    parts: object
    supervisor: typing.Optional[SafetySupervisor]
    loggers: dict
    ports: PortNames


def MakeKneeStation(
    scenario: KneeSelfPacedScenario,
    leg_params,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    log_safe_command: bool = False,
) -> KneeStation:
    """The knee experiment's station (``rehab_drake.diagrams.seam``): the 3UPS+RPU and the
    leg ``leg_params`` (``AddLowerLimbPr4Station``), the boot's force/torque sensor with the
    scenario's faults, the SafetySupervisor (``scenario.safety``) between the command and
    the joint PID (plant PD + JointPidIntegral), and the scripted emergency button.

    Inputs ``lower_limb_pr4.position`` and ``.velocity`` (the joint command, actuator
    order); outputs ``ft_sensor.wrench`` (the sensed wrench, faults and all),
    ``lower_limb_pr4.position_commanded`` ([q; q_dot] the joint control got),
    ``lower_limb_pr4.state_estimated`` and, with the supervisor, ``safety.status``. With
    ``meshcat``, the robot, the leg, the force arrow and the supervisor's light are drawn."""
    b = DiagramBuilder()
    names = PortNames("lower_limb_pr4")
    station = AddLowerLimbPr4Station(
        b,
        plant_config=scenario.plant_config,
        leg_params=leg_params,
        sensor_params=scenario.sensor,
    )
    plant = station.plant
    n = len(plant.GetJointActuatorIndices(station.robot))
    position, velocity = AddCommandInputs(b, names, n)
    # the sensor's reading as its consumers get it: with the scenario's faults, if any
    sensed = AddSensorFaults(
        b,
        station.sensor.GetOutputPort("wrench"),
        scenario.faults,
        scenario.sensor.time_step,
        scenario.random_seed,
    )
    supervisor = None
    if scenario.safety.enabled:
        supervisor = _AddSupervisor(b, scenario, station, sensed, position, velocity, emergency_button_time)
        split = b.AddNamedSystem("safe_command_split", Demultiplexer([n, n]))
        b.Connect(supervisor.GetOutputPort("safe_command"), split.get_input_port())
        position, velocity = split.get_output_port(0), split.get_output_port(1)
        b.ExportOutput(supervisor.GetOutputPort("status"), names.status)
    elif emergency_button_time is not None:
        raise ValueError("emergency_button_time needs the supervisor (safety.enabled)")
    AddJointPid(b, plant, station.robot, position, velocity, scenario.pid)
    b.ExportOutput(sensed, names.wrench)
    ExportCommanded(b, names, position, velocity)
    b.ExportOutput(plant.get_state_output_port(station.robot), names.state_estimated)
    ports = {"wrench": station.sensor.GetOutputPort("wrench"), "plant_state": plant.get_state_output_port()}
    torques = station.limb_systems.get("passive_torques")
    if torques is not None and torques.HasOutputPort("attempt_state"):
        ports["leg_attempt"] = torques.GetOutputPort("attempt_state")
    if supervisor is not None:
        if log_safe_command:
            ports["safe_command"] = supervisor.GetOutputPort("safe_command")
        ports["safety"] = supervisor.GetOutputPort("status")
    if scenario.faults:
        ports["sensed_wrench"] = sensed
    loggers = AddLoggers(b, ports, scenario.rdmp.time_step)
    if meshcat is not None:
        # the robot, the leg and the seated patient (the station's), the force on the
        # boot's sensor as an arrow (its scale in the legend), the camera framing them
        period = scenario.visualization.publish_period
        arrow = lambda builder, m: AddSensorForceArrow(builder, m, station, period)  # noqa: E731
        AddStationScene(
            b, meshcat, station, scenario.visualization, supervisor, _LightPosition(station), drawings=[arrow]
        )
    diagram = b.Build()
    diagram.set_name("station")
    return KneeStation(diagram, station, supervisor, loggers, names)


@dc.dataclass
class KneeController:
    """What ``MakeKneeController`` built: the controller's Diagram, the RDMP, the gate (None
    in stage 1) and its loggers by signal name (``phase``, ``q_ref``, ``nu``; with the gate
    ``z``, ``expected_force``, ``gate_faults``)."""

    diagram: object
    dmp: ReversibleDmp
    gate: typing.Optional[GmrZScoreGate]
    loggers: dict


def MakeKneeController(
    scenario: KneeSelfPacedScenario, stage: str, rdmp_model, gmr, leg_params, names: PortNames
) -> KneeController:
    """Paper 000's controller (Fig. 2) for one stage: RepresentativeForce of the sensed
    wrench (with the leg's lengths ``leg_params.l_eq``) -> GmrZScoreGate (stage 3; stage 1
    runs at nu = 1) -> ReversibleDmp. Input ``<sensor>.wrench``; outputs
    ``<robot>.position`` and ``<robot>.velocity`` (``names``), the joint command."""
    b = DiagramBuilder()
    dmp = b.AddNamedSystem("rdmp", ReversibleDmp(rdmp_model, scenario.rdmp))
    force = b.AddNamedSystem("representative_force", RepresentativeForce(*leg_params.l_eq))
    b.ExportInput(force.GetInputPort("wrench"), names.wrench)
    gate = None
    if stage == "reproduction":
        gate = b.AddNamedSystem("gate", GmrZScoreGate(gmr, scenario.gate))
        b.Connect(dmp.GetOutputPort("phase"), gate.GetInputPort("phase"))
        b.Connect(force.GetOutputPort("force"), gate.GetInputPort("force"))
        nu = gate.GetOutputPort("relative_velocity")
    else:
        nu = b.AddNamedSystem("nominal_velocity", ConstantVectorSource([1.0])).get_output_port()
    b.Connect(nu, dmp.GetInputPort("relative_velocity"))
    b.ExportOutput(dmp.GetOutputPort("position"), names.position)
    b.ExportOutput(dmp.GetOutputPort("velocity"), names.velocity)
    ports = {"phase": dmp.GetOutputPort("phase"), "q_ref": dmp.GetOutputPort("position"), "nu": nu}
    if gate is not None:
        ports["z"] = gate.GetOutputPort("z_score")
        ports["expected_force"] = gate.GetOutputPort("expected_force")
        ports["gate_faults"] = gate.GetOutputPort("fault_count")
    loggers = AddLoggers(b, ports, scenario.rdmp.time_step)
    diagram = b.Build()
    diagram.set_name("controller")
    return KneeController(diagram, dmp, gate, loggers)


def MakeKneeSelfPacedDiagram(
    scenario: KneeSelfPacedScenario,
    stage: str,
    rdmp_model,
    gmr=None,
    impaired: typing.Optional[bool] = None,
    meshcat=None,
    emergency_button_time: typing.Optional[float] = None,
    log_safe_command: bool = False,
):
    """Builds one stage's diagram: the station (``MakeKneeStation``) and the controller
    (``MakeKneeController``) joined by port name alone (``ConnectByPortName``).

    Args:
        scenario: the experiment (copied, never changed).
        stage: "demonstration" (stage 1: nu = 1, the gate bypassed) or "reproduction"
            (stage 3: the GMR gate closes the loop; needs ``gmr``).
        rdmp_model: the RDMP of the joint path (``FitKneeRdmp``).
        gmr: the fitted force model (stage 2), for "reproduction".
        impaired: the leg's impairment; default healthy for stage 1, impaired for stage 3.
        meshcat: a Meshcat to visualise the robot, the leg and the force arrow in (and the
            supervisor's state, a light above the boot: green, or red on a stop).
        emergency_button_time: when the supervisor's emergency button is pressed (and held),
            s; None: never.
        log_safe_command: log the command the supervisor sends (``safe_command``, [q; q_dot])
            as well as its ``status`` (``safety``), which is always logged with it.
    """
    if stage not in ("demonstration", "reproduction"):
        raise ValueError(f"stage must be 'demonstration' or 'reproduction', got {stage!r}")
    if stage == "reproduction" and gmr is None:
        raise ValueError("the reproduction stage needs the fitted gmr (stage 2)")
    scenario = copy.deepcopy(scenario)
    impaired = (stage == "reproduction") if impaired is None else bool(impaired)
    leg_params = dc.replace(scenario.leg, impaired=impaired)
    station = MakeKneeStation(scenario, leg_params, meshcat, emergency_button_time, log_safe_command)
    controller = MakeKneeController(scenario, stage, rdmp_model, gmr, leg_params, station.ports)
    b = DiagramBuilder()
    b.AddSystem(station.diagram)
    b.AddSystem(controller.diagram)
    ConnectByPortName(b, station.diagram, controller.diagram)
    loggers = {**controller.loggers, **station.loggers}
    return KneeSelfPacedDiagram(
        b.Build(),
        station.parts,
        controller.dmp,
        controller.gate,
        loggers,
        station.supervisor,
        station.diagram,
        controller.diagram,
    )


def KneeCommandLimits(scenario: KneeSelfPacedScenario, station):
    """(lower, upper): the actuated joints' limits (actuator order) less the scenario's
    ``workspace_margin``, m: where the supervisor lets the joint command go."""
    plant = station.plant
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices(station.robot)]
    lower = np.array([j.position_lower_limits()[0] for j in joints]) + scenario.workspace_margin
    upper = np.array([j.position_upper_limits()[0] for j in joints]) - scenario.workspace_margin
    return lower, upper


def _AddSupervisor(b, scenario, station, sensed, position, velocity, emergency_button_time):
    """The SafetySupervisor on the RDMP's command, watching the sensed wrench (its force
    part's norm against the region's limit, the whole sample's freshness)."""

    params = scenario.safety
    if not any(scenario.sensor.noise_std):
        params = dc.replace(params, stale_time=None)  # a noiseless reading may stand still
    lower, upper = KneeCommandLimits(scenario, station)
    return AddWrenchSupervisor(b, params, lower, upper, sensed, position, velocity, emergency_button_time)


def _LightPosition(station):
    """Where the safety light hangs: above the boot's strap, beside the force arrow."""
    plant = station.plant
    frame = plant.GetFrameByName("boot_strap", station.robot)
    return frame.CalcPoseInWorld(plant.CreateDefaultContext()).translation() + np.array([0.0, -0.12, 0.3])


def FitKneeRdmp(scenario: KneeSelfPacedScenario, kinematics):
    """The joint path q_d = IK(p_d) (section IV-B) and its RDMP. Returns (t, pose, q, model)."""
    t, pose = KneeExtensionPath(scenario.path)
    q = kinematics.inverse(pose)
    model = fit_rdmp(q, scenario.path.dt, n_basis=scenario.n_basis, alpha_x=scenario.rdmp.alpha_x)
    return t, pose, q, model
