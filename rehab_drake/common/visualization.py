"""The one visualisation entry point: Drake's own ``Meshcat``, recordings saved as standalone
HTML files.

``MakeMeshcat`` starts a quiet server, ``ApplyVisualization`` adds the scene's visualizers
from a Drake ``VisualizationConfig`` (and any drawings of the scene's own), ``FrameCamera``
frames the robot and its limb (the one camera rule: ``SceneBounds`` of their geometry seen
from a fixed direction), ``SetCamera`` points the camera by hand, ``SaveRecording`` writes the
recording, ``ForceArrow`` draws a force with its scale stated in the scene (a legend object),
and ``StretchedLine`` draws a segment between two points of the plant (e.g. an elastic band).
"""

import logging
import math
import typing
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Meshcat, Rgba, Role, Sphere
from pydrake.lcm import DrakeLcmParams
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem
from pydrake.systems.lcm import ApplyLcmBusConfig
from pydrake.visualization import ApplyVisualizationConfig, VisualizationConfig

from rehab_drake.common.validation import check_in_range, check_positive, check_vector


def MakeMeshcat() -> Meshcat:
    """A Meshcat server for recording headless (no browser needed).

    Drake's "Meshcat listening for connections" message is silenced: the recordings here are
    saved as files (``SaveRecording``), nothing is shown live.
    """
    with _QuietDrake():
        return Meshcat()


class _QuietDrake:
    """Drake's INFO messages off inside the block (its WARNINGs still show)."""

    def __enter__(self):
        self._logger = logging.getLogger("drake")
        self._level = self._logger.level
        self._logger.setLevel(logging.WARNING)

    def __exit__(self, *exc):
        self._logger.setLevel(self._level)
        return False


def ApplyVisualization(
    builder, meshcat: Meshcat, config: VisualizationConfig, plant, scene_graph, drawings=()
) -> None:
    """Adds the visualizers of ``config`` (Drake's ``ApplyVisualizationConfig``) drawing the
    ``scene_graph`` of ``plant`` into ``meshcat``, and each of ``drawings``: callables
    ``drawing(builder, meshcat, publish_period)`` that add what SceneGraph does not hold
    (e.g. a station's ``Station.drawings``: a band that stretches, an arm that follows a
    handle), drawn at ``config.publish_period``.

    Drake also adds an LCM publisher for its desktop visualizer; here it publishes into an
    in-process bus (``memq://``, made with ``ApplyLcmBusConfig`` so the diagram owns it),
    so nothing leaves the process and no network is needed.
    """
    with _QuietDrake():  # "LCM bus 'default' created for URL memq://"
        buses = ApplyLcmBusConfig({config.lcm_bus: DrakeLcmParams(lcm_url="memq://")}, builder)
    ApplyVisualizationConfig(
        config, builder, lcm_buses=buses, plant=plant, scene_graph=scene_graph, meshcat=meshcat
    )
    for drawing in drawings:
        drawing(builder, meshcat, config.publish_period)


def SetCamera(meshcat: Meshcat, p_WCamera, p_WTarget) -> None:
    """Points the default camera from ``p_WCamera`` at ``p_WTarget`` (world frame, m)."""
    meshcat.SetCameraPose(np.asarray(p_WCamera, float), np.asarray(p_WTarget, float))


def _ShapeHalfExtents(shape) -> typing.Optional[np.ndarray]:
    """Half extents of a shape's box in its own frame, or None (a half space)."""
    if isinstance(shape, Box):
        return 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
    if isinstance(shape, Sphere):
        return np.full(3, shape.radius())
    if isinstance(shape, Cylinder):
        return np.array([shape.radius(), shape.radius(), 0.5 * shape.length()])
    if isinstance(shape, Capsule):
        return np.array([shape.radius(), shape.radius(), 0.5 * shape.length() + shape.radius()])
    if isinstance(shape, Ellipsoid):
        return np.array([shape.a(), shape.b(), shape.c()])
    if isinstance(shape, (Mesh, Convex)):
        vertices = np.array([v for v in (shape.GetConvexHull().vertices())])
        return np.abs(vertices).max(axis=0)
    return None


