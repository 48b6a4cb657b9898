"""The station/controller seam (``rehab_drake.diagrams.seam``): every experiment with a robot
is its station and the paper's controller joined by port name alone."""

import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, PassThrough

from rehab_drake.diagrams.seam import CheckSeam, ConnectByPortName, PortNames


def _Side(name, inputs=(), outputs=()):
    """A Diagram named ``name`` with pass-through inputs and constant outputs of size 1."""
    b = DiagramBuilder()
    for port in inputs:
        b.ExportInput(b.AddSystem(PassThrough(1)).get_input_port(), port)
    for port in outputs:
        b.ExportOutput(b.AddSystem(ConstantVectorSource([0.0])).get_output_port(), port)
    diagram = b.Build()
    diagram.set_name(name)
    return diagram


def test_connect_by_port_name_joins_same_names_and_names_what_is_missing():
    b = DiagramBuilder()
    station = b.AddSystem(_Side("station", inputs=["r.position"], outputs=["s.wrench", "r.state_estimated"]))
    controller = b.AddSystem(_Side("controller", inputs=["s.wrench"], outputs=["r.position", "extra"]))
    assert ConnectByPortName(b, station, controller) == ["r.position", "s.wrench"]
    assert CheckSeam(b.Build()) == ["r.position", "s.wrench"]
    b = DiagramBuilder()
    station = b.AddSystem(_Side("station", inputs=["r.position"], outputs=["s.wrench"]))
    controller = b.AddSystem(_Side("controller", inputs=["s.force"], outputs=["r.velocity"]))
    with pytest.raises(ValueError, match=r"station's input 'r.position'.*controller's input 's.force'"):
        ConnectByPortName(b, station, controller)


def test_check_seam_refuses_a_diagram_that_is_not_two_sides_joined_by_name():
    b = DiagramBuilder()
    station = b.AddSystem(_Side("station", inputs=["a"]))
    controller = b.AddSystem(_Side("controller", outputs=["b"]))
    b.Connect(controller.GetOutputPort("b"), station.GetInputPort("a"))  # joined, but not by name
    with pytest.raises(ValueError, match="'b' feeds station's 'a'"):
        CheckSeam(b.Build())
    b = DiagramBuilder()
    b.AddSystem(_Side("station", outputs=["a"]))
    b.AddSystem(_Side("controller", outputs=["b"]))
    b.AddSystem(_Side("something_else", outputs=["c"]))
    with pytest.raises(ValueError, match="a station and a controller only"):
        CheckSeam(b.Build())


def _KneeSides(names=None):
    import dataclasses as dc

    from rehab_drake.diagrams.knee_self_paced import FitKneeRdmp, LoadKneeSelfPacedScenario
    from rehab_drake.diagrams.knee_self_paced.diagram import MakeKneeController, MakeKneeStation
    from rehab_drake.models.lower_limb_pr4.kinematics import LowerLimbPr4Kinematics

    scenario = LoadKneeSelfPacedScenario()
    model = FitKneeRdmp(scenario, LowerLimbPr4Kinematics())[3]
    leg = dc.replace(scenario.leg, impaired=False)
    station = MakeKneeStation(scenario, leg)
    controller = MakeKneeController(scenario, "demonstration", model, None, leg, names or station.ports)
    return station.diagram, controller.diagram


def _AnkleSelfPacedSides(names=None):
    from rehab_drake.diagrams.ankle_self_paced import FitAnkleRdmp, LoadAnkleSelfPacedScenario
    from rehab_drake.diagrams.ankle_self_paced.diagram import (
        MakeAnkleSelfPacedController,
        MakeAnkleSelfPacedStation,
    )

    scenario = LoadAnkleSelfPacedScenario()
    station, _, _, _, ports = MakeAnkleSelfPacedStation(scenario, scenario.foot)
    controller = MakeAnkleSelfPacedController(scenario, FitAnkleRdmp(scenario)[1], None, names or ports)[0]
    return station, controller


def _AnkleIlcSides(names=None):
    from rehab_drake.diagrams.ankle_ilc import FitAnkleExerciseDmp, LoadAnkleIlcScenario
    from rehab_drake.diagrams.ankle_ilc.diagram import MakeAnkleIlcController, MakeAnkleIlcStation

    scenario = LoadAnkleIlcScenario()
    station, _, supervisor, _, _, ports = MakeAnkleIlcStation(scenario)
    model = FitAnkleExerciseDmp(scenario)
    controller = MakeAnkleIlcController(scenario, model, None, names or ports, supervisor is not None)[0]
    return station, controller


#: Each experiment's station and controller, built apart: (the sides, the names they share).
SIDES = {
    "knee-self-paced": (
        _KneeSides,
        ["ft_sensor.wrench", "lower_limb_pr4.position", "lower_limb_pr4.velocity"],
    ),
    "ankle-self-paced": (
        _AnkleSelfPacedSides,
        ["ankle_3prs.position", "ankle_3prs.velocity", "ft_sensor.wrench"],
    ),
    "ankle-ilc": (
        _AnkleIlcSides,
        ["ankle_3prs.position", "ankle_3prs.velocity", "ft_sensor.wrench", "safety.stopped"],
    ),
}


@pytest.mark.parametrize("experiment", list(SIDES))
def test_each_controller_runs_against_its_station_by_port_name_alone(experiment):
    """The controller, built without the station, joins it by name; a controller built for
    another robot's names does not, and the error names the ports."""
    make, shared = SIDES[experiment]
    station, controller = make()
    b = DiagramBuilder()
    b.AddSystem(station)
    b.AddSystem(controller)
    assert sorted(ConnectByPortName(b, station, controller)) == sorted(shared)
    assert CheckSeam(b.Build()) == sorted(shared)
    station, controller = make(PortNames("another_robot", sensor="another_sensor"))
    b = DiagramBuilder()
    b.AddSystem(station)
    b.AddSystem(controller)
    with pytest.raises(ValueError, match="another_robot.position"):
        ConnectByPortName(b, station, controller)


@pytest.mark.parametrize("experiment", list(SIDES))
def test_the_station_offers_the_hardware_station_names(experiment):
    station, _ = SIDES[experiment][0]()
    outputs = {station.get_output_port(i).get_name() for i in range(station.num_output_ports())}
    robot = next(name.split(".")[0] for name in outputs if name.endswith(".state_estimated"))
    assert {
        f"{robot}.position_commanded",
        f"{robot}.state_estimated",
        "ft_sensor.wrench",
        "safety.status",
    } <= outputs
    inputs = {station.get_input_port(i).get_name() for i in range(station.num_input_ports())}
    assert inputs == {f"{robot}.position", f"{robot}.velocity"}
