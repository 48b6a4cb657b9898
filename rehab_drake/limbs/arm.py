"""The user's arm at the handle of the upper-limb robots (papers 002 and 003).

Paper 002 (ETS-MARSE):

- ``ElasticBandParams`` / ``AddElasticBand``: the elastic band tied from the handle to an
  external anchor point (Section 5.1), a Drake ``LinearSpringDamper`` force element between the
  world body (the anchor point) and the handle body (the grip centre).
- ``UserIntentParams`` / ``UserIntentForce`` / ``AddUserIntentForce``: the force a user
  intends toward a target point, saturated, with a smooth onset.

Paper 003 (H-MAN):

- ``HumanPathForceParams`` / ``HumanPathForce``: the human force of eq. 11 toward the user's
  own periodic path ``X_hd(t)`` at the user's own speed.
- ``PathDisturbanceParams`` / ``PathDisturbanceForce``: the disturbance of eq. 12.
- ``AddHmanUser``: both, wired to the plant.

Delivery to the plant: every LeafSystem here reads the plant's ``body_poses`` and
``body_spatial_velocities`` outputs and writes a one-element list of
``ExternallyAppliedSpatialForce`` (port ``spatial_forces``): a pure force at the grip centre of
the handle body, expressed in the world. The ``Add...`` helpers connect it to the plant's
``applied_spatial_force`` input, through an ``ExternallyAppliedSpatialForceMultiplexer`` when
several sources are added together (``AddHmanUser``). If your diagram has other spatial-force
sources, pass ``connect=False`` and multiplex them yourself. Each system also has a vector port
``force`` with the same force (world frame, N) for logging.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    ExternallyAppliedSpatialForce,
    ExternallyAppliedSpatialForceMultiplexer,
)
from pydrake.multibody.tree import LinearSpringDamper
from pydrake.systems.framework import LeafSystem


def _check(name, value, lo, hi, lo_open=False):
    ok = np.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        bracket = "(" if lo_open else "["
        raise ValueError(f"{name} must be in {bracket}{lo}, {hi}], got {value}")


def _check_vec(name, value, size):
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be {size} finite numbers, got {value!r}")


def HandleGripPoint(plant, model_instance, frame_name: str = "handle_point"):
    """(handle body, p_BQ) of the grip-centre frame ``frame_name`` of a robot model."""
    frame = plant.GetFrameByName(frame_name, model_instance)
    return frame.body(), frame.GetFixedPoseInBodyFrame().translation().copy()


# =============================================================================================
# Paper 002: elastic band and user intent.


@dc.dataclass(frozen=True)
class ElasticBandParams:
    """Elastic band from an anchor point to the handle (paper 002, Section 5.1).

    The paper gives no band properties; the defaults are a choice: a light exercise band
    (50 N/m, 0.25 m free length, 1 N s/m) anchored to the user's left of the Table 2 square at
    handle height, so that it pulls the handle medially and forward with about 9-18 N at the
    Table 2 corners.

    Attributes:
        stiffness: N/m, > 0.
        rest_length: free length, m, > 0.
        damping: N s/m, >= 0.
        p_WAnchor: anchor point in the world, m.
    """

    stiffness: float = 50.0
    rest_length: float = 0.25
    damping: float = 1.0
    p_WAnchor: tuple = (0.45, 0.55, 0.78)

    def __post_init__(self):
        _check("stiffness", self.stiffness, 0.0, 1e5, lo_open=True)
        _check("rest_length", self.rest_length, 0.0, 5.0, lo_open=True)
        _check("damping", self.damping, 0.0, 1e4)
        _check_vec("p_WAnchor", self.p_WAnchor, 3)


def AddElasticBand(
    plant, model_instance, params: ElasticBandParams = ElasticBandParams(), scene_graph=None
) -> LinearSpringDamper:
    """Adds the elastic band (a ``LinearSpringDamper``) from the world anchor to the grip centre.

    Call before ``plant.Finalize()``. The band acts between the world body at
    ``params.p_WAnchor`` and the handle body at its ``handle_point`` frame (tension
    ``k (L - L0) + c dL/dt`` along the band; Drake's LinearSpringDamper also pushes when
    compressed below L0). With ``scene_graph`` a small red sphere marks the anchor.
    Returns the force element.
    """
    if plant.is_finalized():
        raise ValueError("AddElasticBand must be called before plant.Finalize()")
    body, p_BQ = HandleGripPoint(plant, model_instance)
    band = plant.AddForceElement(
        LinearSpringDamper(
            bodyA=plant.world_body(),
            p_AP=np.asarray(params.p_WAnchor, float),
            bodyB=body,
            p_BQ=p_BQ,
            free_length=params.rest_length,
            stiffness=params.stiffness,
            damping=params.damping,
        )
    )
    if scene_graph is not None:
        from pydrake.geometry import Sphere
        from pydrake.math import RigidTransform

        plant.RegisterVisualGeometry(
            plant.world_body(),
            RigidTransform(np.asarray(params.p_WAnchor, float)),
            Sphere(0.02),
            "elastic_band_anchor",
            np.array([0.85, 0.1, 0.1, 1.0]),
        )
    return band


class _HandleForceSource(LeafSystem):
    """Base: reads the grip-centre state from the plant and outputs a force applied there.

    A subclass defines ``_force(context) -> (size,)``, the force at the grip centre (world).
    """

    def __init__(self, plant, body, p_BQ, size):
        super().__init__()
        if not callable(getattr(self, "_force", None)):
            raise TypeError(f"{type(self).__name__} must define _force(context)")
        self._body_index = body.index()
        self._p_BQ = np.asarray(p_BQ, float).copy()
        self._size = size
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", plant.get_body_spatial_velocities_output_port().Allocate()
        )
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_forces,
        )
        self.DeclareVectorOutputPort("force", size, self._calc_force_port)

    def _grip_state(self, context):
        """(p_WQ, v_WQ) of the grip centre."""
        X_WB = self._poses.Eval(context)[int(self._body_index)]
        V_WB = self._velocities.Eval(context)[int(self._body_index)]
        p_BQ_W = X_WB.rotation().multiply(self._p_BQ)
        p_WQ = X_WB.translation() + p_BQ_W
        v_WQ = V_WB.translational() + np.cross(V_WB.rotational(), p_BQ_W)
        return p_WQ, v_WQ

    def _calc_force_port(self, context, output):
        output.SetFromVector(self._force(context))

    def _calc_spatial_forces(self, context, output):
        f = np.zeros(3)
        f[: self._size] = self._force(context)
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = self._body_index
        applied.p_BoBq_B = self._p_BQ
        applied.F_Bq_W = SpatialForce(np.zeros(3), f)
        output.set_value([applied])


@dc.dataclass(frozen=True)
class UserIntentParams:
    """The user's intended force toward a target (paper 002: the user moving the handle).

    Profile (a choice; the paper measures the force but does not model it):
    ``f(t) = s(t) * sat(K (p_target - p) - C v, max_force)`` where ``sat`` scales the vector
    down to norm ``max_force`` if longer, and ``s(t) = 3 tau^2 - 2 tau^3``,
    ``tau = clip((t - start_time) / ramp_time, 0, 1)`` (the cubic of eq. 22) so the user
    starts pushing smoothly at ``start_time``. Before ``start_time`` the force is zero.

    Attributes:
        p_WTarget: target point (world), m; default: Table 2's point C in the world for the
            default ETS-MARSE placement (frame 0 at (0, 0, 1.1) m, z down, x forward).
        stiffness: K, N/m, > 0 (a light reaching effort: 100 N/m).
        damping: C, N s/m, >= 0.
        max_force: saturation, N, > 0 (10 N, within the forces of paper 002 Fig. 13).
        ramp_time: s, > 0.
        start_time: s, >= 0.
    """

    p_WTarget: tuple = (0.4367, 0.1251, 0.8292)
    stiffness: float = 100.0
    damping: float = 5.0
    max_force: float = 10.0
    ramp_time: float = 0.5
    start_time: float = 0.0

    def __post_init__(self):
        _check_vec("p_WTarget", self.p_WTarget, 3)
        _check("stiffness", self.stiffness, 0.0, 1e5, lo_open=True)
        _check("damping", self.damping, 0.0, 1e4)
        _check("max_force", self.max_force, 0.0, 500.0, lo_open=True)
        _check("ramp_time", self.ramp_time, 0.0, 60.0, lo_open=True)
        _check("start_time", self.start_time, 0.0, 1e6)


class UserIntentForce(_HandleForceSource):
    """The force the user applies on the handle to reach a target (paper 002).

    .. pydrake_system::

        name: UserIntentForce
        input_ports:
        - body_poses
        - body_spatial_velocities
        - target_position (only with target_from_input=True)
        output_ports:
        - spatial_forces
        - force

    ``force`` (3, world, N) follows the profile of ``UserIntentParams``; ``spatial_forces``
    applies it at the grip centre of the handle body.

    Args:
        plant: the MultibodyPlant (its body_poses / body_spatial_velocities feed the inputs).
        model_instance: the robot (its ``handle_point`` frame is the grip centre).
        params: UserIntentParams.
        target_from_input: when True, the target comes from input ``target_position`` (3)
            instead of ``params.p_WTarget``.

    References:
        Ochoa-Luna et al. (paper 002), Section 4.2 (the user's force measured at the handle).
    """

    def __init__(
        self,
        plant,
        model_instance,
        params: UserIntentParams = UserIntentParams(),
        target_from_input: bool = False,
    ):
        body, p_BQ = HandleGripPoint(plant, model_instance)
        super().__init__(plant, body, p_BQ, 3)
        self.params = params
        self._target = self.DeclareVectorInputPort("target_position", 3) if target_from_input else None

    def _force(self, context):
        p = self.params
        t = context.get_time()
        if t < p.start_time:
            return np.zeros(3)
        tau = min(1.0, (t - p.start_time) / p.ramp_time)
        s = 3 * tau**2 - 2 * tau**3
        target = self._target.Eval(context) if self._target is not None else np.asarray(p.p_WTarget)
        p_WQ, v_WQ = self._grip_state(context)
        f = p.stiffness * (target - p_WQ) - p.damping * v_WQ
        norm = np.linalg.norm(f)
        if norm > p.max_force:
            f *= p.max_force / norm
        return s * f


def _connect_forces(builder, plant, systems, name):
    """Connects the plant outputs to each system and their forces (multiplexed) to the plant."""
    for system in systems:
        builder.Connect(plant.get_body_poses_output_port(), system.GetInputPort("body_poses"))
        builder.Connect(
            plant.get_body_spatial_velocities_output_port(),
            system.GetInputPort("body_spatial_velocities"),
        )
    if len(systems) == 1:
        builder.Connect(
            systems[0].GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port()
        )
        return None
    mux = builder.AddNamedSystem(name, ExternallyAppliedSpatialForceMultiplexer(len(systems)))
    for i, system in enumerate(systems):
        builder.Connect(system.GetOutputPort("spatial_forces"), mux.get_input_port(i))
    builder.Connect(mux.get_output_port(0), plant.get_applied_spatial_force_input_port())
    return mux


def AddUserIntentForce(
    builder,
    plant,
    model_instance,
    params: UserIntentParams = UserIntentParams(),
    target_from_input: bool = False,
    connect: bool = True,
    name: str = "user_intent",
) -> UserIntentForce:
    """Adds a ``UserIntentForce`` named ``name``, wired to the plant.

    Connects the plant's body poses and velocities to it and (``connect=True``) its
    ``spatial_forces`` to the plant's applied-spatial-force input. Returns the system.
    """
    system = builder.AddNamedSystem(name, UserIntentForce(plant, model_instance, params, target_from_input))
    if connect:
        _connect_forces(builder, plant, [system], name + "_mux")
    else:
        builder.Connect(plant.get_body_poses_output_port(), system.GetInputPort("body_poses"))
        builder.Connect(
            plant.get_body_spatial_velocities_output_port(),
            system.GetInputPort("body_spatial_velocities"),
        )
    return system


# =============================================================================================
# Paper 003: the human force of eq. 11 and the disturbance of eq. 12.


@dc.dataclass(frozen=True)
class HumanPathForceParams:
    """The human arm of paper 003, eq. 11: a stiffness toward the user's own periodic path.

    ``f_h = K_h (X_hd(t) - X)`` with ``K_h = diag(stiffness_x, stiffness_y)`` positive: the
    force pulls the handle toward the user's desired point. Eq. 11 is printed as
    ``f_h = K_h (X - X_hd)``, which with a positive stiffness would push the handle *away*
    from the user's path; the paper's mode signs (Sections 4.3-4.4: assistive mode, negative
    tangential force when the robot leads) agree with the physical reading, so it is the
    default. ``sign_as_printed=True`` gives the printed form ``K_h (X - X_hd)``.

    The paper contradicts itself here: its eqs. 22-23 (Delta f = K_h (X_t - X_vt)) follow
    from the printed sign, and the learning law of eq. 24 applied as printed converges
    (|1 - phi K_h| < 1) only with it. With the physical sign used here, eq. 24 must update
    the trajectory the other way, X_dt(t) = X_dt(t - T) + phi Delta f_hdt (equivalently, use
    the force the sensor measures on the robot, -f_h): a trajectory learner built on this
    force has to state and test which.

    The user's own path (eq. 25's circle, at the user's own speed, ``omega``, estimated as
    2 pi rad/s with the robot inactive, Section 4.5):
    ``X_hd(t) = offset + A [1 - cos(omega t + phase), sin(omega t + phase)]``, period
    ``T = 2 pi / omega``. ``X`` is the handle position in the robot's plane coordinates (for
    H-MAN: the joint coordinates x, y; X = 0 at the start of the circle).

    Not in the paper: ``K_h``. Default 200 N/m on both axes, within the endpoint stiffness of a
    relaxed human arm (Mussa-Ivaldi, Hogan & Bizzi, J. Neurosci. 1985: about 200-700 N/m),
    and small enough that the learning law of eq. 24 converges with the matching sign
    (phi K_h = 0.8 < 2, see above).

    Attributes:
        stiffness_x, stiffness_y: N/m, > 0.
        amplitude: A, m, > 0 (paper: 0.10).
        omega: user's angular speed on the path, rad/s, > 0 (paper: 2 pi).
        phase: rad.
        offset: (2,) m.
        sign_as_printed: see above.
    """

    stiffness_x: float = 200.0
    stiffness_y: float = 200.0
    amplitude: float = 0.10
    omega: float = 2 * math.pi
    phase: float = 0.0
    offset: tuple = (0.0, 0.0)
    sign_as_printed: bool = False

    def __post_init__(self):
        _check("stiffness_x", self.stiffness_x, 0.0, 1e5, lo_open=True)
        _check("stiffness_y", self.stiffness_y, 0.0, 1e5, lo_open=True)
        _check("amplitude", self.amplitude, 0.0, 1.0, lo_open=True)
        _check("omega", self.omega, 0.0, 100.0, lo_open=True)
        _check("phase", self.phase, -100.0, 100.0)
        _check_vec("offset", self.offset, 2)

    @property
    def period(self) -> float:
        """T = 2 pi / omega, s."""
        return 2 * math.pi / self.omega

    def path(self, t: float) -> tuple:
        """(X_hd, Xdot_hd) at time t, each (2,)."""
        a = self.omega * t + self.phase
        A, w = self.amplitude, self.omega
        X = np.asarray(self.offset, float) + A * np.array([1 - math.cos(a), math.sin(a)])
        V = A * w * np.array([math.sin(a), math.cos(a)])
        return X, V


@dc.dataclass(frozen=True)
class PathDisturbanceParams:
    """The disturbance of paper 003, eq. 12: ``f_d = K_d1 (X - X_d) + K_d2 (Xdot - Xdot_d)``.

    ``X_d`` is the robot's desired trajectory (an input: the experiment's controller knows it).
    As printed the force pushes the handle away from the robot's reference ("makes the robot
    diverge from its reference trajectory"); it is used as printed. ``K_d1``, ``K_d2`` are
    "unknown constant matrices": the defaults (diagonal 30 N/m, 3 N s/m) are a choice, small
    against the paper's K_p = 300 N/m, K_d = 100 N s/m so that the fixed-impedance loop stays
    stable (eq. 17: K_p - K_d1 > 0, K_d + B_d - K_d2 > 0).
    """

    k_d1_x: float = 30.0
    k_d1_y: float = 30.0
    k_d2_x: float = 3.0
    k_d2_y: float = 3.0

    def __post_init__(self):
        for name in ("k_d1_x", "k_d1_y", "k_d2_x", "k_d2_y"):
            _check(name, getattr(self, name), -1e4, 1e4)


def PlanarOrigin(plant, model_instance) -> np.ndarray:
    """World position of the grip centre at the model's zero configuration (X = 0 of eq. 10)."""
    context = plant.CreateDefaultContext()
    q = plant.GetPositions(context)
    plant.SetPositions(context, model_instance, np.zeros(plant.num_positions(model_instance)))
    p = plant.GetFrameByName("handle_point", model_instance).CalcPoseInWorld(context).translation()
    plant.SetPositions(context, q)
    return p.copy()


