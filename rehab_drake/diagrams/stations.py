"""One builder per robot, each adding the robot, its patient's limb and (optionally) its
force/torque sensor to a DiagramBuilder and returning the same ``Station`` shape.

===================  =========================  =====================================
builder              limb (``Station.limb``)    limb systems (``Station.limb_systems``)
===================  =========================  =====================================
AddLowerLimbPr4Station  the leg (LegHandles)    "passive_torques" (impaired leg only)
AddAnkle3PrsStation  the foot (FootHandles)     "passive_ankle_torque"
AddEtsMarseStation   the elastic band           "user_intent" (with ``user_intent``)
AddHmanStation       None                       "human_force", "disturbance"
===================  =========================  =====================================

Every station holds the patient's seated body where the limb attaches, as visual geometry
only (``limbs.patient_body``: the world body's ``patient_body::<part>``, placed from the
limb's own parameters), and the scene's moving drawings (``Station.drawings``, e.g. the
elastic band that stretches, H-MAN's arm following the handle) for ``ApplyVisualization``;
``Station.FrameCamera`` is the one camera rule of experiments and showcases.

Every builder takes Drake's ``MultibodyPlantConfig`` (default: the robot's step of
``models.RECOMMENDED_TIME_STEPS``, a SAP-based approximation), finalizes the plant, and
leaves the robot's desired-state input (the plant's own PD, ``drake:controller_gains``) and
actuation input (feed-forward) for the caller: ``Station.ports`` names them.
"""

import dataclasses as dc
import typing

import numpy as np
from pydrake.geometry import Box, Capsule, Rgba
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import world_model_instance

from rehab_drake.common.validation import check_plant_config
from rehab_drake.common.visualization import FrameCamera, SceneBounds, StretchedLine
from rehab_drake.limbs.arm_band import AddElasticBand, AddUserIntentForce, ElasticBandParams, UserIntentParams
from rehab_drake.limbs.arm_path import (
    AddHmanUser,
    AddHmanUserPrimitives,
    HumanPathForceParams,
    PathDisturbanceParams,
)
from rehab_drake.limbs.foot import AddFoot, AddPassiveAnkleTorque, FootParams
from rehab_drake.limbs.leg import (
    AddLeg,
    AddLegPassiveTorques,
    LegParams,
    LegPosture,
    LegTone,
    SetLegStaticPosture,
    SetLegTone,
)
from rehab_drake.limbs.patient_body import (
    SKIN,
    ArmLengths,
    FootBodyPose,
    HmanShoulder,
    LegBodyHeight,
    LegBodyPose,
    PlanarArmVisual,
    SeatedPatient,
    ShoulderBodyPose,
)
from rehab_drake.models import RECOMMENDED_TIME_STEPS, AddRobot
from rehab_drake.models.ankle_3prs.kinematics import SENSOR_WELD, Ankle3PrsKinematics
from rehab_drake.models.ets_marse.exercises import REST_POSTURE
from rehab_drake.models.ets_marse.kinematics import EtsMarseDimensions, EtsMarseKinematics
from rehab_drake.models.hman.kinematics import HmanKinematics
from rehab_drake.models.lower_limb_pr4.kinematics import (
    ACTUATED_JOINTS,
    ActuatorOrder,
    LowerLimbPr4Kinematics,
    SetLowerLimbPr4DefaultPose,
)
from rehab_drake.systems import (
    AddForceTorqueSensor,
    ForceTorqueSensorParams,
)

#: The discrete solver of each robot's default plant: SAP for the closed chains, Drake's
#: default (lagged) for the serial arms; with no contact all SAP-based ones move alike.
DEFAULT_APPROXIMATIONS = {
    "lower_limb_pr4": "sap",
    "ankle_3prs": "sap",
    "ets_marse": "lagged",
    "hman": "lagged",
}

