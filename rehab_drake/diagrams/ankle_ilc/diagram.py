"""The diagram of paper 001's framework (Fig. 6) on the 3-PRS with the patient's foot.

plant (robot + foot) -> ForceTorqueSensor -> DesiredForceProfile (e = F_d - F, eq. 13)
    -> force per degree of freedom (MatrixGain) -> IlcOffsetMemory (eqs. 14, 17-19)
    -> Ankle3PrsWorkspaceCommand (inverse kinematics, clamped to the workspace)
    -> SoftEmergencyStop (joint space) -> joint control at 100 Hz -> plant
PhaseStoppingDmp (eqs. 9-12, 15) -> q_DMP and the phase; the ILC's excess over the
threshold slows the phase (eq. 15), the emergency stop's nu holds it.
"""

import copy
import dataclasses as dc

import numpy as np
from pydrake.symbolic import Variable
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    MatrixGain,
    Multiplexer,
    SymbolicVectorSystem,
    TrajectorySource,
    VectorLogSink,
)
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.diagrams.ankle_ilc.scenario import AnkleIlcScenario
from rehab_drake.diagrams.stations import AddAnkle3PrsStation
from rehab_drake.learning import fit_dmp
from rehab_drake.models.ankle_3prs.exercises import RepetitionPoses
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics
from rehab_drake.systems import (
    AddAnkle3PrsJointControl,
    DesiredForceProfile,
    IlcOffsetMemory,
    PhaseStoppingDmp,
    SoftEmergencyStop,
)
from rehab_drake.systems.workspace_command import Ankle3PrsWorkspaceCommand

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
    """What MakeAnkleIlcDiagram built: the diagram, its parts and its loggers (by name)."""

    diagram: object
    station: object
    dmp: PhaseStoppingDmp
    ilc: IlcOffsetMemory
    command: Ankle3PrsWorkspaceCommand
    estop: SoftEmergencyStop
    loggers: dict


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


def MakeAnkleIlcDiagram(
    scenario: AnkleIlcScenario, dmp_model=None, profile=None, meshcat=None
) -> AnkleIlcDiagram:
    """Builds the diagram of paper 001's Fig. 6 for ``scenario`` (copied, never changed).

    Args:
        scenario: the experiment.
        dmp_model: the exercise's DMP; default ``FitAnkleExerciseDmp(scenario)``.
        profile: the desired wrench profile F_d(chi), M_d(chi) (``fit_force_profile``),
            through ``DesiredForceProfile``; None (the default) is F_d = M_d = 0, the
            desired force of paper 001's Figs. 8-10, as a gain on the wrench (the same
            error as ``DesiredForceProfile`` of a zero profile, without its Python system).
        meshcat: a Meshcat to draw the robot, the foot and the seated patient in.
    """
    scenario = copy.deepcopy(scenario)
    dmp_model = FitAnkleExerciseDmp(scenario) if dmp_model is None else dmp_model
    kin = Ankle3PrsKinematics()
    b = DiagramBuilder()
    station = AddAnkle3PrsStation(b, scenario.plant_config, scenario.foot, sensor_params=scenario.sensor)
    dmp = b.AddNamedSystem("dmp", PhaseStoppingDmp(dmp_model, scenario.dmp))
    force = b.AddNamedSystem("force_per_dof", MatrixGain(DOF_FROM_WRENCH))
    ilc = b.AddNamedSystem("ilc", IlcOffsetMemory(scenario.ilc, initial_position=kin.home_pose))
    command = b.AddNamedSystem("workspace_command", Ankle3PrsWorkspaceCommand(kin))
    estop = b.AddNamedSystem("emergency_stop", SoftEmergencyStop(np.zeros(3), scenario.estop, np.zeros(3)))
    button = b.AddNamedSystem("button", _ButtonSource(scenario.button_presses, scenario.duration))
    wrench = station.ports["wrench"]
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
    AddAnkle3PrsJointControl(
        b, station, estop.GetOutputPort("position"), estop.GetOutputPort("velocity"), scenario.joint_control
    )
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
        "plant_state": station.ports["state"],
    }
    loggers = {}
    for name, port in ports.items():
        loggers[name] = b.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), scenario.dmp.time_step))
        b.Connect(port, loggers[name].get_input_port())
    if meshcat is not None:
        from rehab_drake.common.visualization import ApplyVisualization

        ApplyVisualization(
            b, meshcat, scenario.visualization, station.plant, station.scene_graph, station.drawings
        )
        station.FrameCamera(meshcat)
    return AnkleIlcDiagram(b.Build(), station, dmp, ilc, command, estop, loggers)
