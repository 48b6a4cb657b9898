"""The seam between a robot's station and a paper's controller.

Every experiment's diagram is two sub-diagrams joined only through named ports, as Drake's
hardware stations join a robot to its controller (manipulation's ``MakeHardwareStation``,
``examples/hardware_sim``): the *station* holds what a real robot's side holds (the plant,
the patient's limb, the sensor and its faults, the robot's own joint-level control, the
safety supervisor and the scripted operator's buttons) and the *controller* holds the
paper's algorithm. The same controller can then run against the simulated station, a
station over a message bus or a robot, as long as the ports are named alike.

The names (``PortNames``) follow Drake's hardware stations: the station takes
``<robot>.position`` and ``<robot>.velocity`` (the joint command, in actuator order) and
offers ``<robot>.position_commanded`` (the command as its joint control got it: after the
supervisor, [q; q_dot]), ``<robot>.state_estimated`` (the robot's joints' state),
``<sensor>.wrench`` (the force/torque sensor's reading as the controller gets it, faults
and all; Drake's ``SpatialForce`` order [tau; f]) and ``safety.status`` (the supervisor's
``status``, when it watches the robot). An experiment may add its own names (the H-MAN's
``hman.force_commanded``, say); ``ConnectByPortName`` joins whatever the two sides share and
refuses an input that nothing feeds.

Signals only the simulation has (the plant's full state, the limb's true force, the
supervisor's internal counts) are logged on the station's side, inside it: a controller
never reaches into the plant.
"""

import dataclasses as dc

from pydrake.systems.framework import Diagram
from pydrake.systems.primitives import Multiplexer, PassThrough

__all__ = [
    "SAFETY_STATUS",
    "AddCommandInputs",
    "CheckSeam",
    "ConnectByPortName",
    "ExportCommanded",
    "PortNames",
]

#: The supervisor's status output, as the station exports it.
SAFETY_STATUS = "safety.status"


@dc.dataclass(frozen=True)
class PortNames:
    """The seam's port names for one robot and its sensor (``PortNames("lower_limb_pr4")``).

    Attributes:
        robot: the robot's name, the prefix of its ports (a key of ``STATION_BUILDERS``).
        sensor: the force/torque sensor's name, the prefix of its wrench port.
    """

    robot: str
    sensor: str = "ft_sensor"

    @property
    def position(self) -> str:
        """The station's input: the joint position command (actuator order)."""
        return f"{self.robot}.position"

    @property
    def velocity(self) -> str:
        """The station's input: the joint velocity command (actuator order)."""
        return f"{self.robot}.velocity"

    @property
    def position_commanded(self) -> str:
        """The station's output: [q; q_dot] as its joint control got them."""
        return f"{self.robot}.position_commanded"

    @property
    def state_estimated(self) -> str:
        """The station's output: the robot's joints' state [q; v]."""
        return f"{self.robot}.state_estimated"

    @property
    def wrench(self) -> str:
        """The station's output: the sensor's wrench as the controller gets it."""
        return f"{self.sensor}.wrench"

    @property
    def status(self) -> str:
        """The station's output: the supervisor's status (``SafetySupervisor.STATUS_FIELDS``)."""
        return SAFETY_STATUS


def AddCommandInputs(builder, names: PortNames, n: int) -> tuple:
    """A station's joint command inputs: ``names.position`` and ``names.velocity`` (``n``
    each) exported from two PassThroughs, whose outputs ``(position, velocity)`` are
    returned for the station's own systems (the supervisor, the joint control) to read."""
    position = builder.AddNamedSystem("position_command", PassThrough(n))
    velocity = builder.AddNamedSystem("velocity_command", PassThrough(n))
    builder.ExportInput(position.get_input_port(), names.position)
    builder.ExportInput(velocity.get_input_port(), names.velocity)
    return position.get_output_port(), velocity.get_output_port()


def ExportCommanded(builder, names: PortNames, position, velocity) -> None:
    """Exports ``names.position_commanded``: [q; q_dot] of the ``position`` and ``velocity``
    ports, the command as the station's joint control gets it."""
    n = position.size()
    commanded = builder.AddNamedSystem("position_commanded", Multiplexer([n, velocity.size()]))
    builder.Connect(position, commanded.get_input_port(0))
    builder.Connect(velocity, commanded.get_input_port(1))
    builder.ExportOutput(commanded.get_output_port(), names.position_commanded)


def ConnectByPortName(builder, station: Diagram, controller: Diagram) -> list:
    """Joins ``station`` and ``controller`` (both already added to ``builder``) by port name
    alone: each input of one side is connected from the other side's output of the same
    name. Returns the names joined, in order (the station's inputs first).

    Raises:
        ValueError: naming every input of either side that the other side does not offer
            (a controller asking for a signal the station does not have, or a station whose
            command nothing sends), and the names that side offers.
    """
    joined, missing = [], []
    for into, out_of in ((station, controller), (controller, station)):
        offered = {out_of.get_output_port(i).get_name() for i in range(out_of.num_output_ports())}
        for i in range(into.num_input_ports()):
            name = into.get_input_port(i).get_name()
            if name not in offered:
                missing.append(f"{into.get_name()}'s input {name!r} (offered: {', '.join(sorted(offered))})")
                continue
            builder.Connect(out_of.GetOutputPort(name), into.get_input_port(i))
            joined.append(name)
    if missing:
        raise ValueError("the station and the controller do not join: no output for " + "; ".join(missing))
    return joined


def CheckSeam(diagram: Diagram) -> list:
    """Checks that ``diagram`` is an experiment's diagram as the seam makes it: exactly two
    subsystems, ``station`` and ``controller``, every connection between them from an output
    to an input of the same name (and none to the diagram's own ports). Returns the names
    joined, sorted.

    Raises:
        ValueError: naming what is not so.
    """
    names = sorted(system.get_name() for system in diagram.GetSystems())
    if names != ["controller", "station"]:
        raise ValueError(f"an experiment's diagram holds a station and a controller only, got {names}")
    if diagram.num_input_ports() or diagram.num_output_ports():
        raise ValueError("an experiment's diagram exports no ports: the two sides talk only to each other")
    joined = []
    for (to_system, to_index), (from_system, from_index) in diagram.connection_map().items():
        to_name = to_system.get_input_port(to_index).get_name()
        from_name = from_system.get_output_port(from_index).get_name()
        if to_name != from_name or to_system is from_system:
            raise ValueError(
                f"{from_system.get_name()}'s {from_name!r} feeds {to_system.get_name()}'s {to_name!r}: "
                "the seam joins ports of one name"
            )
        joined.append(to_name)
    return sorted(joined)