def SceneBounds(
    plant, scene_graph, model_instances=None, context=None
) -> typing.Tuple[np.ndarray, np.ndarray]:
    """The world box (lo, hi), m, holding the illustration geometry of the bodies of
    ``model_instances`` (default: all, the world body's too) at ``context`` (default: the
    plant's default context). Each shape counts by the box around it in its own frame."""
    context = context or plant.CreateDefaultContext()
    inspector = scene_graph.model_inspector()
    wanted = None if model_instances is None else {int(m) for m in model_instances}
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for geometry_id in inspector.GetAllGeometryIds(Role.kIllustration):
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
        if body is None or (wanted is not None and int(body.model_instance()) not in wanted):
            continue
        half = _ShapeHalfExtents(inspector.GetShape(geometry_id))
        if half is None:
            continue
        X_WG = plant.EvalBodyPoseInWorld(context, body) @ inspector.GetPoseInFrame(geometry_id)
        extent = np.abs(X_WG.rotation().matrix()) @ half
        lo = np.minimum(lo, X_WG.translation() - extent)
        hi = np.maximum(hi, X_WG.translation() + extent)
    if not np.all(np.isfinite(lo)):
        raise ValueError("no illustration geometry to frame")
    return lo, hi


#: The vertical field of view of meshcat's default camera, deg.
MESHCAT_FOV_DEG = 75.0


def CameraPoseFraming(
    lo, hi, view_direction, fov_deg: float = MESHCAT_FOV_DEG, aspect: float = 1.5, margin: float = 1.0
) -> typing.Tuple[np.ndarray, np.ndarray]:
    """(p_WCamera, p_WTarget): the camera that sees the world box (lo, hi) whole.

    The camera looks at the box's centre from ``view_direction`` (world, from the target
    toward the camera; z is up), as close as lets every corner of the box fall inside the
    vertical field of view ``fov_deg`` and the horizontal one of a window ``aspect`` times
    as wide as high, with ``margin`` to spare."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    v = np.asarray(view_direction, float)
    check_positive("|view_direction|", float(np.linalg.norm(v)))
    v = v / np.linalg.norm(v)
    forward = -v
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-6:
        raise ValueError(f"view_direction must not be vertical, got {view_direction}")
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_v = math.tan(math.radians(check_in_range("fov_deg", fov_deg, 1.0, 170.0)) / 2)
    tan_h = tan_v * check_positive("aspect", aspect)
    target = 0.5 * (lo + hi)
    distance = 0.0
    for corner in np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T:
        p = corner - target
        depth = float(p @ forward)
        distance = max(distance, abs(p @ right) / tan_h - depth, abs(p @ up) / tan_v - depth)
    distance *= check_positive("margin", margin)
    return target + distance * v, target


def FrameCamera(meshcat: Meshcat, lo, hi, view_direction, **kwargs) -> typing.Tuple[np.ndarray, np.ndarray]:
    """Sets meshcat's camera so the world box (lo, hi) fills the view from
    ``view_direction`` (``CameraPoseFraming``; its keyword arguments in ``kwargs``).
    Returns (p_WCamera, p_WTarget)."""
    p_WCamera, p_WTarget = CameraPoseFraming(lo, hi, view_direction, **kwargs)
    SetCamera(meshcat, p_WCamera, p_WTarget)
    return p_WCamera, p_WTarget


def SaveRecording(meshcat: Meshcat, path) -> Path:
    """Publishes the recording of ``meshcat`` and writes it as one standalone HTML file.

    The file embeds all scripts and the animation, so it opens offline in a browser.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meshcat.PublishRecording()
    path.write_text(meshcat.StaticHtml(), encoding="utf-8")
    return path


def ForceLegendPath(scale: float, label: str = "force arrow") -> str:
    """The meshcat path of a force arrow's legend: ``/legend/<label> <1/scale> N per m``."""
    return f"/legend/{label} {1.0 / scale:g} N per m"


