"""``rehab-drake show ROBOT``: the workspace tour of every robot, as data, and one builder.

Each entry of ``SHOWCASES`` says which station to build (``diagrams.stations``) and with
which limb, which exercise trajectory of the robot (``models/<robot>/exercises.py``) its
plant's PD tracks, how long the tour lasts, and what is drawn beside the robot (the
experiment's objects: Table 2's square and the virtual walls of paper 002, the circle of
paper 003's eq. 25, the force as an arrow with its scale in the legend). The station draws
the patient's body and its moving parts; the camera frames the robot and its limb
(``Station.FrameCamera``). ``MakeShowcaseDiagram(name)`` builds any of them;
``RecordShowcase(name, path)`` simulates one and writes a standalone meshcat recording
(HTML) as long as the run.
"""

import dataclasses as dc
import math
import typing
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource

from rehab_drake.common.bounds import MAX_SHOW_DURATION
from rehab_drake.common.validation import check_choice, check_in_range, check_positive
from rehab_drake.common.visualization import (
    AddForceArrow,
    ApplyVisualization,
    MakeMeshcat,
    RecordingVisualizationConfig,
    SaveRecording,
)
from rehab_drake.diagrams.stations import (
    AddAnkle3PrsStation,
    AddEtsMarseStation,
    AddHmanStation,
    AddLowerLimbPr4Station,
    AddSensorForceArrow,
    Station,
)
from rehab_drake.limbs.arm_band import ElasticBandParams
from rehab_drake.limbs.arm_path import HumanPathForceParams, PathDisturbanceParams
from rehab_drake.models.ankle_3prs.exercises import WorkspaceTrajectory
from rehab_drake.models.ets_marse.exercises import TABLE2_POINTS, MakeSquareJointTrajectory
from rehab_drake.models.hman.exercises import CirclePoints, CircleTrajectory
from rehab_drake.models.lower_limb_pr4.exercises import KneePathJointTrajectory
from rehab_drake.systems import (
    ForceTorqueSensorParams,
)

_GREEN = Rgba(0.1, 0.7, 0.2, 1.0)
_TARGET = Rgba(0.1, 0.7, 0.2, 0.25)
_WALL = Rgba(0.95, 0.55, 0.1, 0.3)

#: The virtual walls' distance from the path, m: paper 002, section 5.2 puts the wall
#: "parallel to the desired trajectory, 10 cm to the right".
WALL_OFFSET = 0.10
#: How far the walls reach beyond the square's corners along it, m (a choice).
WALL_OVERHANG = 0.05


def _KneePath(station: Station, length: float):
    """The knee extension forward and back, ``length`` s in all."""
    return KneePathJointTrajectory(
        station.kinematics, duration_s=length / 2, hold_s=0.5, back_and_forth=True, ramp_s=1.5
    )


def _Square(station: Station, length: float):
    """Table 2's square: 0.5 s holds, a 1.5 s approach and four equal sides in ``length`` s."""
    return MakeSquareJointTrajectory(station.kinematics, segment_time=(length - 2.5) / 4)


def _Plate(meshcat, path, X_WC, size, rgba) -> None:
    meshcat.SetObject(path, Box(*size), rgba)
    meshcat.SetTransform(path, X_WC)


def VirtualWalls(corners_0) -> list:
    """The virtual walls of paper 002 (section 4, Figs. 7-9; section 5.2) about Table 2's
    square, in DH frame 0: one plane on each side of the square's forward-going sides (B-C
    and D-A, along x0 and z0), ``WALL_OFFSET`` outside them, spanning the square's reach
    plus ``WALL_OVERHANG``: the confined space the active mode keeps the hand in. Returns
    [(name, X_0W, size)] with X_0W a wall's centre pose in frame 0 and size its box (m)."""
    corners_0 = np.asarray(corners_0, float)
    lo, hi = corners_0.min(axis=0), corners_0.max(axis=0)
    centre = 0.5 * (lo + hi)
    size = [hi[0] - lo[0] + 2 * WALL_OVERHANG, 0.006, hi[2] - lo[2] + 2 * WALL_OVERHANG]
    return [
        # frame 0's y points to the user's right
        ("right", RigidTransform([centre[0], hi[1] + WALL_OFFSET, centre[2]]), size),
        ("left", RigidTransform([centre[0], lo[1] - WALL_OFFSET, centre[2]]), size),
    ]