#: Where each robot's camera looks from (world, from the scene toward the camera): from
#: the patient's right side, a little from the front (the ankle patient faces +y, the
#: others +x).
CAMERA_VIEWS = {
    "lower_limb_pr4": (0.25, -1.9, 0.45),
    "ankle_3prs": (0.85, 0.55, 0.35),
    "ets_marse": (0.75, -0.85, 0.42),
    "hman": (0.45, -1.0, 0.65),
}

#: The body height of the arm robots' users (m): ETS-MARSE's default dimensions are a
#: 1.75 m adult's (docs/ets_marse.md); H-MAN's user is taken alike.
HMAN_USER_HEIGHT = 1.75


@dc.dataclass
class Station:
    """What an ``Add<Robot>Station`` added to the builder.

    Attributes:
        plant, scene_graph: the finalized discrete MultibodyPlant and its SceneGraph.
        robot: the robot's model instance.
        kinematics: the robot's kinematics (LowerLimbPr4Kinematics, Ankle3PrsKinematics,
            EtsMarseKinematics or HmanKinematics).
        limb: the handles of the limb in the plant (LegHandles, FootHandles, the band's
            LinearSpringDamper), or None.
        limb_systems: the limb's systems in the diagram, by name.
        sensor: the ForceTorqueSensor ("ft_sensor"), or None.
        ports: named ports: "desired_state" and "actuation" (the robot's plant inputs),
            "state" (the plant's state), "body_poses", "wrench" (with a sensor), and the
            limb's own (e.g. "disturbance_desired_state" of H-MAN's disturbance).
        name: the robot's name (a key of ``STATION_BUILDERS``).
        body: the patient's seated body (``SeatedPatient``, registered as visual geometry),
            or None.
        drawings: what the scene draws beyond SceneGraph, as ``ApplyVisualization`` takes
            them: ``drawing(builder, meshcat, publish_period)``.
        framed: the model instances the camera frames (the robot, its limb and, with the
            patient's body, the world's geometry).
    """

    plant: object
    scene_graph: object
    robot: object
    kinematics: object
    limb: object = None
    limb_systems: typing.Dict[str, object] = dc.field(default_factory=dict)
    sensor: object = None
    ports: typing.Dict[str, object] = dc.field(default_factory=dict)
    name: str = ""
    body: typing.Optional[SeatedPatient] = None
    drawings: typing.List[typing.Callable] = dc.field(default_factory=list)
    framed: typing.List[object] = dc.field(default_factory=list)

    def SceneBounds(self) -> typing.Tuple[np.ndarray, np.ndarray]:
        """The world box (lo, hi), m, of the illustration geometry of the robot, the limb and
        the patient's body at the plant's default pose."""
        return SceneBounds(self.plant, self.scene_graph, self.framed or [self.robot])

    def FrameCamera(self, meshcat, **kwargs):
        """The one camera rule: meshcat's camera looks at ``SceneBounds`` from the robot's
        ``CAMERA_VIEWS`` direction, as close as shows the whole box (``FrameCamera``'s
        ``kwargs``). Returns (p_WCamera, p_WTarget)."""
        return FrameCamera(meshcat, *self.SceneBounds(), CAMERA_VIEWS[self.name], **kwargs)

    def SetLegTone(self, root_context, tone: LegTone) -> None:
        """Sets one trial's tone of the leg (lower_limb_pr4 stations) in the diagram's
        ``root_context``: its springs and damping in the plant and, for an impaired leg, the
        impairment of its passive-torque system."""
        torques = self.limb_systems.get("passive_torques")
        if torques is not None:
            torques.SetTone(root_context, tone)
        elif getattr(self.limb, "springs", None) is not None:
            SetLegTone(self.plant, self.plant.GetMyMutableContextFromRoot(root_context), self.limb, tone)
        else:
            raise ValueError("SetLegTone needs a station with the leg (AddLowerLimbPr4Station)")