class _PlanarHandleForce(_HandleForceSource):
    """Base of the H-MAN's planar forces: a 2-vector at the grip centre, with the plane
    coordinates X measured from ``p_WOrigin`` (default: the grip centre at q = 0)."""

    def __init__(self, plant, model_instance, p_WOrigin=None):
        body, p_BQ = HandleGripPoint(plant, model_instance)
        super().__init__(plant, body, p_BQ, 2)
        origin = PlanarOrigin(plant, model_instance) if p_WOrigin is None else p_WOrigin
        _check_vec("p_WOrigin", origin, 3)
        self._origin = np.asarray(origin, float)[:2].copy()


class HumanPathForce(_PlanarHandleForce):
    """Human force on the H-MAN handle toward the user's own periodic path (paper 003 eq. 11).

    .. pydrake_system::

        name: HumanPathForce
        input_ports:
        - body_poses
        - body_spatial_velocities
        output_ports:
        - spatial_forces
        - force
        - human_desired_position

    ``force`` (2, world x and y, N): ``f_h = K_h (X_hd(t) - X)`` (see HumanPathForceParams for
    the sign). ``X = p_WQ[:2] - p_WOrigin[:2]`` is the handle in the plane coordinates;
    ``human_desired_position`` (2) is ``X_hd(t)``. ``spatial_forces`` applies ``[f_h, 0]`` at
    the grip centre.

    Args:
        plant, model_instance: the plant and the H-MAN model (frame ``handle_point``).
        params: HumanPathForceParams.
        p_WOrigin: world point of X = 0 (default: the grip centre at q = 0, ``PlanarOrigin``).

    References:
        Paper 003, eqs. 10-11 and eq. 25; Section 4.5 (the user's own speed).
    """

    def __init__(self, plant, model_instance, params=HumanPathForceParams(), p_WOrigin=None):
        super().__init__(plant, model_instance, p_WOrigin)
        self.params = params
        self._K = np.array([params.stiffness_x, params.stiffness_y])
        self.DeclareVectorOutputPort(
            "human_desired_position",
            2,
            lambda c, o: o.SetFromVector(self.params.path(c.get_time())[0]),
            prerequisites_of_calc={self.time_ticket()},
        )

    def _force(self, context):
        X_hd, _ = self.params.path(context.get_time())
        p_WQ, _ = self._grip_state(context)
        X = p_WQ[:2] - self._origin
        e = (X - X_hd) if self.params.sign_as_printed else (X_hd - X)
        return self._K * e