def _DrawTable2(meshcat, station: Station) -> None:
    """Table 2's square (a translucent plate and its outline, ``/table2_square``) and the
    virtual walls (translucent, ``/virtual_walls/right`` and ``/virtual_walls/left``)."""
    X_W0 = station.kinematics.base_frame.CalcPoseInWorld(station.plant.CreateDefaultContext())
    corners = X_W0.multiply(TABLE2_POINTS.T).T  # A, B, C, D in the world
    meshcat.SetLine("/table2_square/outline", corners[[0, 1, 2, 3, 0]].T, 4.0, _GREEN)
    e1, e2 = corners[1] - corners[0], corners[3] - corners[0]
    R = RotationMatrix(
        np.column_stack(
            [
                e1 / np.linalg.norm(e1),
                e2 / np.linalg.norm(e2),
                np.cross(e1, e2) / np.linalg.norm(np.cross(e1, e2)),
            ]
        )
    )
    size = (np.linalg.norm(e1), np.linalg.norm(e2), 0.003)
    _Plate(meshcat, "/table2_square/plate", RigidTransform(R, corners.mean(axis=0)), size, _TARGET)
    for name, X_0W, wall in VirtualWalls(TABLE2_POINTS):
        _Plate(meshcat, f"/virtual_walls/{name}", X_W0 @ X_0W, wall, _WALL)


def _DrawCircle(meshcat, station: Station) -> None:
    meshcat.SetLine("/eq25_circle", CirclePoints(station.kinematics.p_WOrigin), 4.0, _GREEN)


def _HumanArrow(builder, meshcat, station: Station, publish_period: float) -> None:
    """The user's force of eq. 11 on the handle, above the grip."""
    plant = station.plant
    AddForceArrow(
        builder,
        meshcat,
        plant,
        station.ports["human_force"],
        None,
        plant.GetFrameByName("handle_point", station.robot),
        publish_period=publish_period,
        scale=0.005,
        offset_W=(0.0, 0.0, 0.10),
        force_size=2,
        label="user force arrow",
    )


@dc.dataclass(frozen=True)
class Showcase:
    """One robot's workspace tour.

    Attributes:
        add_station: the station builder (``builder, plant_config, **station_args``).
        station_args: its limb and sensor arguments.
        trajectory: ``(station, length) -> PiecewisePolynomial``, the robot's desired joint
            path for the plant's PD, ``length`` s long.
        length: the tour's length, s.
        desired_state_inputs: the station ports the trajectory (q, qdot) feeds.
        draw: ``(meshcat, station)``: what is drawn beside the robot, or None.
        arrow: ``(builder, meshcat, station, publish_period)``: adds the force's arrow, or
            None.
    """

    add_station: typing.Callable[..., Station]
    station_args: dict
    trajectory: typing.Callable
    length: float
    desired_state_inputs: tuple = ("desired_state",)
    draw: typing.Optional[typing.Callable] = None
    arrow: typing.Optional[typing.Callable] = None