def DefaultPlantConfig(robot: str) -> MultibodyPlantConfig:
    """The plant of robot ``robot``'s experiments: ``RECOMMENDED_TIME_STEPS[robot]`` and
    ``DEFAULT_APPROXIMATIONS[robot]``."""
    return MultibodyPlantConfig(
        time_step=RECOMMENDED_TIME_STEPS[robot], discrete_contact_approximation=DEFAULT_APPROXIMATIONS[robot]
    )


def _AddPlantAndRobot(builder, robot: str, plant_config):
    config = DefaultPlantConfig(robot) if plant_config is None else plant_config
    check_plant_config("plant_config", config)
    plant, scene_graph = AddMultibodyPlant(config, builder)
    return plant, scene_graph, AddRobot(plant, robot)


def _Finish(builder, station: Station, weld: str, sensor_params) -> Station:
    """``station`` (its plant finalized, its limb's ports in) with the robot's named ports
    and, with ``sensor_params``, the sensor at joint ``weld``."""
    plant, robot = station.plant, station.robot
    station.ports.update(
        desired_state=plant.get_desired_state_input_port(robot),
        actuation=plant.get_actuation_input_port(robot),
        state=plant.get_state_output_port(),
        body_poses=plant.get_body_poses_output_port(),
    )
    if not station.framed:
        station.framed = [robot]
    if station.body is not None:  # the patient's body is the world body's geometry
        station.framed.append(world_model_instance())
    if sensor_params is not None:
        joint = plant.GetJointByName(weld, robot)
        station.sensor = AddForceTorqueSensor(builder, plant, joint, sensor_params, "ft_sensor")
        station.ports["wrench"] = station.sensor.GetOutputPort("wrench")
    return station


def _RegisterVisuals(plant, model, visuals) -> None:
    """Visual-only geometry (no mass): (body name or None for the world, X_BG, shape, name)."""
    for body, X_BG, shape, name, color in visuals:
        frame_body = plant.world_body() if body is None else plant.GetBodyByName(body, model)
        plant.RegisterVisualGeometry(frame_body, X_BG, shape, name, color)


def _DefaultPoseInWorld(robot: str, frame: str) -> RigidTransform:
    """The pose of robot ``robot``'s frame ``frame`` at its zero configuration, from a plant
    of its own (the station's plant is not finalized yet when its visuals are added)."""
    plant = MultibodyPlant(RECOMMENDED_TIME_STEPS[robot])
    model = AddRobot(plant, robot)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model, np.zeros(plant.num_positions(model)))
    return plant.GetFrameByName(frame, model).CalcPoseInWorld(context)


