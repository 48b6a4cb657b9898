"""Paper 000's self-paced gate on the 3-PRS, built only from the package's systems:

plant (robot + foot) -> ForceTorqueSensor -> dorsiflexion moment (MatrixGain)
    -> GmrZScoreGate -> ReversibleDmp (joint space) -> joint control -> plant
"""

import copy
import dataclasses as dc
import typing

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain, VectorLogSink

from rehab_drake.diagrams.ankle_self_paced.scenario import AnkleSelfPacedScenario
from rehab_drake.diagrams.stations import AddAnkle3PrsStation
from rehab_drake.learning import fit_rdmp
from rehab_drake.models.ankle_3prs.exercises import RepetitionPoses
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics
from rehab_drake.systems import AddAnkle3PrsJointControl, GmrZScoreGate, ReversibleDmp

#: The patient's dorsiflexion moment (N m) from the sensor's wrench on the robot (SpatialForce
#: order, the boot's frame): minus tau_x, the moment about the foot's medio-lateral axis, the
#: roll gamma's (as ``ankle_ilc``'s per-degree-of-freedom force).
MOMENT_FROM_WRENCH = -np.array([[1.0, 0, 0, 0, 0, 0]])


@dc.dataclass
class AnkleSelfPacedDiagram:
    diagram: object
    station: object
    dmp: ReversibleDmp
    gate: typing.Optional[GmrZScoreGate]
    loggers: dict


def FitAnkleRdmp(scenario: AnkleSelfPacedScenario):
    """The exercise in joint space (the IK of ``RepetitionPoses``) and its RDMP: (q, model)."""
    dt = scenario.rdmp.time_step
    t = np.arange(0.0, scenario.duration + dt / 2, dt)
    q = Ankle3PrsKinematics().inverse(RepetitionPoses(t, scenario.duration, scenario.amplitude))
    return q, fit_rdmp(q, dt, n_basis=scenario.n_basis, alpha_x=scenario.rdmp.alpha_x)


def MakeAnkleSelfPacedDiagram(
    scenario: AnkleSelfPacedScenario, rdmp_model, gmr=None, injured: bool = False, foot=None
) -> AnkleSelfPacedDiagram:
    """One stage's diagram: with ``gmr`` the gate closes the loop (stage 3), without it nu = 1
    (stage 1). ``foot`` overrides the scenario's (a demonstration's moment scale)."""
    scenario = copy.deepcopy(scenario)
    foot = dc.replace(scenario.foot if foot is None else foot, injured=injured)
    b = DiagramBuilder()
    station = AddAnkle3PrsStation(b, scenario.plant_config, foot, sensor_params=scenario.sensor)
    dmp = b.AddNamedSystem("rdmp", ReversibleDmp(rdmp_model, scenario.rdmp))
    AddAnkle3PrsJointControl(
        b, station, dmp.GetOutputPort("position"), dmp.GetOutputPort("velocity"), scenario.joint_control
    )
    moment = b.AddNamedSystem("dorsiflexion_moment", MatrixGain(MOMENT_FROM_WRENCH))
    b.Connect(station.ports["wrench"], moment.get_input_port())
    gate = None
    if gmr is not None:
        gate = b.AddNamedSystem("gate", GmrZScoreGate(gmr, scenario.gate))
        b.Connect(dmp.GetOutputPort("phase"), gate.GetInputPort("phase"))
        b.Connect(moment.get_output_port(), gate.GetInputPort("force"))
        nu = gate.GetOutputPort("relative_velocity")
    else:
        nu = b.AddNamedSystem("nominal_velocity", ConstantVectorSource([1.0])).get_output_port()
    b.Connect(nu, dmp.GetInputPort("relative_velocity"))
    ports = {"phase": dmp.GetOutputPort("phase"), "force": moment.get_output_port(), "nu": nu}
    if gate is not None:
        ports["z"] = gate.GetOutputPort("z_score")
    loggers = {}
    for name, port in ports.items():
        loggers[name] = b.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), scenario.rdmp.time_step))
        b.Connect(port, loggers[name].get_input_port())
    return AnkleSelfPacedDiagram(b.Build(), station, dmp, gate, loggers)