SHOWCASES = {
    # The seated patient's leg in the boot, the knee extension of paper 000 (IV-C) and back;
    # the leg's force on the boot's sensor, tared at the start as in the knee experiment.
    "lower_limb_pr4": Showcase(
        AddLowerLimbPr4Station,
        {"sensor_params": ForceTorqueSensorParams(tare=True)},
        _KneePath,
        16.0,
        arrow=AddSensorForceArrow,
    ),
    # A healthy right foot, the patient on a chair; heave, inversion/eversion and
    # dorsi/plantarflexion sines.
    "ankle_3prs": Showcase(
        AddAnkle3PrsStation,
        {},
        lambda station, length: WorkspaceTrajectory(length, kinematics=station.kinematics),
        12.0,
    ),
    # The seated user (the arm on the exoskeleton), the elastic band of Section 5.1;
    # Table 2's square and the virtual walls.
    "ets_marse": Showcase(AddEtsMarseStation, {"band": ElasticBandParams()}, _Square, 10.5, draw=_DrawTable2),
    # The user of paper 003 (eq. 11 toward its own circle at 1.07 times the robot's speed,
    # the disturbance of eq. 12), the robot's circle of eq. 25, the user's force; one trial
    # of section 4.6: 20 cycles of 1 s.
    "hman": Showcase(
        AddHmanStation,
        {"human": HumanPathForceParams(omega=2 * math.pi * 1.07), "disturbance": PathDisturbanceParams()},
        lambda station, length: CircleTrajectory(duration=length),
        20.0,
        desired_state_inputs=("desired_state", "disturbance_desired_state"),
        draw=_DrawCircle,
        arrow=_HumanArrow,
    ),
}


@dc.dataclass
class ShowcaseDiagram:
    """What ``MakeShowcaseDiagram`` built: the diagram, its station, the desired joint
    trajectory and the tour's length (s)."""

    diagram: object
    station: Station
    trajectory: object
    length: float


def MakeShowcaseDiagram(
    name: str, meshcat=None, length: typing.Optional[float] = None, plant_config=None, **station_args
) -> ShowcaseDiagram:
    """The workspace tour of robot ``name`` (a key of ``SHOWCASES``).

    ``length`` (s) changes the trajectory's length, ``plant_config`` the plant, and
    ``station_args`` override the showcase's station arguments (e.g. ``foot_params``). With
    ``meshcat``, the illustration geometry (the robot, the limb, the patient's body) and the
    station's drawings are published there (Drake's VisualizationConfig, 30 frames/s), the
    showcase's objects and force arrow drawn, and the camera set by ``Station.FrameCamera``.
    """
    check_choice("robot", name, tuple(SHOWCASES))
    spec = SHOWCASES[name]
    length = spec.length if length is None else check_positive("length", length, "s")
    builder = DiagramBuilder()
    station = spec.add_station(builder, plant_config, **{**spec.station_args, **station_args})
    trajectory = spec.trajectory(station, length)
    source = builder.AddNamedSystem(f"{name}_trajectory", TrajectorySource(trajectory, 1))
    for port in spec.desired_state_inputs:
        builder.Connect(source.get_output_port(), station.ports[port])
    if meshcat is not None:
        config = RecordingVisualizationConfig()
        ApplyVisualization(builder, meshcat, config, station.plant, station.scene_graph, station.drawings)
        station.FrameCamera(meshcat)
        if spec.draw is not None:
            spec.draw(meshcat, station)
        if spec.arrow is not None:
            spec.arrow(builder, meshcat, station, config.publish_period)
    return ShowcaseDiagram(builder.Build(), station, trajectory, length)


def RecordShowcase(name: str, path, duration: typing.Optional[float] = None, meshcat=None) -> Path:
    """Simulates the showcase of robot ``name`` for ``duration`` s (default: the whole tour)
    and writes its recording to ``path`` (standalone HTML); the recording is as long as the
    run. A run longer than the tour gets a tour that long (the robot moves to the end)."""
    meshcat = meshcat or MakeMeshcat()
    tour = SHOWCASES[name].length if name in SHOWCASES else None
    if duration is not None:  # a recording holds every frame in memory: at most an hour
        check_in_range("duration", duration, 0.0, MAX_SHOW_DURATION, "s", lo_open=True)
    length = duration if duration is not None and tour is not None and duration > tour else None
    built = MakeShowcaseDiagram(name, meshcat=meshcat, length=length)
    simulator = Simulator(built.diagram)
    meshcat.StartRecording(set_visualizations_while_recording=False)
    simulator.AdvanceTo(built.length if duration is None else duration)
    meshcat.StopRecording()
    return SaveRecording(meshcat, path)