def AddLowerLimbPr4Station(
    builder,
    plant_config: typing.Optional[MultibodyPlantConfig] = None,
    leg_params: typing.Optional[LegParams] = LegParams(),
    pose=LowerLimbPr4Kinematics.HOME,
    tone: typing.Optional[LegTone] = None,
    sensor_params: typing.Optional[ForceTorqueSensorParams] = ForceTorqueSensorParams(),
    patient_body: bool = True,
) -> Station:
    """The 3UPS+RPU robot of paper 000 with the seated patient's leg strapped to its boot.

    - the plant (``plant_config``, default ``DefaultPlantConfig("lower_limb_pr4")``: 10 ms,
      SAP) holding ``lower_limb_pr4`` at default ``pose`` [X_m, Z_m, theta, psi];
    - with ``leg_params``: the leg (``AddLeg``: its tone as springs and joint damping in the
      plant), its static posture under ``tone`` (default: the patient's mean tone) as the
      default, so a run starts without a settling transient, and, for an impaired leg,
      ``LegPassiveTorques`` (``limb_systems["passive_torques"]``, the knee's one-sided
      torque) on the plant's applied generalized force; ``Station.SetLegTone`` sets a
      trial's tone in a Context;
    - with ``sensor_params``: the ForceTorqueSensor at the weld ``ft_sensor_weld``;
    - with ``patient_body`` (and the leg): the patient seated on a treatment chair, the
      strapped leg taken as the right one, its hip at ``leg_params.p_WHip()`` and the body
      height its thigh and shank imply (``Station.body``, visual only).

    The desired state ([q1..q4, q1dot..q4dot]: the leg lengths of
    ``LowerLimbPr4Kinematics.inverse``) and the actuation are left for the caller.
    """
    plant, scene_graph, robot = _AddPlantAndRobot(builder, "lower_limb_pr4", plant_config)
    kin = LowerLimbPr4Kinematics()
    SetLowerLimbPr4DefaultPose(plant, robot, pose, kin)
    leg = None
    if leg_params is not None:
        tone = tone or leg_params.trial_tone()
        leg = AddLeg(plant, robot, leg_params, tone=tone)
        for joint, value in zip(leg.joints, LegPosture(leg_params, pose), strict=True):
            joint.set_default_angle(value)
    body = None
    if leg is not None and patient_body:
        height = LegBodyHeight(leg_params.thigh_length, leg_params.shank_length)
        body = SeatedPatient(
            height, LegBodyPose(leg_params.p_WHip(), height), omit=("right_thigh", "right_shank")
        )
        body.Register(plant)
    plant.Finalize()
    if ActuatorOrder(plant, robot) != list(ACTUATED_JOINTS):
        raise RuntimeError(f"unexpected actuator order {ActuatorOrder(plant, robot)}")
    systems = {}
    if leg is not None:
        context = plant.CreateDefaultContext()
        for joint, value in zip(leg.joints, SetLegStaticPosture(plant, context, leg, tone), strict=True):
            joint.set_default_angle(value)
        if leg_params.impaired or tone.riener_edrich:  # the impairment, the nonlinear tone
            systems["passive_torques"] = AddLegPassiveTorques(builder, plant, leg, tone)
    station = Station(plant, scene_graph, robot, kin, limb=leg, limb_systems=systems)
    station.name, station.body = "lower_limb_pr4", body
    station.framed = [robot] + ([leg.model_instance] if leg is not None else [])
    return _Finish(builder, station, "ft_sensor_weld", sensor_params)


def AddAnkle3PrsStation(
    builder,
    plant_config: typing.Optional[MultibodyPlantConfig] = None,
    foot_params: typing.Optional[FootParams] = FootParams(),
    sensor_params: typing.Optional[ForceTorqueSensorParams] = None,
    patient_body: bool = True,
) -> Station:
    """The 3-PRS ankle robot of paper 001 with the patient's foot in its boot.

    The plant (default ``DefaultPlantConfig("ankle_3prs")``: 2 ms, SAP) at the robot's home
    pose; with ``foot_params`` the foot, ankle and shank (``AddFoot``) and the passive ankle
    moments of Table 1 (``limb_systems["passive_ankle_torque"]``, port "ankle_torque"); with
    ``sensor_params`` the ForceTorqueSensor at the weld ``sensor_weld`` under the boot; with
    ``patient_body`` (and the foot) the patient sitting on a chair (paper 001, section 5),
    the thigh horizontal from the supported knee (``foot_knee_anchor``) back to the hip, of
    height ``foot_params.body_height`` (``Station.body``, visual only).
    """
    plant, scene_graph, robot = _AddPlantAndRobot(builder, "ankle_3prs", plant_config)
    foot = AddFoot(plant, robot, foot_params) if foot_params is not None else None
    body = None
    if foot is not None and patient_body:
        knee = plant.GetFrameByName(f"{plant.GetModelInstanceName(foot.model_instance)}_knee_anchor")
        p_WKnee = knee.GetFixedPoseInBodyFrame().translation()
        side = foot_params.side
        X_WP = FootBodyPose(p_WKnee, foot_params.body_height, side)
        body = SeatedPatient(foot_params.body_height, X_WP, omit=(f"{side}_shank",))
        body.Register(plant)
    plant.Finalize()
    systems, ports = {}, {}
    if foot is not None:
        torque = AddPassiveAnkleTorque(builder, plant, foot)
        systems["passive_ankle_torque"] = torque
        ports["ankle_torque"] = torque.GetOutputPort("ankle_torque")
    kin = Ankle3PrsKinematics()
    station = Station(plant, scene_graph, robot, kin, limb=foot, limb_systems=systems, ports=ports)
    station.name, station.body = "ankle_3prs", body
    station.framed = [robot] + ([foot.model_instance] if foot is not None else [])
    return _Finish(builder, station, SENSOR_WELD, sensor_params)