class ForceArrow(LeafSystem):
    """Draws a force as an arrow in Meshcat (live and into a recording), its scale stated in
    the scene.

    .. pydrake_system::

        name: ForceArrow
        input_ports:
        - wrench (with weld_joint) or force (without)
        - body_poses
        output_ports: []

    With ``weld_joint``, ``wrench`` is a ForceTorqueSensor's output (SpatialForce order,
    expressed in the weld's child frame Jc: the force the load applies to the robot);
    without, ``force`` is a world-frame force of ``force_size`` (2: x, y; or 3) components,
    e.g. a user's force on a handle. ``body_poses`` are the plant's body poses. Every
    ``publish_period`` an arrow along the force, ``scale`` metres per newton, is drawn with
    its head at ``anchor_frame``'s origin (where the limb pushes, e.g. the strap at the
    ankle) shifted by ``offset_W`` (world frame, so that the arrow stands beside the limb
    instead of inside it), at ``path``; with a recording started, every frame is recorded at
    the context's time.

    The scale is stated in the scene: a legend bar as long as ``legend_force`` newtons
    (default 10 N), at ``ForceLegendPath(scale, label)`` (e.g. ``/legend/force arrow 100 N
    per m``, the name the meshcat controls list), lying along world x ``legend_offset_W``
    from the arrow's head at the default pose.

    Args:
        meshcat: where to draw.
        plant: the finalized plant.
        weld_joint: the sensor's weld joint (its child frame expresses the wrench), or None.
        anchor_frame: a frame of the plant where the arrow's head sits.
        publish_period: s between frames.
        scale: arrow length per newton, m/N.
        offset_W: shift of the arrow's head from the anchor, world frame, m.
        path: the Meshcat path.
        force_size: length of ``force`` without ``weld_joint``, 2 or 3.
        label: the legend's name.
        legend_force: the legend bar's force, N.
        legend_offset_W: the legend bar's centre from the arrow's head at the default pose.
    """

    def __init__(
        self,
        meshcat,
        plant,
        weld_joint,
        anchor_frame,
        publish_period: float = 1 / 30,
        scale: float = 0.01,
        offset_W=(0.0, 0.0, 0.0),
        path: str = "/force_arrow",
        force_size: int = 3,
        label: str = "force arrow",
        legend_force: float = 10.0,
        legend_offset_W=(0.0, 0.0, 0.15),
    ):
        super().__init__()
        check_positive("publish_period", publish_period, "s")
        check_positive("scale", scale, "m/N")
        check_positive("legend_force", legend_force, "N")
        self._meshcat = meshcat
        self._path = path
        self._scale = scale
        self._weld = weld_joint is not None
        if self._weld:
            frame = weld_joint.frame_on_child()
            self._jc_body = int(frame.body().index())
            self._X_BJc = frame.GetFixedPoseInBodyFrame()
            self._force = self.DeclareVectorInputPort("wrench", 6)
        else:
            if force_size not in (2, 3):
                raise ValueError(f"force_size must be 2 or 3, got {force_size}")
            self._force = self.DeclareVectorInputPort("force", force_size)
        self._anchor_body = int(anchor_frame.body().index())
        self._X_BA = anchor_frame.GetFixedPoseInBodyFrame()
        self._offset_W = np.asarray(check_vector("offset_W", offset_W, 3, unit="m"), float)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        color = Rgba(0.9, 0.15, 0.1, 1.0)
        meshcat.SetObject(f"{path}/shaft", Cylinder(0.008, 1.0), color)
        meshcat.SetObject(f"{path}/head", Sphere(0.018), color)
        self.legend_path = ForceLegendPath(scale, label)
        p_legend = (
            anchor_frame.CalcPoseInWorld(plant.CreateDefaultContext()).translation()
            + self._offset_W
            + np.asarray(check_vector("legend_offset_W", legend_offset_W, 3, unit="m"), float)
        )
        meshcat.SetObject(self.legend_path, Cylinder(0.006, legend_force * scale), color)
        meshcat.SetTransform(
            self.legend_path, RigidTransform(RotationMatrix.MakeYRotation(np.pi / 2), p_legend)
        )
        self.DeclareInitializationPublishEvent(self._draw)
        self.DeclareForcedPublishEvent(self._draw)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._draw)

    def _draw(self, context):
        poses = self._poses.Eval(context)
        if self._weld:
            R_WJc = (poses[self._jc_body] @ self._X_BJc).rotation()
            f_W = R_WJc @ self._force.Eval(context)[3:]
        else:
            f_W = np.zeros(3)
            value = self._force.Eval(context)
            f_W[: len(value)] = value
        magnitude = float(np.linalg.norm(f_W))
        length = max(magnitude * self._scale, 1e-4)
        z = f_W / magnitude if magnitude > 1e-9 else np.array([0.0, 0.0, -1.0])
        R = RotationMatrix.MakeFromOneVector(z, 2)  # +z along the force
        p_tip = (poses[self._anchor_body] @ self._X_BA).translation() + self._offset_W
        t = context.get_time()
        mc, path = self._meshcat, self._path
        mc.SetTransform(path, RigidTransform(R, p_tip - length * z), time_in_recording=t)
        mc.SetProperty(f"{path}/shaft", "scale", [1.0, 1.0, length], t)
        mc.SetTransform(f"{path}/shaft", RigidTransform([0, 0, 0.5 * length]), time_in_recording=t)
        mc.SetTransform(f"{path}/head", RigidTransform([0, 0, length]), time_in_recording=t)