class PathDisturbanceForce(_PlanarHandleForce):
    """Disturbance force on the H-MAN handle, paper 003 eq. 12.

    .. pydrake_system::

        name: PathDisturbanceForce
        input_ports:
        - body_poses
        - body_spatial_velocities
        - desired_state
        output_ports:
        - spatial_forces
        - force

    ``desired_state`` (4): the robot's desired trajectory ``[X_d (2), Xdot_d (2)]`` in the
    plane coordinates. ``force`` (2): ``K_d1 (X - X_d) + K_d2 (Xdot - Xdot_d)``; periodic when
    ``X_d`` is. ``spatial_forces`` applies it at the grip centre.

    Args:
        plant, model_instance, p_WOrigin: as HumanPathForce.
        params: PathDisturbanceParams.

    References:
        Paper 003, eq. 12 and eqs. 17-18.
    """

    def __init__(self, plant, model_instance, params=PathDisturbanceParams(), p_WOrigin=None):
        super().__init__(plant, model_instance, p_WOrigin)
        self.params = params
        self._K1 = np.array([params.k_d1_x, params.k_d1_y])
        self._K2 = np.array([params.k_d2_x, params.k_d2_y])
        self._desired = self.DeclareVectorInputPort("desired_state", 4)

    def _force(self, context):
        xd = self._desired.Eval(context)
        p_WQ, v_WQ = self._grip_state(context)
        X = p_WQ[:2] - self._origin
        return self._K1 * (X - xd[:2]) + self._K2 * (v_WQ[:2] - xd[2:])