def _ArmVisuals(dims: EtsMarseDimensions):
    """The ETS-MARSE user's upper arm, forearm and hand on the exoskeleton's links (visual
    only)."""
    d3, d5, h = dims.d3, dims.d5, dims.handle_offset
    return (
        ("link_3", RigidTransform([0, 0, -d3 / 2]), Capsule(0.045, d3 - 0.06), "user_upper_arm", SKIN),
        ("link_5", RigidTransform([0, 0, -d5 / 2]), Capsule(0.035, d5 - 0.05), "user_forearm", SKIN),
        ("link_7", RigidTransform([h * 0.6, 0, 0]), Box(0.10, 0.03, 0.085), "user_hand", SKIN),
    )  # fmt: skip


def _BandDrawing(plant, robot, band: ElasticBandParams):
    """The elastic band as a line from its anchor to the grip centre, stretched every frame
    (``StretchedLine`` at ``/elastic_band``)."""

    def draw(builder, meshcat, publish_period):
        line = builder.AddNamedSystem(
            "elastic_band_line",
            StretchedLine(
                meshcat,
                plant,
                plant.world_frame(),
                band.p_WAnchor,
                plant.GetFrameByName("handle_point", robot),
                [0.0, 0.0, 0.0],
                "/elastic_band",
                radius=0.005,
                rgba=Rgba(0.85, 0.1, 0.1, 1.0),
                publish_period=publish_period,
            ),
        )
        builder.Connect(plant.get_body_poses_output_port(), line.GetInputPort("body_poses"))

    return draw


def AddEtsMarseStation(
    builder,
    plant_config: typing.Optional[MultibodyPlantConfig] = None,
    band: typing.Optional[ElasticBandParams] = None,
    user_intent: typing.Optional[UserIntentParams] = None,
    arm_visuals: bool = True,
    posture=REST_POSTURE,
    sensor_params: typing.Optional[ForceTorqueSensorParams] = None,
) -> Station:
    """ETS-MARSE of paper 002 with its user.

    The plant (default ``DefaultPlantConfig("ets_marse")``: 1 ms) with the exoskeleton at
    default joint angles ``posture`` (default REST_POSTURE); with ``band`` the elastic band
    of Section 5.1 (``Station.limb``); with ``user_intent`` the user's force toward a target
    (``limb_systems["user_intent"]``, port "user_force") on the plant's applied spatial
    force; ``arm_visuals`` adds the user's arm and torso as visual geometry only (no mass);
    with ``sensor_params`` the ForceTorqueSensor at the weld ``ft_sensor_weld``.
    """
    plant, scene_graph, robot = _AddPlantAndRobot(builder, "ets_marse", plant_config)
    limb = AddElasticBand(plant, robot, band, scene_graph=scene_graph) if band is not None else None
    body = None
    if arm_visuals:
        dims = EtsMarseDimensions()
        _RegisterVisuals(plant, robot, _ArmVisuals(dims))
        height = float(np.clip(dims.d3 / 0.186, 1.2, 2.2))
        X_W0 = _DefaultPoseInWorld("ets_marse", "link_0")
        body = SeatedPatient(height, ShoulderBodyPose(X_W0.translation(), height), omit=("right_arm",))
        body.Register(plant)
    plant.Finalize()
    plant.SetDefaultPositions(robot, np.asarray(posture, float))
    systems, ports = {}, {}
    if user_intent is not None:
        systems["user_intent"] = AddUserIntentForce(builder, plant, robot, user_intent)
        ports["user_force"] = systems["user_intent"].GetOutputPort("force")
    kin = EtsMarseKinematics(plant, robot)
    station = Station(plant, scene_graph, robot, kin, limb=limb, limb_systems=systems, ports=ports)
    station.name, station.body = "ets_marse", body
    if band is not None:
        station.drawings.append(_BandDrawing(plant, robot, band))
    return _Finish(builder, station, "ft_sensor_weld", sensor_params)


