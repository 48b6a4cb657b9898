"""The patient's foot and ankle for paper 001: the foot in the boot of the 3-PRS.

Model (choices where paper 001 says nothing, all tested in tests/test_foot.py):

- The foot is welded in the boot (``foot_in_boot``, at the robot's ``foot_seat`` frame on the
  insole), so the tree runs robot -> boot -> foot -> ankle -> shank: the ankle joints hang the
  shank on the foot and add no loop constraint. The ankle centre lies ``ankle_height`` above
  the insole, on the platform's axis; the foot points along the robot's +y.
- Ankle: ``ankle_inversion`` (subtalar, inversion + / eversion -, about the foot's long axis y)
  between foot and talus, and ``ankle_dorsiflexion`` (talocrural, dorsiflexion + /
  plantarflexion -, about the medio-lateral axis x) between talus and shank. Both axes pass
  through the ankle centre (a simplification of the oblique subtalar axis). Signs follow
  paper 001 Table 1: +gamma dorsiflexion, +beta inversion for a right foot; for a left foot
  the inversion axis is mirrored, so positive ``ankle_inversion`` is still inversion.
- Passive ankle moments (Table 1): for each joint, tau(theta) = -a f(theta / theta_pos)
  + b f(-theta / theta_neg) with f(u) = (exp(k u) - 1) / (exp(k) - 1) (continued linearly,
  C1, beyond u = 1.25 so the stiffness stays bounded), tau(0) = 0, and a, b chosen so that the
  moment at the range limits equals the maximum passive moments of Table 1: -M_DF at the
  dorsiflexion limit, +M_PF at the plantarflexion limit, -M_INV, +M_EV. The default ranges
  are the middle of Table 1's ranges (DF 25.05 deg, PF 41.675 deg, INV 18.25 deg,
  EV 13.5 deg), the moments Table 1's means (34.1, 48.1, 33.1, 40.1 Nm); ``shape`` k = 5.
- Injured ankle (``injured=True``): every range is ``injured_range_fraction`` (0.5) of the
  healthy one and the same maximum moments are reached at the reduced limits, so the moment
  rises steeply (exponentially, k per reduced range) beyond the reduced range.
- The shank's knee end is held by the seated patient's thigh: a LinearBushingRollPitchYaw
  between a world frame and the knee (stiffness ``knee_*``) that carries
  ``knee_weight_share`` of the shank's weight at the home pose (a pre-load), so the boot
  carries the foot, the rest of the shank and its own weight. Its vertical stiffness is the
  leg's resistance to heave (paper 001 Fig. 8).
- Anthropometry: Winter, Biomechanics and Motor Control of Human Movement (4th ed., 2009),
  Table 4.1 segment fractions of body mass (foot 0.0145, shank 0.0465) and segment lengths
  (foot length 0.152 H, ankle height 0.039 H, shank 0.246 H); the foot's centre of mass is
  ``foot_com_forward`` ahead of and ``foot_com_down`` below the ankle (choice).
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    LinearBushingRollPitchYaw,
    RevoluteJoint,
    SpatialInertia,
    UnitInertia,
    WeldJoint,
)
from pydrake.systems.framework import LeafSystem

#: Table 1 of paper 001: ROM ranges (deg) and maximum passive moments (Nm, means).
TABLE1_ROM_DEG = {
    "dorsiflexion": (20.3, 29.8),
    "plantarflexion": (37.6, 45.75),
    "inversion": (14.5, 22.0),
    "eversion": (10.0, 17.0),
}
TABLE1_MAX_MOMENT = {
    "dorsiflexion": 34.1,
    "plantarflexion": 48.1,
    "inversion": 33.1,
    "eversion": 40.1,
}
_LINEAR_BEYOND = 1.25  # f is continued linearly beyond 1.25 times the range


def _mid(name):
    lo, hi = TABLE1_ROM_DEG[name]
    return math.radians(0.5 * (lo + hi))


@dc.dataclass(frozen=True)
class FootParams:
    """The patient's foot and ankle (healthy or injured). Defaults: paper 001 Table 1 and a
    75 kg, 1.75 m adult (Winter 2009). Angles in rad, moments in Nm.

    Attributes:
        side: "right" or "left" foot.
        body_mass, body_height: of the patient (kg, m).
        dorsiflexion_range, plantarflexion_range, inversion_range, eversion_range: healthy
            ranges of motion (rad, positive), default the middle of Table 1's ranges.
        dorsiflexion_moment, plantarflexion_moment, inversion_moment, eversion_moment:
            passive moments at the range limits (Nm), Table 1's means.
        shape: exponent k of the moment-angle curves over each range (> 0).
        injured: use the reduced ranges of an injured ankle.
        injured_range_fraction: fraction of each healthy range left to the injured ankle.
        ankle_damping: viscous damping of each ankle joint (Nm s/rad).
        foot_com_forward, foot_com_down: foot centre of mass from the ankle (m).
        knee_weight_share: share of the shank's weight the thigh carries at home, in [0, 1].
        knee_vertical_stiffness, knee_horizontal_stiffness: knee support (N/m).
        knee_torsion_stiffness: knee support about x, y, z (Nm/rad).
        knee_force_damping (N s/m), knee_torque_damping (Nm s/rad): of the knee support.
    """

    side: str = "right"
    body_mass: float = 75.0
    body_height: float = 1.75
    dorsiflexion_range: float = _mid("dorsiflexion")
    plantarflexion_range: float = _mid("plantarflexion")
    inversion_range: float = _mid("inversion")
    eversion_range: float = _mid("eversion")
    dorsiflexion_moment: float = TABLE1_MAX_MOMENT["dorsiflexion"]
    plantarflexion_moment: float = TABLE1_MAX_MOMENT["plantarflexion"]
    inversion_moment: float = TABLE1_MAX_MOMENT["inversion"]
    eversion_moment: float = TABLE1_MAX_MOMENT["eversion"]
    shape: float = 5.0
    injured: bool = False
    injured_range_fraction: float = 0.5
    ankle_damping: float = 0.5
    foot_com_forward: float = 0.05
    foot_com_down: float = 0.03
    knee_weight_share: float = 0.5
    knee_vertical_stiffness: float = 500.0
    knee_horizontal_stiffness: float = 3000.0
    knee_torsion_stiffness: float = 5.0
    knee_force_damping: float = 100.0
    knee_torque_damping: float = 0.5

    def __post_init__(self):
        if self.side not in ("right", "left"):
            raise ValueError(f"side must be 'right' or 'left', got {self.side!r}")
        checks = {
            "body_mass": (20.0, 200.0),
            "body_height": (1.2, 2.2),
            "dorsiflexion_range": (0.0, math.pi / 2),
            "plantarflexion_range": (0.0, math.pi / 2),
            "inversion_range": (0.0, math.pi / 2),
            "eversion_range": (0.0, math.pi / 2),
            "dorsiflexion_moment": (0.0, 200.0),
            "plantarflexion_moment": (0.0, 200.0),
            "inversion_moment": (0.0, 200.0),
            "eversion_moment": (0.0, 200.0),
            "shape": (0.0, 20.0),
            "injured_range_fraction": (0.0, 1.0),
        }
        for name, (lo, hi) in checks.items():
            v = getattr(self, name)
            if not (np.isfinite(v) and lo < v <= hi):
                raise ValueError(f"{name} must be in ({lo}, {hi}], got {v}")
        for name in (
            "ankle_damping",
            "knee_vertical_stiffness",
            "knee_horizontal_stiffness",
            "knee_torsion_stiffness",
            "knee_force_damping",
            "knee_torque_damping",
            "foot_com_down",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        if not (np.isfinite(self.foot_com_forward) and abs(self.foot_com_forward) < 0.15):
            raise ValueError(f"foot_com_forward must be in (-0.15, 0.15) m, got {self.foot_com_forward}")
        if not 0.0 <= self.knee_weight_share <= 1.0:
            raise ValueError(f"knee_weight_share must be in [0, 1], got {self.knee_weight_share}")
        if self.knee_weight_share > 0 and not self.knee_vertical_stiffness > 0:
            raise ValueError(
                "knee_vertical_stiffness must be > 0 when knee_weight_share > 0, "
                f"got {self.knee_vertical_stiffness}"
            )
        if not isinstance(self.injured, bool):
            raise ValueError(f"injured must be a bool, got {self.injured!r}")

    # Anthropometry (Winter 2009, Table 4.1).
    @property
    def foot_mass(self) -> float:
        return 0.0145 * self.body_mass

    @property
    def shank_mass(self) -> float:
        return 0.0465 * self.body_mass

    @property
    def foot_length(self) -> float:
        return 0.152 * self.body_height

    @property
    def ankle_height(self) -> float:
        return 0.039 * self.body_height

    @property
    def shank_length(self) -> float:
        return 0.246 * self.body_height

    @property
    def shank_com_from_ankle(self) -> float:
        """Shank centre of mass from the ankle: 0.567 of its length (Winter: 0.433 from knee)."""
        return 0.567 * self.shank_length

    def ranges(self) -> dict:
        """The ranges in use (rad): reduced by injured_range_fraction when injured."""
        f = self.injured_range_fraction if self.injured else 1.0
        return {
            "dorsiflexion": f * self.dorsiflexion_range,
            "plantarflexion": f * self.plantarflexion_range,
            "inversion": f * self.inversion_range,
            "eversion": f * self.eversion_range,
        }

    def with_injury(self, injured: bool = True) -> "FootParams":
        return dc.replace(self, injured=injured)


def _f(u, k):
    """(exp(k u) - 1) / (exp(k) - 1), continued linearly (C1) beyond u = _LINEAR_BEYOND."""
    u = np.asarray(u, float)
    den = math.expm1(k)
    uc = np.minimum(u, _LINEAR_BEYOND)
    val = np.expm1(k * uc) / den
    slope = k * math.exp(k * _LINEAR_BEYOND) / den
    return np.where(u > _LINEAR_BEYOND, val + slope * (u - _LINEAR_BEYOND), val)


class PassiveMomentCurve:
    """One ankle joint's passive moment-angle curve: tau(0) = 0, tau(pos_range) = -pos_moment,
    tau(-neg_range) = +neg_moment, exponential with exponent ``shape`` per range."""

    def __init__(self, pos_range, neg_range, pos_moment, neg_moment, shape):
        self.pos_range, self.neg_range = pos_range, neg_range
        self.shape = shape
        # tau(theta) = -a f(theta/pos) + b f(-theta/neg); two linear conditions on a, b.
        A = np.array(
            [
                [-1.0, float(_f(-pos_range / neg_range, shape))],
                [-float(_f(-neg_range / pos_range, shape)), 1.0],
            ]
        )
        self.a, self.b = np.linalg.solve(A, np.array([-pos_moment, neg_moment]))

    def __call__(self, theta):
        k = self.shape
        return -self.a * _f(theta / self.pos_range, k) + self.b * _f(-theta / self.neg_range, k)

    def slope(self, theta):
        """d tau / d theta (Nm/rad)."""
        k = self.shape

        def df(u):
            den = math.expm1(k)
            return np.where(
                u > _LINEAR_BEYOND,
                k * math.exp(k * _LINEAR_BEYOND) / den,
                k * np.exp(k * np.minimum(u, _LINEAR_BEYOND)) / den,
            )

        theta = np.asarray(theta, float)
        return (
            -self.a * df(theta / self.pos_range) / self.pos_range
            - self.b * df(-theta / self.neg_range) / self.neg_range
        )


def AnkleMomentCurves(params: FootParams):
    """(dorsiflexion curve, inversion curve) of ``params`` (healthy or injured ranges)."""
    r = params.ranges()
    df = PassiveMomentCurve(
        r["dorsiflexion"],
        r["plantarflexion"],
        params.dorsiflexion_moment,
        params.plantarflexion_moment,
        params.shape,
    )
    inv = PassiveMomentCurve(
        r["inversion"], r["eversion"], params.inversion_moment, params.eversion_moment, params.shape
    )
    return df, inv


@dc.dataclass(frozen=True)
class FootHandles:
    """What AddFoot added to the plant."""

    model_instance: object
    foot: object
    talus: object
    shank: object
    foot_weld: object
    dorsiflexion: object
    inversion: object
    knee_support: object
    params: FootParams


def AddFoot(
    plant,
    robot_instance,
    params: FootParams = FootParams(),
    seat_frame_name: str = "foot_seat",
    name: str = "foot",
) -> FootHandles:
    """Adds the foot, ankle and shank to ``plant`` (before Finalize), the foot welded in the
    boot of the robot ``robot_instance`` at its frame ``seat_frame_name``.

    The robot's bodies must be at their home pose in the plant's default configuration
    (true for ankle_3prs), since the knee support is anchored in the world there.
    Returns FootHandles. Connect the passive ankle torques with AddPassiveAnkleTorque.
    """
    if plant.is_finalized():
        raise ValueError("AddFoot needs a plant that is not finalized yet")
    p = params
    instance = plant.AddModelInstance(name)
    seat = plant.GetFrameByName(seat_frame_name, robot_instance)
    # Foot: a box-like segment; centre of mass ahead of and below the ankle.
    h = p.ankle_height
    L = p.foot_length
    com = np.array([0.0, p.foot_com_forward, h - p.foot_com_down])  # in the foot frame (insole)
    foot = plant.AddRigidBody(
        "foot",
        instance,
        SpatialInertia(p.foot_mass, com, UnitInertia.SolidBox(0.09, L, 0.06).ShiftFromCenterOfMass(-com)),
    )
    talus = plant.AddRigidBody("talus", instance, SpatialInertia.SolidSphereWithMass(0.05, 0.02))
    lc = p.shank_com_from_ankle
    shank = plant.AddRigidBody(
        "shank",
        instance,
        SpatialInertia(
            p.shank_mass,
            np.array([0.0, 0.0, lc]),
            UnitInertia.SolidCylinder(0.045, p.shank_length, np.array([0, 0, 1.0])).ShiftFromCenterOfMass(
                -np.array([0.0, 0.0, lc])
            ),
        ),
    )
    foot_weld = plant.AddJoint(WeldJoint("foot_in_boot", seat, foot.body_frame(), RigidTransform()))
    # Ankle frames at the ankle centre, aligned with the robot's home axes.
    X_FA = RigidTransform(np.array([0.0, 0.0, h]))
    ankle_on_foot = plant.AddFrame(FixedOffsetFrame("ankle_on_foot", foot.body_frame(), X_FA))
    inv_axis = np.array([0.0, -1.0, 0.0]) if p.side == "right" else np.array([0.0, 1.0, 0.0])
    inversion = plant.AddJoint(
        RevoluteJoint("ankle_inversion", ankle_on_foot, talus.body_frame(), inv_axis, p.ankle_damping)
    )
    dorsiflexion = plant.AddJoint(
        RevoluteJoint(
            "ankle_dorsiflexion",
            talus.body_frame(),
            shank.body_frame(),
            np.array([-1.0, 0.0, 0.0]),
            p.ankle_damping,
        )
    )
    # Knee support: bushing between a world frame and the knee, pre-loaded upward.
    knee_on_shank = plant.AddFrame(
        FixedOffsetFrame("knee", shank.body_frame(), RigidTransform(np.array([0.0, 0.0, p.shank_length])))
    )
    X_WSeat = _default_pose_in_world(plant, seat)
    p_WKnee = X_WSeat @ np.array([0.0, 0.0, h + p.shank_length])
    g = 9.81
    if p.knee_weight_share > 0:
        preload = p.knee_weight_share * p.shank_mass * g / p.knee_vertical_stiffness
    else:
        preload = 0.0
    knee_world = plant.AddFrame(
        FixedOffsetFrame(
            f"{name}_knee_anchor",
            plant.world_frame(),
            RigidTransform(X_WSeat.rotation(), p_WKnee + np.array([0.0, 0.0, preload])),
        )
    )
    kh, kv, kt = p.knee_horizontal_stiffness, p.knee_vertical_stiffness, p.knee_torsion_stiffness
    bushing = plant.AddForceElement(
        LinearBushingRollPitchYaw(
            knee_world,
            knee_on_shank,
            np.array([kt, kt, kt]),
            np.full(3, p.knee_torque_damping),
            np.array([kh, kh, kv]),
            np.full(3, p.knee_force_damping),
        )
    )
    if plant.geometry_source_is_registered():
        _add_visuals(plant, foot, shank, p)
    return FootHandles(instance, foot, talus, shank, foot_weld, dorsiflexion, inversion, bushing, params)


def _default_pose_in_world(plant, frame) -> RigidTransform:
    """Pose of ``frame`` at the default configuration, before Finalize (follow the SDF's
    body poses along the tree: parse-time default poses)."""
    X_BF = frame.GetFixedPoseInBodyFrame()
    body = frame.body()
    return _body_default_pose(plant, body) @ X_BF


def _body_default_pose(plant, body) -> RigidTransform:
    # The SDF parser places every body's frame so that zero joint coordinates reproduce the
    # model file's poses; walk from the body to the world through the joints at zero.
    X = RigidTransform()
    current = body
    while current.index() != plant.world_body().index():
        joint = None
        for j in plant.GetJointIndices(current.model_instance()):
            jj = plant.get_joint(j)
            if jj.child_body().index() == current.index():
                joint = jj
                break
        if joint is None:
            raise ValueError(f"body {current.name()} has no inboard joint in its model")
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
        # At zero coordinates M coincides with F, except a weld's fixed X_FM.
        X_FM = joint.X_FM() if joint.type_name() == "weld" else RigidTransform()
        X = X_PF @ X_FM @ X_CM.inverse() @ X
        current = joint.parent_body()
    return X


def _add_visuals(plant, foot, shank, p):
    from pydrake.geometry import Box, Cylinder, Sphere

    skin = np.array([0.93, 0.76, 0.62, 1.0])
    L, h = p.foot_length, p.ankle_height
    heel = 0.25 * L
    plant.RegisterVisualGeometry(
        foot, RigidTransform(np.array([0.0, 0.5 * L - heel, 0.5 * h])), Box(0.09, L, h), "foot", skin
    )
    plant.RegisterVisualGeometry(
        foot, RigidTransform(np.array([0.0, 0.0, h])), Sphere(0.03), "malleolus", skin
    )
    plant.RegisterVisualGeometry(
        shank,
        RigidTransform(np.array([0.0, 0.0, 0.5 * p.shank_length])),
        Cylinder(0.045, p.shank_length),
        "shank",
        skin,
    )
    plant.RegisterVisualGeometry(
        shank, RigidTransform(np.array([0.0, 0.0, p.shank_length])), Sphere(0.055), "knee", skin
    )


class PassiveAnkleTorque(LeafSystem):
    """Passive ankle moments of paper 001 Table 1, as generalized forces for the plant.

    .. pydrake_system::

        name: PassiveAnkleTorque
        input_ports:
        - plant_state
        output_ports:
        - ankle_torque
        - generalized_force

    ``plant_state`` is the plant's full state [q; v]. ``ankle_torque`` is
    [tau_dorsiflexion, tau_inversion] (Nm; anatomical signs, + = moment toward dorsiflexion /
    inversion) from the curves of AnkleMomentCurves, ``generalized_force`` the same placed at
    the two ankle joints' velocity indices of a vector of size plant.num_velocities(),
    for ``plant.get_applied_generalized_force_input_port()`` (sum it with other generalized
    forces if an experiment has more). The joints' viscous damping is the plant's (joint
    damping, implicit in the discrete solver), not this system's.

    Args:
        plant: the finalized plant holding the foot.
        handles: what AddFoot returned.

    References:
        Paper 001 Table 1 (ranges, maximum passive moments); curve form in this module.
    """

    def __init__(self, plant, handles: FootHandles):
        super().__init__()
        if not plant.is_finalized():
            raise ValueError("PassiveAnkleTorque needs a finalized plant")
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._iq = np.array([handles.dorsiflexion.position_start(), handles.inversion.position_start()])
        self._iv = np.array([handles.dorsiflexion.velocity_start(), handles.inversion.velocity_start()])
        self._curves = AnkleMomentCurves(handles.params)
        self._state = self.DeclareVectorInputPort("plant_state", self._nq + self._nv)
        self.DeclareVectorOutputPort("ankle_torque", 2, self._calc_torque)
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc_generalized)

    def _torque(self, context):
        x = self._state.Eval(context)
        q = x[self._iq]
        if not np.all(np.isfinite(q)):
            raise ValueError(f"PassiveAnkleTorque: ankle angles must be finite, got {q}")
        return np.array([float(self._curves[0](q[0])), float(self._curves[1](q[1]))])

    def _calc_torque(self, context, output):
        output.SetFromVector(self._torque(context))

    def _calc_generalized(self, context, output):
        tau = np.zeros(self._nv)
        tau[self._iv] = self._torque(context)
        output.SetFromVector(tau)


def AddPassiveAnkleTorque(builder, plant, handles: FootHandles, connect: bool = True) -> PassiveAnkleTorque:
    """Adds PassiveAnkleTorque (named ``passive_ankle_torque``), wires the plant's state into
    it and, if ``connect``, its generalized force into the plant's applied generalized force."""
    system = builder.AddNamedSystem("passive_ankle_torque", PassiveAnkleTorque(plant, handles))
    builder.Connect(plant.get_state_output_port(), system.get_input_port(0))
    if connect:
        builder.Connect(
            system.GetOutputPort("generalized_force"), plant.get_applied_generalized_force_input_port()
        )
    return system


def ExpectedSensorWrench(
    params: FootParams, boot_mass: float, boot_com, seat_height: float, g: float = 9.81
) -> np.ndarray:
    """Hand computation of the sensor reading with the robot still at its home pose (level
    platform, ankle neutral, shank vertical): the wrench [tau; f] the boot exerts on the
    sensor about the weld origin (``sensor_weld``), in the weld frame (z up, foot along +y).

    The boot carries its own weight, the foot's and (1 - knee_weight_share) of the shank's.
    ``boot_com``: boot centre of mass from the weld origin; ``seat_height``: insole above it.
    """
    p = params
    loads = [
        (boot_mass, np.asarray(boot_com, float)),
        (p.foot_mass, np.array([0.0, p.foot_com_forward, seat_height + p.ankle_height - p.foot_com_down])),
        (
            (1.0 - p.knee_weight_share) * p.shank_mass,
            np.array([0.0, 0.0, seat_height + p.ankle_height + 1.0]),
        ),
    ]
    f = np.zeros(3)
    tau = np.zeros(3)
    for m, r in loads:
        fi = np.array([0.0, 0.0, -m * g])
        f += fi
        tau += np.cross(r, fi)
    return np.concatenate([tau, f])
