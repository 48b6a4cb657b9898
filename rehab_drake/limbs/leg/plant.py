"""The leg in the plant: its bodies, joints, tone springs and strap bushing (AddLeg), the
trial's tone in a Context (SetLegTone), and the static posture (SetLegStaticPosture)."""

import dataclasses as dc
import typing

import numpy as np
import scipy.optimize
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    LinearBushingRollPitchYaw,
    MultibodyForces,
    RevoluteJoint,
    RevoluteSpring,
    RotationalInertia,
    SpatialInertia,
)

from rehab_drake.limbs.leg.params import FOOT_GYRATION, ImpairmentTorque, LegParams, LegPosture, LegTone


@dc.dataclass
class LegHandles:
    """What ``AddLeg`` added to the plant."""

    model_instance: object
    thigh: object
    shank: object
    foot: object
    hip: object
    knee: object
    ankle: object
    bushing: object
    strap_frame: object
    params: LegParams
    springs: tuple = ()

    @property
    def joints(self):
        return (self.hip, self.knee, self.ankle)


def _segment_inertia(m, com, r_x, r_y, r_z):
    """SpatialInertia about the body origin of mass m at com with radii of gyration (m)."""
    I_com = RotationalInertia(m * r_x * r_x, m * r_y * r_y, m * r_z * r_z)
    return SpatialInertia.MakeFromCentralInertia(m, np.asarray(com, float), I_com)


def AddLeg(
    plant,
    robot_instance,
    params: LegParams = LegParams(),
    name: str = "leg",
    tone: typing.Optional["LegTone"] = None,
) -> LegHandles:
    """Adds the leg to ``plant`` (not yet finalized), strapped to ``robot_instance``'s boot.

    Bodies ``thigh``, ``shank``, ``foot`` in a new model instance ``name``; revolute joints
    ``hip`` (world to thigh, at ``params.p_WHip()``), ``knee``, ``ankle`` about +y; the
    bushing from the boot's ``boot_strap`` frame to the foot frame (origin at the ankle, x
    toward the toes, z up when flat). Default positions: the posture at the robot's default
    pose if its platform has default positions set, else at the knee-extension start.
    The muscle tone of ``tone`` (default: the patient's mean, ``params.trial_tone()``) is a
    ``RevoluteSpring`` per joint (elastic part) and the joints' damping (viscous part);
    ``SetLegTone`` changes both per trial in a Context. The impairment is
    ``LegPassiveTorques``.
    Visual geometry is registered when the plant has a SceneGraph. A strap too damped
    for the foot at the plant's step raises ValueError (``LegParams.check_strap_step``).
    """
    if plant.is_finalized():
        raise ValueError("AddLeg needs a plant that is not finalized yet")
    p = params
    p.check_strap_step(plant.time_step())
    inst = plant.AddModelInstance(name)
    lt, ls, lf = p.thigh_length, p.shank_length, p.foot_length
    thigh = plant.AddRigidBody(
        "thigh", inst, _segment_inertia(p.thigh_mass, [0.4095 * lt, 0, 0], 0.149 * lt, 0.329 * lt, 0.329 * lt)
    )
    shank = plant.AddRigidBody(
        "shank", inst, _segment_inertia(p.shank_mass, [0.4459 * ls, 0, 0], 0.103 * ls, 0.255 * ls, 0.249 * ls)
    )
    foot_com = [-p.heel_behind_ankle + 0.4415 * lf, 0, -0.5 * p.ankle_height]
    foot = plant.AddRigidBody(
        "foot", inst, _segment_inertia(p.foot_mass, foot_com, *(r * lf for r in FOOT_GYRATION))
    )

    hip_frame = plant.AddFrame(
        FixedOffsetFrame("hip_in_world", plant.world_frame(), RigidTransform(p.p_WHip()), inst)
    )
    knee_frame = plant.AddFrame(
        FixedOffsetFrame("knee_on_thigh", thigh.body_frame(), RigidTransform([lt, 0, 0]))
    )
    ankle_frame = plant.AddFrame(
        FixedOffsetFrame(
            "ankle_on_shank",
            shank.body_frame(),
            RigidTransform(RotationMatrix.MakeYRotation(-np.pi / 2), [ls, 0, 0]),
        )
    )
    y = np.array([0.0, 1.0, 0.0])
    tone = tone or p.trial_tone()
    d = tone.damping
    hip = plant.AddJoint(RevoluteJoint("hip", hip_frame, thigh.body_frame(), y, d[0]))
    knee = plant.AddJoint(RevoluteJoint("knee", knee_frame, shank.body_frame(), y, d[1]))
    ankle = plant.AddJoint(RevoluteJoint("ankle", ankle_frame, foot.body_frame(), y, d[2]))
    for joint in (hip, knee, ankle):
        joint.set_position_limits([-np.inf], [np.inf])
    # the elastic muscle tone: a spring per joint (its stiffness and rest angle are context
    # parameters, so each trial changes a Context; SetLegTone)
    springs = tuple(
        plant.AddForceElement(RevoluteSpring(joint, rest, k))
        for joint, rest, k in zip((hip, knee, ankle), tone.rest, tone.stiffness, strict=True)
    )

    strap = plant.GetFrameByName("boot_strap", robot_instance)
    kr, dr = p.strap_torque_stiffness, p.strap_torque_damping
    kf, df = p.strap_force_stiffness, p.strap_force_damping
    bushing = plant.AddForceElement(
        LinearBushingRollPitchYaw(strap, foot.body_frame(), [kr] * 3, [dr] * 3, [kf] * 3, [df] * 3)
    )

    posture = p.start_posture()
    for joint, value in zip((hip, knee, ankle), posture, strict=False):
        joint.set_default_angle(value)

    if plant.geometry_source_is_registered():
        _AddLegVisuals(plant, p, thigh, shank, foot)
    return LegHandles(inst, thigh, shank, foot, hip, knee, ankle, bushing, strap, p, springs)