def _ArmDrawing(plant, robot, p_WShoulder):
    """H-MAN's user's arm from the shoulder to the grip centre (``PlanarArmVisual`` at
    ``/patient_body/arm``)."""

    def draw(builder, meshcat, publish_period):
        upper, lower = ArmLengths(HMAN_USER_HEIGHT)
        arm = builder.AddNamedSystem(
            "user_arm_visual",
            PlanarArmVisual(
                meshcat,
                plant,
                plant.GetFrameByName("handle_point", robot),
                p_WShoulder,
                upper,
                lower,
                publish_period=publish_period,
            ),
        )
        builder.Connect(plant.get_body_poses_output_port(), arm.GetInputPort("body_poses"))

    return draw


def AddHmanStation(
    builder,
    plant_config: typing.Optional[MultibodyPlantConfig] = None,
    human: typing.Optional[HumanPathForceParams] = None,
    disturbance: typing.Optional[PathDisturbanceParams] = None,
    hand_visual: bool = True,
    sensor_params: typing.Optional[ForceTorqueSensorParams] = None,
    user_forces: str = "systems",
) -> Station:
    """H-MAN of paper 003 with its user.

    The plant (default ``DefaultPlantConfig("hman")``: 1 ms); with ``human`` the user's
    force of eq. 11 (``limb_systems["human_force"]``, port "human_force") and, with
    ``disturbance`` too, the disturbance of eq. 12 (``limb_systems["disturbance"]``, port
    "disturbance_force"; its input "disturbance_desired_state", the robot's [X_d, Xdot_d],
    is left for the caller), summed into the plant's applied spatial force;
    ``hand_visual`` draws the user (visual only): seated behind the table, the right
    shoulder where the grip reaches the whole circle of eq. 25 (``HmanShoulder``, amplitude
    of ``human``), a 1.75 m adult (``Station.body``), and the upper arm and forearm from the
    shoulder to the handle, following it every frame (``Station.drawings``:
    ``/patient_body/arm``); with ``sensor_params`` the ForceTorqueSensor at the weld
    ``ft_sensor_weld``.

    ``user_forces`` says how the user's forces are built: "systems" (default) the
    ``HumanPathForce`` and ``PathDisturbanceForce`` systems above, applied as spatial forces
    at the grip centre; "primitives" the same laws from Drake's C++ primitives
    (``AddHmanUserPrimitives``: no Python in the loop), not connected to the plant: their sum
    is port "user_force" (2, world x, y), which the caller adds to the generalized force on
    the joints x, y (the plant's applied generalized force input; identity Jacobian), and
    ``limb_systems`` is empty. The sensor (``sensor_params``) needs "systems" (it measures the
    spatial force through the weld).
    """
    if user_forces not in ("systems", "primitives"):
        raise ValueError(f"user_forces must be 'systems' or 'primitives', got {user_forces!r}")
    if user_forces == "primitives" and sensor_params is not None:
        raise ValueError("user_forces='primitives' applies no force at the handle: no sensor with it")
    if human is None and disturbance is not None:
        raise ValueError("disturbance needs the user's force too: pass human=HumanPathForceParams(...)")
    plant, scene_graph, robot = _AddPlantAndRobot(builder, "hman", plant_config)
    body = None
    if hand_visual:
        amplitude = (human or HumanPathForceParams()).amplitude
        p_WCentre = _DefaultPoseInWorld("hman", "handle_point").translation() + [amplitude, 0.0, 0.0]
        p_WShoulder = HmanShoulder(p_WCentre, HMAN_USER_HEIGHT, amplitude)
        body = SeatedPatient(
            HMAN_USER_HEIGHT, ShoulderBodyPose(p_WShoulder, HMAN_USER_HEIGHT), omit=("right_arm",)
        )
        body.Register(plant)
    plant.Finalize()
    systems, ports = {}, {}
    if human is not None and user_forces == "primitives":
        user = AddHmanUserPrimitives(builder, plant, robot, human, disturbance)
        ports.update(human_force=user.human_force, user_force=user.force)
        if disturbance is not None:
            ports["disturbance_force"] = user.disturbance_force
            ports["disturbance_desired_state"] = user.disturbance_desired_state
    elif human is not None:
        human_force, dist = AddHmanUser(builder, plant, robot, human, disturbance)
        systems["human_force"] = human_force
        ports["human_force"] = human_force.GetOutputPort("force")
        if dist is not None:
            systems["disturbance"] = dist
            ports["disturbance_force"] = dist.GetOutputPort("force")
            ports["disturbance_desired_state"] = dist.GetInputPort("desired_state")
    kin = HmanKinematics(plant, robot)
    station = Station(plant, scene_graph, robot, kin, limb_systems=systems, ports=ports)
    station.name, station.body = "hman", body
    if body is not None:
        station.drawings.append(_ArmDrawing(plant, robot, body.p_WShoulder("right")))
    return _Finish(builder, station, "ft_sensor_weld", sensor_params)