def AddHmanUser(
    builder,
    plant,
    model_instance,
    human: HumanPathForceParams = HumanPathForceParams(),
    disturbance: PathDisturbanceParams | None = PathDisturbanceParams(),
    connect: bool = True,
):
    """Adds ``HumanPathForce`` ("human_force") and ``PathDisturbanceForce`` ("disturbance").

    Both read the plant's body poses and velocities; with ``connect=True`` their forces are
    summed by an ``ExternallyAppliedSpatialForceMultiplexer`` ("hman_user_forces") into the
    plant's applied-spatial-force input. ``disturbance=None`` adds the human force only. The
    disturbance's ``desired_state`` input (robot's X_d, Xdot_d) is left for the caller to
    connect. Returns ``(human_force, disturbance_or_None)``.
    """
    human_sys = builder.AddNamedSystem("human_force", HumanPathForce(plant, model_instance, human))
    systems = [human_sys]
    dist_sys = None
    if disturbance is not None:
        dist_sys = builder.AddNamedSystem(
            "disturbance", PathDisturbanceForce(plant, model_instance, disturbance)
        )
        systems.append(dist_sys)
    if connect:
        _connect_forces(builder, plant, systems, "hman_user_forces")
    else:
        for system in systems:
            builder.Connect(plant.get_body_poses_output_port(), system.GetInputPort("body_poses"))
            builder.Connect(
                plant.get_body_spatial_velocities_output_port(),
                system.GetInputPort("body_spatial_velocities"),
            )
    return human_sys, dist_sys