class StretchedLine(LeafSystem):
    """Draws a straight segment in Meshcat from a point fixed on one body to a point fixed on
    another (e.g. an elastic band from its anchor to a handle), stretched every frame.

    .. pydrake_system::

        name: StretchedLine
        input_ports:
        - body_poses
        output_ports: []

    The segment is a thin cylinder at ``path`` (1 m long, scaled along its axis to the
    points' distance), drawn at initialization, on a forced publish and every
    ``publish_period``; with a recording started, each frame is recorded at the context's
    time.

    Args:
        meshcat: where to draw.
        plant: the finalized plant.
        frame_A, p_AP: the first point, P, fixed in frame A (e.g. the world frame).
        frame_B, p_BQ: the second point, Q, fixed in frame B.
        path: the Meshcat path.
        radius: the segment's radius, m.
        rgba: its colour.
        publish_period: s between frames.
    """

    def __init__(
        self,
        meshcat,
        plant,
        frame_A,
        p_AP,
        frame_B,
        p_BQ,
        path: str,
        radius: float = 0.004,
        rgba: Rgba = Rgba(0.85, 0.1, 0.1, 1.0),
        publish_period: float = 1 / 30,
    ):
        super().__init__()
        check_positive("radius", radius, "m")
        check_positive("publish_period", publish_period, "s")
        self._meshcat = meshcat
        self._path = path
        self._ends = []
        for frame, p in ((frame_A, p_AP), (frame_B, p_BQ)):
            X_BF = frame.GetFixedPoseInBodyFrame()
            p_BP = X_BF @ np.asarray(check_vector("point", p, 3, unit="m"), float)
            self._ends.append((int(frame.body().index()), p_BP))
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        meshcat.SetObject(path, Cylinder(radius, 1.0), rgba)
        self.DeclareInitializationPublishEvent(self._draw)
        self.DeclareForcedPublishEvent(self._draw)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._draw)

    def Points(self, context) -> typing.Tuple[np.ndarray, np.ndarray]:
        """The two ends (P, Q), world frame, m."""
        poses = self._poses.Eval(context)
        return tuple(poses[body] @ p for body, p in self._ends)

    def _draw(self, context):
        p_WP, p_WQ = self.Points(context)
        d = p_WQ - p_WP
        length = max(float(np.linalg.norm(d)), 1e-6)
        X = RigidTransform(
            RotationMatrix.MakeFromOneVector(d if length > 1e-6 else [0, 0, 1.0], 2), 0.5 * (p_WP + p_WQ)
        )
        t = context.get_time()
        self._meshcat.SetTransform(self._path, X, time_in_recording=t)
        self._meshcat.SetProperty(self._path, "scale", [1.0, 1.0, length], t)


def AddForceArrow(builder, meshcat, plant, force, weld_joint, anchor_frame, **kwargs):
    """Adds a ``ForceArrow`` named "force_arrow" drawing the output port ``force`` (a
    sensor's wrench, or a planar force with ``force_size=2``) at ``anchor_frame``, wired
    to it and to the plant's body poses; ``kwargs`` go to ForceArrow. Returns it."""
    arrow = builder.AddNamedSystem(
        "force_arrow", ForceArrow(meshcat, plant, weld_joint, anchor_frame, **kwargs)
    )
    builder.Connect(force, arrow.get_input_port(0))
    builder.Connect(plant.get_body_poses_output_port(), arrow.GetInputPort("body_poses"))
    return arrow


def RecordingVisualizationConfig() -> "VisualizationConfig":
    """The experiments' and showcases' VisualizationConfig: frames at 30 per second, the
    illustration geometry only (no proximity, contact or inertia drawings)."""
    from pydrake.visualization import VisualizationConfig

    return VisualizationConfig(
        publish_period=1 / 30, publish_proximity=False, publish_contacts=False, publish_inertia=False
    )