def _AddLegVisuals(plant, p, thigh, shank, foot):
    from pydrake.geometry import Box, Capsule, Sphere

    skin = np.array([0.93, 0.75, 0.62, 1.0])
    lt, ls = p.thigh_length, p.shank_length
    R_x = RotationMatrix.MakeYRotation(np.pi / 2)  # capsule axis z -> body x
    plant.RegisterVisualGeometry(
        thigh, RigidTransform(R_x, [lt / 2, 0, 0]), Capsule(0.065, lt), "thigh", skin
    )
    plant.RegisterVisualGeometry(
        shank, RigidTransform(R_x, [ls / 2, 0, 0]), Capsule(0.045, ls), "shank", skin
    )
    plant.RegisterVisualGeometry(shank, RigidTransform(), Sphere(0.06), "knee", skin)
    lf = p.foot_length
    plant.RegisterVisualGeometry(
        foot,
        RigidTransform([-p.heel_behind_ankle + lf / 2, 0, -p.ankle_height / 2]),
        Box(lf, p.foot_width, p.ankle_height),
        "foot",
        skin,
    )


def SetLegPositions(plant, context, leg: LegHandles, pose) -> None:
    """Sets the leg's joints in ``context`` to its posture at robot pose ``pose``."""
    for joint, value in zip(leg.joints, LegPosture(leg.params, pose), strict=False):
        joint.set_angle(context, value)


def SetLegDefaultPose(leg: LegHandles, pose) -> None:
    """Sets the leg's default joint angles to its posture at robot pose ``pose``."""
    for joint, value in zip(leg.joints, LegPosture(leg.params, pose), strict=False):
        joint.set_default_angle(value)


def SetLegTone(plant, plant_context, leg: LegHandles, tone: LegTone) -> None:
    """Sets one trial's muscle tone in ``plant_context``: the joints' springs (stiffness,
    rest angle) and damping. The discrete plant handles both implicitly, so the stiff strap
    stays stable at a 10 ms step; the impairment is LegPassiveTorques' (its ``SetTone``)."""
    for joint, spring, k, rest, d in zip(
        leg.joints, leg.springs, tone.stiffness, tone.rest, tone.damping, strict=True
    ):
        spring.SetStiffness(plant_context, k)
        spring.SetNominalAngle(plant_context, rest)
        joint.SetDampingVector(plant_context, [d])


def LegGeneralizedForces(plant, plant_context, leg: LegHandles, tone: typing.Optional[LegTone] = None):
    """Net static torque (N m) at the leg's hip, knee and ankle with the plant at rest:
    gravity, the bushing and the tone's springs (the plant's force elements; ``tone`` is set
    into ``plant_context`` first) plus the tone's remainder beyond the springs (the
    Riener-Edrich tone's, ``LegTone.ResidualTorques``) and the impairment."""
    tone = tone or leg.params.trial_tone()
    SetLegTone(plant, plant_context, leg, tone)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(plant_context, forces)
    tau_id = plant.CalcInverseDynamics(plant_context, np.zeros(plant.num_velocities()), forces)
    tau = -tau_id[[j.velocity_start() for j in leg.joints]]
    tau += tone.ResidualTorques([j.get_angle(plant_context) for j in leg.joints])
    tau[1] += ImpairmentTorque(
        tone.knee_limit,
        tone.impairment_stiffness,
        tone.impairment_damping,
        leg.knee.get_angle(plant_context),
        0.0,
    )
    return tau


def SetLegStaticPosture(
    plant, plant_context, leg: LegHandles, tone: typing.Optional[LegTone] = None, tol: float = 1e-9
) -> np.ndarray:
    """Moves the leg (robot and velocities as they are in ``plant_context``) to its static
    equilibrium under gravity, the bushing and ``tone`` (``scipy.optimize.root`` from the
    current posture, residual below ``tol`` N m, at worst 1e-6),
    so a simulation starts without a settling transient. Returns the joint angles."""
    q = np.array([j.get_angle(plant_context) for j in leg.joints])

    def residual(x):
        for joint, value in zip(leg.joints, x, strict=False):
            joint.set_angle(plant_context, value)
        return LegGeneralizedForces(plant, plant_context, leg, tone)

    def jacobian(x):  # forward differences, 1e-7 rad (scipy's own step is ~1e-16 rad at 0)
        r = residual(x)
        return np.column_stack([(residual(x + 1e-7 * e) - r) / 1e-7 for e in np.eye(len(x))])

    solution = scipy.optimize.root(residual, q, jac=jacobian, method="hybr", options=dict(xtol=1e-12))
    q = solution.x
    worst = float(np.max(np.abs(residual(q))))
    if not (solution.success or worst < tol) or not worst < max(tol, 1e-6):
        raise ValueError(f"no static posture of the leg found (residual {worst:.3g} N m): {solution.message}")
    residual(q)
    return q