#: The builder of each robot's station, by the name ``models.AddRobot`` takes.
STATION_BUILDERS = {
    "lower_limb_pr4": AddLowerLimbPr4Station,
    "ankle_3prs": AddAnkle3PrsStation,
    "ets_marse": AddEtsMarseStation,
    "hman": AddHmanStation,
}

__all__ = [
    "CAMERA_VIEWS",
    "DEFAULT_APPROXIMATIONS",
    "STATION_BUILDERS",
    "AddAnkle3PrsStation",
    "AddEtsMarseStation",
    "AddHmanStation",
    "AddLowerLimbPr4Station",
    "DefaultPlantConfig",
    "Station",
]


def AddStationScene(
    builder,
    meshcat,
    station: Station,
    config,
    supervisor=None,
    light_position=None,
    light_radius: float = 0.025,
    drawings=(),
) -> None:
    """A station's meshcat scene (every experiment's): the robot, the limb, the seated
    patient and the station's moving drawings (``ApplyVisualization`` with ``config``, a
    VisualizationConfig), each callable of ``drawings`` (``drawing(builder, meshcat)``: an
    experiment's own, e.g. a force arrow, a wall), the ``supervisor``'s light at
    ``light_position`` when there is a supervisor, and the camera framing the station."""
    from rehab_drake.common.visualization import ApplyVisualization
    from rehab_drake.systems import AddSafetyStatusDisplay

    ApplyVisualization(builder, meshcat, config, station.plant, station.scene_graph, station.drawings)
    for drawing in drawings:
        drawing(builder, meshcat)
    if supervisor is not None:
        AddSafetyStatusDisplay(
            builder, meshcat, supervisor, light_position, config.publish_period, radius=light_radius
        )
    station.FrameCamera(meshcat)


def AddSensorForceArrow(builder, meshcat, station: Station, publish_period: float) -> None:
    """Draws the leg's force on the 3UPS+RPU boot's sensor as an arrow at the strap (beside
    the leg, its scale in the legend): the knee experiment's and the showcase's."""
    from rehab_drake.common.visualization import AddForceArrow

    plant = station.plant
    AddForceArrow(
        builder,
        meshcat,
        plant,
        station.ports["wrench"],
        plant.GetJointByName("ft_sensor_weld", station.robot),
        plant.GetFrameByName("boot_strap", station.robot),
        publish_period=publish_period,
        offset_W=(0.0, -0.12, 0.0),
    )
