"""The virtual decomposition controller (VDC) of paper 002 (section 3, eqs. 1-20, Appendix B)
for a serial chain of revolute joints read from a MultibodyPlant model instance."""

import dataclasses as dc
import math
import numbers
import typing

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.framework import LeafSystem

from rehab_drake.common.validation import check_in_range, check_positive, check_time_step

__all__ = [
    "JOINT_PARAMETER_NAMES",
    "LINK_PARAMETER_NAMES",
    "ParametersFromSpatialInertia",
    "SpatialInertiaFromParameters",
    "StandardParameters",
    "TrueParameters",
    "VdcChain",
    "VdcParams",
    "VirtualDecompositionController",
]

#: The 13 entries of theta_i (Appendix B, eqs. A.1-A.13), about and in the link's frame B_i.
LINK_PARAMETER_NAMES = (
    "m",
    "m*rx",
    "m*ry",
    "m*rz",
    "m*rx^2",
    "m*ry^2",
    "m*rz^2",
    "m*rx*ry-Ixy",
    "m*rx*rz-Ixz",
    "m*ry*rz-Iyz",
    "Ixx",
    "Iyy",
    "Izz",
)
#: The 4 entries of theta_ai (eq. 15).
JOINT_PARAMETER_NAMES = ("J_m", "k_c", "k_v", "c")

# pi = T theta: the 10 standard inertial parameters (m, h = m r, I_O of the link about the
# origin of B_i: Ixx, Iyy, Izz, Ixy, Ixz, Iyz as matrix entries) from Appendix B's 13.
_T = np.zeros((10, 13))
_T[0, 0] = 1.0
_T[1:4, 1:4] = np.eye(3)
_T[4, [10, 5, 6]] = 1.0  # I_O,xx = Ixx + m ry^2 + m rz^2
_T[5, [11, 4, 6]] = 1.0
_T[6, [12, 4, 5]] = 1.0
_T[7, 7] = _T[8, 8] = _T[9, 9] = -1.0  # I_O,xy = -(m rx ry - Ixy)
# I_O (3x3, row-major) = phi @ _E, phi = pi[4:10].
_E = np.zeros((6, 9))
for _k, _cells in enumerate(((0,), (4,), (8,), (1, 3), (2, 6), (5, 7))):
    _E[_k, list(_cells)] = 1.0


# skew(x) = (x @ _EPS9).reshape(3, 3), row-major (eq. 2).
_EPS9 = np.zeros((3, 9))
_EPS9[2, 1], _EPS9[1, 2], _EPS9[2, 3], _EPS9[0, 5], _EPS9[1, 6], _EPS9[0, 7] = -1, 1, 1, -1, -1, 1


def _skews(x: np.ndarray) -> np.ndarray:
    """(x x) of eq. 2 for a stack of 3-vectors (..., 3) -> (..., 3, 3)."""
    return (x @ _EPS9).reshape(x.shape[:-1] + (3, 3))


def _mv(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Stacked matrix-vector products M x, broadcasting (..., 3, 3) with (..., 3)."""
    return np.matmul(M, x[..., None])[..., 0]


def _skew(r) -> np.ndarray:
    """(r x) of eq. 2."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def ParametersFromSpatialInertia(M: SpatialInertia) -> np.ndarray:
    """theta (13, Appendix B) of a spatial inertia about a frame's origin, in that frame.

    Appendix B's I_A is the inertia about the mass centre (the terms m r r^T carry the
    shift), its I_Axy the tensor's matrix entry (-integral of x y dm)."""
    m = M.get_mass()
    r = np.asarray(M.get_com(), float)
    I_O = M.CalcRotationalInertia().CopyToFullMatrix3()
    I_c = I_O - m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    mr = m * r
    return np.array(
        [
            m,
            *mr,
            m * r[0] ** 2,
            m * r[1] ** 2,
            m * r[2] ** 2,
            m * r[0] * r[1] - I_c[0, 1],
            m * r[0] * r[2] - I_c[0, 2],
            m * r[1] * r[2] - I_c[1, 2],
            I_c[0, 0],
            I_c[1, 1],
            I_c[2, 2],
        ]
    )


def _standard(theta: np.ndarray):
    """(m, h, I_O) of a 13-vector theta."""
    pi = _T @ np.asarray(theta, float)
    return pi[0], pi[1:4], (pi[4:10] @ _E).reshape(3, 3)


def StandardParameters(theta) -> np.ndarray:
    """The standard inertial parameters (..., 10) = (m, m r, I_O,xx, I_O,yy, I_O,zz, I_O,xy,
    I_O,xz, I_O,yz) about and in B_i of Appendix B's theta (..., 13): the 10 combinations
    the dynamics depend on (eq. 9)."""
    return np.asarray(theta, float) @ _T.T


def SpatialInertiaFromParameters(theta) -> SpatialInertia:
    """The Drake SpatialInertia (about the frame's origin, in the frame) of theta (13).

    The 13 parameters hold more than a rigid body's 10: only the sums I_O,xx = theta_11 +
    theta_6 + theta_7 (and its cyclic kin) and the products enter the dynamics; this keeps
    those. Its validity is not checked (``IsPhysicallyValid`` tells). A massless theta
    (m <= 0) gives a spatial inertia with zero mass and zero inertia only if theta is all
    zero; otherwise the returned object has the inertia and first moment divided by
    max(m, 1e-300)."""
    m, h, I_O = _standard(theta)
    mm = m if abs(m) > 1e-300 else 1e-300
    G = I_O / mm
    return SpatialInertia(
        m,
        h / mm,
        UnitInertia(G[0, 0], G[1, 1], G[2, 2], G[0, 1], G[0, 2], G[1, 2]),
        skip_validity_check=True,
    )


# The pseudo-inertia J (4x4, row-major) = [[Sigma_O, h], [h^T, m]] = pi @ _EJ, Sigma_O =
# tr(I_O)/2 1 - I_O the second moment of mass about the origin (Wensing et al. 2017).
_EJ = np.zeros((10, 16))
_EJ[0, 15] = 1.0
for _k in range(3):
    _EJ[1 + _k, 4 * _k + 3] = _EJ[1 + _k, 12 + _k] = 1.0
    for _j in range(3):
        _EJ[4 + _j, 5 * _k] = -0.5 if _j == _k else 0.5
_EJ[7, [1, 4]] = _EJ[8, [2, 8]] = _EJ[9, [6, 9]] = -1.0
_DIAG4 = np.array([0, 5, 10, 15])


def _physically_valid(pi: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Per row of pi (k, 10, the standard parameters): m > 0 and the pseudo-inertia J
    positive semidefinite, i.e. the central inertia's principal moments are >= 0 and obey
    the triangle inequality: SpatialInertia.IsPhysicallyValid's test (with m > 0). A
    Cholesky factorisation of J + tol m 1 (m, J's largest entry for a body smaller than
    1 m) of the whole stack is the fast path; its failure falls back to the eigenvalues
    link by link."""
    m = pi[:, 0]
    J = (pi @ _EJ).reshape(-1, 4, 4)
    if (m > 0).all():
        try:
            np.linalg.cholesky(J + (tol * m)[:, None, None] * _EYE4)
            return np.ones(len(pi), dtype=bool)
        except np.linalg.LinAlgError:
            pass
    return _rows_valid(m, J, tol)


_EYE4 = np.eye(4)


def _rows_valid(m: np.ndarray, J: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """_physically_valid's row-by-row test (m (k,), pseudo-inertias J (k, 4, 4))."""
    return (m > 0) & (np.linalg.eigvalsh(J).min(axis=1) >= -tol * np.abs(m))


# The validity test on Appendix B's theta directly: J + tol m 1 = theta @ _TEJ_TOL (m =
# theta_1), J = theta @ _TEJ.
_TEJ = _T.T @ _EJ
_TEJ_TOL = _TEJ.copy()
_TEJ_TOL[0, _DIAG4] += 1e-9


def _all_valid(theta: np.ndarray) -> bool:
    """Whether every row of theta (k, 13) passes _physically_valid: the fast path alone
    (one product, one stacked Cholesky factorisation; its success implies m > 0, the last
    pivot being m (1 + tol)). False means: ask _physically_valid row by row."""
    try:
        np.linalg.cholesky((theta @ _TEJ_TOL).reshape(-1, 4, 4))
    except np.linalg.LinAlgError:
        return False
    return True


# ---------------------------------------------------------------------------------------
# The link law of eqs. 9 and 11 as two constant bilinear maps (built once, below).
#
# In B_i's coordinates, [angular; linear] order: V = [omega; v] the link's actual velocity
# (v that of B_i's origin), V_r = [omega_r; v_r] the required one, dV = V_r - V, and
# A = [alpha; a] the required spatial acceleration carried from the base (with the base's
# -g) by the motion transform. The required accelerations of eq. 9 are then alpha_r =
# alpha - omega x omega_r and a_r = a + omega_r x v (the derivative of B_i's coordinates of
# omega_r, and of v_r of the origin in the base, rotated). Y_i theta_i of eq. 9 and s_i of
# eq. 11 are sums of products of one feature of
#     phi = [A (6); V (x) omega_r (18, V's component major)]  (24)
# with one entry of theta (13), resp. of dV (6): Y_i theta_i = (phi (x) theta) @ _CF,
# s_i = (dV (x) phi) @ _CS. The tensors are read off _LinkLaw, which writes eqs. 9 and 11
# out term by term (M_i d/dt V_r + C_i(omega) V_r, and Y_i^T dV), at the basis vectors.
def _LinkLaw(A, V, Vr_ang, dV, theta):
    """Reference: (Y theta (6, [moment; force]), s (13)) of one link, term by term."""
    al, a = A[:3], A[3:]
    bw, bv, bwr = V[:3], V[3:], Vr_ang
    dw, dv = dV[:3], dV[3:]
    pi = _T @ theta
    m, h, I_O = pi[0], pi[1:4], (pi[4:10] @ _E).reshape(3, 3)
    bal = al - np.cross(bw, bwr)
    ba = a + np.cross(bwr, bv)
    f_lin = m * ba - np.cross(h, bal) - np.cross(bw, np.cross(h, bwr))
    f_ang = np.cross(h, ba) + I_O @ bal + np.cross(bwr, I_O @ bw)
    s = np.zeros(10)
    s[0] = ba @ dv
    s[1:4] = np.cross(bwr, np.cross(bw, dv)) + np.cross(ba, dw) - np.cross(bal, dv)
    O = np.outer(bal, dw) + np.outer(bw, np.cross(dw, bwr))
    s[4:] = O.reshape(9) @ _E.T
    return np.concatenate([f_ang, f_lin]), s @ _T


def _LinkLawTensors():
    cf = np.zeros((24, 13, 6))
    cs = np.zeros((6, 24, 13))
    zero3, zero6 = np.zeros(3), np.zeros(6)
    for f in range(24):
        A, V, wr = zero6.copy(), zero6.copy(), zero3.copy()
        if f < 6:
            A[f] = 1.0
        else:
            V[(f - 6) // 3] = 1.0
            wr[(f - 6) % 3] = 1.0
        for k in range(13):
            cf[f, k] = _LinkLaw(A, V, wr, zero6, np.eye(13)[k])[0]
        for k in range(6):
            cs[k, f] = _LinkLaw(A, V, wr, np.eye(6)[k], np.zeros(13))[1]
    return cf.reshape(24 * 13, 6), cs.reshape(6 * 24, 13)


_CF, _CS = _LinkLawTensors()
# The regressor Y_i (6 x 13) itself is linear in phi: Y_i = (phi @ _CY).reshape(6, 13).
_CY = _CF.reshape(24, 13, 6).transpose(0, 2, 1).reshape(24, 78).copy()

# (x (x) y) @ _CROSS = x x y; (V (x) W) @ _CRM = [omega x w; v x w + omega x w_lin], the
# spatial motion cross product of V = [omega; v] and W = [w; w_lin].
_CROSS = np.zeros((9, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _CROSS[3 * _i + _j, _k] = 1.0
    _CROSS[3 * _j + _i, _k] = -1.0
_CRM = np.zeros((36, 6))
for _i in range(3):
    for _j in range(3):
        for _k in range(3):
            c = _CROSS[3 * _i + _j, _k]
            if c:
                _CRM[6 * _i + _j, _k] = c  # omega x w
                _CRM[6 * (3 + _i) + _j, 3 + _k] = c  # v x w
                _CRM[6 * _i + 3 + _j, 3 + _k] = c  # omega x w_lin


@dc.dataclass(frozen=True)
class VdcParams:
    """Parameters of VirtualDecompositionController. Paper 002 gives no numerical gains
    (its section 3 lists the symbols only, and the text calls their tuning "a complicated
    process"); the defaults are stated choices for the ETS-MARSE at 1 kHz.

    Scalars apply to every link / joint; a vector gives one value per link (n entries) or
    per component (``k_s``: 6 = [linear x, y, z, angular x, y, z]; ``rho``: 13; ``rho_a``:
    4), or a nested (n, 6) / (n, 13) / (n, 4) sequence gives both.

    Attributes:
        lambda_gain: lambda of eq. 7, 1/s (> 0): qdot_r = qdot_d + lambda (q_d - q). 10.
        k_s: the diagonal of K_si of eq. 9 (> 0; the paper's symmetric positive-definite
            matrix, taken diagonal), in B_i's coordinates: linear N s/m, angular N m s/rad.
            (30, 30, 30, 0.5, 0.5, 0.5).
        k_a: k_ai of eq. 18, N m s/rad (> 0). 20.
        rho: rho_i,gamma of eqs. 10-12, the link parameters' update gains (> 0; theta_gamma
            changes by rho s per second). Scaled to the parameters' sizes, r (1, l^2, l^4)
            for (mass, first moments, second moments) with r = 5000, l = 0.1 m: (5000,
            50 x 3, 0.5 x 9); tuned on the ETS-MARSE with every link 50 % off (the tests).
        rho_a: rho_ai,gamma of eq. 16 for [J_m, k_c, k_v, c] (> 0). (100, 1, 10, 1).
        coulomb_velocity: eps of the smooth sign tanh(qdot_r / eps) that replaces
            sign(qdot_r) in eq. 14, rad/s (> 0). 0.01.
        bound_fraction: f of the default bounds a, b of eqs. 10 and 16 (in (0, 10]): every
            link parameter in theta_nominal +- (f |theta_nominal| + floor), with floor
            f m l (first moments) and f m l^2 (second moments), l = ``length_scale``, the
            mass kept >= (1 - min(f, 0.99)) m_nominal > 0; the details in the class. 0.9.
        length_scale: l above, m (> 0). 0.1.
        friction_max: the default upper bound on k_c (N m), on |c| (N m) and the floor of
            the bound on k_v (N m s/rad) (> 0). 1.
        check_physical_validity: repair (or else shorten or refuse; counted) an
            adaptation step that would make a link's estimate physically invalid (its 4x4
            pseudo-inertia not positive semidefinite; see the class): the box bounds
            alone do not ensure validity. True.
        time_step: the control period h, s, in (0, 0.1]. The paper's 1 ms.
    """

    lambda_gain: typing.Any = 10.0
    k_s: typing.Any = (30.0, 30.0, 30.0, 0.5, 0.5, 0.5)
    k_a: typing.Any = 20.0
    rho: typing.Any = (5000.0,) + (50.0,) * 3 + (0.5,) * 9
    rho_a: typing.Any = (100.0, 1.0, 10.0, 1.0)
    coulomb_velocity: float = 0.01
    bound_fraction: float = 0.9
    length_scale: float = 0.1
    friction_max: float = 1.0
    check_physical_validity: bool = True
    time_step: float = 1e-3

    def __post_init__(self):
        for name in ("lambda_gain", "k_s", "k_a", "rho", "rho_a"):
            value = getattr(self, name)
            a = np.asarray(value, dtype=float) if not isinstance(value, numbers.Real) else np.float64(value)
            flat = a.reshape(-1)
            if flat.size == 0:
                raise ValueError(f"{name} must not be empty")
            for i, v in enumerate(flat):
                check_positive(f"{name}[{i}]" if flat.size > 1 else name, v)
            object.__setattr__(
                self, name, float(a) if a.ndim == 0 else tuple(map(tuple, a)) if a.ndim == 2 else tuple(flat)
            )
        check_positive("coulomb_velocity", self.coulomb_velocity, "rad/s")
        check_in_range("bound_fraction", self.bound_fraction, 0.0, 10.0, lo_open=True)
        check_positive("length_scale", self.length_scale, "m")
        check_positive("friction_max", self.friction_max, "N m")
        if not isinstance(self.check_physical_validity, (bool, np.bool_)):
            raise ValueError(f"check_physical_validity must be a bool, got {self.check_physical_validity!r}")
        check_time_step("time_step", self.time_step)

    def Broadcast(self, name: str, n: int, width: int) -> np.ndarray:
        """Gain ``name`` as an (n, width) array (a scalar, a width- or n-vector, or (n, width))."""
        a = np.asarray(getattr(self, name), dtype=float)
        if a.ndim == 0:
            return np.full((n, width), float(a))
        if a.ndim == 1 and a.size == width:
            return np.tile(a, (n, 1))
        if a.ndim == 1 and a.size == n:
            return np.repeat(a[:, None], width, axis=1)
        if a.shape == (n, width):
            return a.copy()
        raise ValueError(
            f"{name} must be a scalar, {width} numbers, {n} numbers (one per link) or {n}x{width}, "
            f"got shape {a.shape}"
        )


class VdcChain:
    """The geometry of a serial chain of n revolute joints read from a finalized plant:
    the fixed pose of each joint's parent frame F_i in the previous link frame B_{i-1}
    (B_0 = F_1, on the base; B_i = M_i, joint i's child frame, fixed in link i), the axes,
    the base's gravity, the effort limits, the nominal parameters. Plain numpy: the plant is
    not kept.

    Bodies welded to a link (the ETS-MARSE's ``ft_sensor`` and ``handle`` on ``link_7``)
    are lumped into that link. The base (the parent of the first revolute joint, with what
    is welded to it) must be welded to the world; every other joint of the instance must
    be revolute (a single chain, no branch) or a weld.
    """

    def __init__(self, plant, model_instance, plant_context=None):
        if not plant.is_finalized():
            raise ValueError("VirtualDecompositionController needs a finalized plant")
        ctx = plant.CreateDefaultContext() if plant_context is None else plant_context
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(model_instance)]
        revolute = [j for j in joints if j.type_name() == "revolute"]
        other = [j for j in joints if j.type_name() not in ("revolute", "weld")]
        if other:
            raise ValueError(
                "the model instance must hold revolute joints and welds only, got "
                f"{[j.name() for j in other]}"
            )
        if not revolute:
            raise ValueError("the model instance has no revolute joint")
        # Welded groups (union-find over every weld of the plant).
        root = {}

        def find(b):
            while root.get(b, b) != b:
                b = root[b]
            return b

        for j in plant.GetJointIndices():
            joint = plant.get_joint(j)
            if joint.type_name() == "weld":
                root[find(joint.child_body().index())] = find(joint.parent_body().index())
        world = find(plant.world_body().index())
        by_parent = {}
        for j in revolute:
            by_parent.setdefault(find(j.parent_body().index()), []).append(j)
        children = {find(j.child_body().index()) for j in revolute}
        starts = [g for g in by_parent if g not in children]
        if len(starts) != 1:
            raise ValueError("the revolute joints do not form a single serial chain")
        group = starts[0]
        if group != world:
            raise ValueError("the chain's base must be welded to the world")
        chain = []
        while group in by_parent:
            nxt = by_parent[group]
            if len(nxt) != 1:
                raise ValueError(
                    f"the chain branches at {[j.name() for j in nxt]}; VDC here takes a serial chain"
                )
            chain.append(nxt[0])
            group = find(nxt[0].child_body().index())
        if len(chain) != len(revolute):
            raise ValueError("the revolute joints do not form a single serial chain")
        n = len(chain)
        self.n = n
        self.joint_names = tuple(j.name() for j in chain)
        self.link_names = tuple(j.child_body().name() for j in chain)
        # Indices into the instance's q and v.
        q_index = np.asarray(
            plant.GetPositionsFromArray(model_instance, np.arange(plant.num_positions(), dtype=float))
        )
        v_index = np.asarray(
            plant.GetVelocitiesFromArray(model_instance, np.arange(plant.num_velocities(), dtype=float))
        )
        if q_index.size != n or v_index.size != n:
            raise ValueError(f"the instance has {q_index.size} positions, the chain {n} joints")
        self.q_order = np.array([int(np.flatnonzero(q_index == j.position_start())[0]) for j in chain])
        self.v_order = np.array([int(np.flatnonzero(v_index == j.velocity_start())[0]) for j in chain])
        # Geometry.
        self.R_off = np.zeros((n, 3, 3))
        self.p_off = np.zeros((n, 3))
        self.axis = np.zeros((n, 3))
        for i, joint in enumerate(chain):
            F = joint.frame_on_parent()
            X = (
                RigidTransform()
                if i == 0
                else plant.CalcRelativeTransform(ctx, chain[i - 1].frame_on_child(), F)
            )
            self.R_off[i] = X.rotation().matrix()
            self.p_off[i] = X.translation()
            a = np.asarray(joint.revolute_axis(), float)
            self.axis[i] = a / np.linalg.norm(a)
        R_WB0 = plant.CalcRelativeTransform(ctx, plant.world_frame(), chain[0].frame_on_parent()).rotation()
        self.gravity = R_WB0.inverse().multiply(np.asarray(plant.gravity_field().gravity_vector(), float))
        self.K = np.array([_skew(a) for a in self.axis])
        self.K2 = self.K @ self.K
        # Bodies lumped into each link, with their constant poses in B_i.
        groups = {}
        for b in plant.GetBodyIndices(model_instance):
            groups.setdefault(find(b), []).append(b)
        self._lumped = []
        for joint in chain:
            frame = joint.frame_on_child()
            bodies = [plant.get_body(b) for b in groups[find(joint.child_body().index())]]
            self._lumped.append(
                [
                    (body.index(), plant.CalcRelativeTransform(ctx, frame, body.body_frame()))
                    for body in bodies
                ]
            )
        self.link_body_index = [joint.child_body().index() for joint in chain]
        self._X_BM = [joint.frame_on_child().CalcPoseInBodyFrame(ctx) for joint in chain]
        # Actuators.
        actuators = {}
        for a in plant.GetJointActuatorIndices(model_instance):
            act = plant.get_joint_actuator(a)
            actuators[act.joint().index()] = act
        self.joint_index = [joint.index() for joint in chain]
        self.actuator_index = []
        self.effort_limit = np.full(n, np.inf)
        self.reflected_inertia = np.zeros(n)
        self.damping = np.zeros(n)
        for i, joint in enumerate(chain):
            act = actuators.get(joint.index())
            if act is None:
                raise ValueError(f"joint {joint.name()} has no actuator; VDC drives every joint of the chain")
            self.actuator_index.append(act.index())
            self.effort_limit[i] = act.effort_limit()
            self.reflected_inertia[i] = act.calc_reflected_inertia(ctx)
            self.damping[i] = joint.GetDampingVector(ctx)[0]

    def LinkSpatialInertias(self, plant, plant_context):
        """Per link, the SpatialInertia of the link and its welded bodies about B_i's origin,
        in B_i (from ``plant_context``'s parameters)."""
        out = []
        for lumped in self._lumped:
            m_sum, h_sum, I_sum = 0.0, np.zeros(3), np.zeros((3, 3))
            for index, X in lumped:
                M = plant.get_body(index).CalcSpatialInertiaInBodyFrame(plant_context)
                M = M.ReExpress(X.rotation()).Shift(-X.translation())
                m = M.get_mass()
                m_sum += m
                h_sum += m * np.asarray(M.get_com())
                I_sum += M.CalcRotationalInertia().CopyToFullMatrix3()
            mm = m_sum if m_sum > 0 else 1.0
            G = I_sum / mm
            out.append(
                SpatialInertia(
                    m_sum,
                    h_sum / mm,
                    UnitInertia(G[0, 0], G[1, 1], G[2, 2], G[0, 1], G[0, 2], G[1, 2]),
                    skip_validity_check=True,
                )
            )
        return out


def TrueParameters(plant, plant_context, model_instance=None, chain: typing.Optional[VdcChain] = None):
    """(theta (n, 13), theta_a (n, 4)) of ``plant``'s chain in ``plant_context``: Appendix
    B's 13-vector per link (welded bodies lumped in, about and in B_i, see VdcChain) and
    [J_m, k_c, k_v, c] per joint with J_m the actuator's reflected inertia (rotor inertia x
    gear ratio^2), k_v the joint's damping, k_c = c = 0 (the plant models no Coulomb
    friction). Give ``chain`` (a VdcChain or a controller's ``chain``) or ``model_instance``."""
    if chain is None:
        if model_instance is None:
            raise ValueError("TrueParameters needs model_instance or chain")
        chain = VdcChain(plant, model_instance, plant_context)
    theta = np.array(
        [ParametersFromSpatialInertia(M) for M in chain.LinkSpatialInertias(plant, plant_context)]
    )
    theta_a = np.zeros((chain.n, 4))
    for i in range(chain.n):
        theta_a[i, 0] = plant.get_joint_actuator(chain.actuator_index[i]).calc_reflected_inertia(
            plant_context
        )
        theta_a[i, 2] = plant.get_joint(chain.joint_index[i]).GetDampingVector(plant_context)[0]
    return theta, theta_a


class VirtualDecompositionController(LeafSystem):
    """Virtual decomposition control of a serial chain, paper 002 section 3 (eqs. 1-20).

    .. pydrake_system::

        name: VirtualDecompositionController
        input_ports:
        - state
        - desired_state
        - desired_acceleration
        output_ports:
        - torque
        - parameters
        - joint_parameters
        - fault

    Ports (n = the chain's joints, in the model instance's order of q and v, which is the
    order of its ``plant.get_state_output_port(instance)``):

    - ``state`` [q; v] (2n), ``desired_state`` [q_d; qdot_d] (2n), ``desired_acceleration``
      qddot_d (n; zero when unconnected).
    - ``torque`` tau_C of eq. 20 (n, in the instance's velocity order: what
      ``plant.get_applied_generalized_force_input_port()`` takes for a one-instance plant
      and the actuation port takes when the actuators follow the joints), clipped to the
      actuators' effort limits.
    - ``parameters`` theta_hat (13 n, link by link, Appendix B's order
      ``LINK_PARAMETER_NAMES``), ``joint_parameters`` theta_hat_a (4 n, [J_m, k_c, k_v, c]
      per joint), ``fault`` (1: 1 when the last sample was refused as non-finite, else 0).

    Every ``time_step`` h the controller samples its inputs and, with the estimates it
    holds, computes (all vectorised over the links, numpy only; no plant context):

    1. the kinematics of the chain (eqs. 1-6): link frame B_i = the child frame of joint i,
       ^{B_{i-1}}U_{B_i} (eq. 1) from the constant pose of F_i in B_{i-1} and the rotation
       about the joint's axis (the paper's z of eq. 6 is the axis a_i, [0; a_i] in the
       [linear; angular] order of eq. 3), and ^{B_i}V = J* qdot (eqs. 3-5). The recursion
       ^{B_i}V = ^{B_{i-1}}U_{B_i}^T ^{B_{i-1}}V + z qdot_i of eq. 6 is evaluated in its
       closed form through the base: omega_i = sum_{j<=i} a_j qdot_j, v_i = sum_{j<=i}
       (a_j qdot_j) x (o_i - o_j), then rotated into B_i;
    2. qdot_r = qdot_d + lambda (q_d - q) (eq. 7), qddot_r = qddot_d + lambda (qdot_d -
       qdot), ^{B_i}V_r = J* qdot_r (eq. 8) and its time derivative d/dt(^{B_i}V_r) (the
       derivative of the B_i-coordinates, with J* differentiated along the actual motion,
       as Zhu's recursion d/dt(^B V_r) = U^T d/dt(^A V_r) + d/dt(U^T) ^A V_r + z qddot_r);
    3. the required net force/moment of each link (eq. 9),
       ^{B_i}F*_r = Y_i theta_hat_i + K_si (^{B_i}V_r - ^{B_i}V), with Y_i theta_i =
       M_i d/dt(V_r) + C_i(omega_i) V_r + G_i in Zhu's form. Gravity enters as an upward
       acceleration -g of the base (B_0, welded to the world), so d/dt(V_r) carries it;
       M_i = [[m 1, -(h x)], [(h x), I_O]] (h = m r, I_O the inertia about B_i's origin)
       and C_i(omega) = [[m (omega x), -(omega x)(h x)], [(h x)(omega x), -((I_O omega) x)]],
       skew-symmetric, so that with V_r = V the law is the link's Newton-Euler equation.
       theta_i is Appendix B's 13-vector; Y_i (6x13) = Y_i^std T with T the constant map
       from the 13 to the standard 10 (m, h, I_O) (I_O,xx = theta_11 + theta_6 + theta_7,
       I_O,xy = -theta_8, ...);
    4. the required forces at the cuts from the tip to the base (eq. 13), in closed form:
       ^{B_i}F_r = sum_{k>=i} ^{B_i}U_{B_k} ^{B_k}F*_r, summed in the base and shifted, and
       tau_air = z^T ^{B_i}F_r (eq. 19);
    5. the joint's net torque tau*_ir = Y_ai theta_hat_ai + k_ai (qdot_ir - qdot_i) (eqs.
       14, 15, 18), Y_ai = [qddot_ir, tanh(qdot_ir / eps), qdot_ir, 1]: a smooth sign with
       eps = ``coulomb_velocity`` replaces sign() (no chattering at rest);
    6. tau_C = tau*_r + tau_ar (eq. 20), clipped to the effort limits (a clipped sample is
       counted, ``GetSaturationCount``);
    7. the adaptation (eqs. 10-12, 16-17): s_i = Y_i^T (V_r - V), s_ai = Y_ai^T (qdot_ir -
       qdot_i), theta_hat <- clip(theta_hat + h rho s, a, b): explicit Euler of eq. 12
       followed by the projection onto [a, b], the discrete form of P (K = 0 at a bound
       when s points outward). With ``check_physical_validity`` (not in the paper: the
       13 parameters hold more than a body's 10 and, unexcited, drift out of what a rigid
       body can be) a link whose updated estimate is not physically valid (its
       pseudo-inertia [[Sigma_O, m r], [m r^T, m]] not positive semidefinite) is repaired
       with its mass and first moments kept: the negative eigenvalues of its central
       second moment Sigma_c = Sigma_O - m r r^T are raised to a small positive floor,
       the added positive semidefinite matrix going into theta_5..theta_10 (the only
       entries of Sigma_O they alone set), then clipped to the bounds; if that is still
       invalid (tight user bounds) the link takes the longest valid step among 1/2 ..
       1/16 of its update, else keeps its estimate. Such samples are counted
       (``GetValidityLimitCount``). The estimates thus stay valid for
       ``WriteParametersToPlant`` and a computed-torque baseline.

    The outputs are state (a zero-order hold, the paper's 1 ms update): over [t_k,
    t_{k+1}) the torque computed from the samples at t_k; a discrete plant updating at the
    same instants applies it one step later. Before the first update the torque is 0.

    Parameters and bounds. The initial estimates default to the plant's own (nominal)
    parameters (``TrueParameters``); pass ``initial_parameters`` (n x 13) /
    ``initial_joint_parameters`` (n x 4) to start elsewhere (e.g. 50 % off). The bounds a, b
    (eqs. 10, 16) default around the nominal values, f = ``bound_fraction``, l =
    ``length_scale``: mass in [(1 - min(f, 0.99)) m, (1 + f) m]; first moments +- (f |.| +
    f m l); second moments and products +- (f |.| + f m l^2) (diagonal inertias and
    m r^2 terms kept >= 0), widened so that theta_5..theta_10 can reach h h^T / m for
    any first moment h and mass in their bounds (room for the validity repair); J_m in
    [(1 - min(f, 0.99)) J, (1 + f) J]; k_c in [0, friction_max]; k_v in [0, (1 + f) k_v +
    friction_max]; c in [-friction_max, friction_max]. Explicit ``lower``/``upper`` (n x 13)
    and ``joint_lower``/``joint_upper`` (n x 4) replace them; lower > upper, or an initial
    estimate outside its bounds, is refused.

    Safe states. A non-finite sample (any input) is refused: the torque output keeps the
    last torque (zero before the first good sample), the estimates are held, ``fault``
    is 1 and the sample is counted (``GetFaultCount``); control resumes at the next good
    sample. A non-finite torque from finite inputs (not expected) is handled the same way.

    Not modelled: the paper's outer admittance loop (eqs. 21-25) and an external wrench
    input (a measured end-effector wrench would enter eq. 13 at the tip); leave them to the
    diagram.

    Args:
        plant: a finalized MultibodyPlant (read at construction only).
        model_instance: the chain's model instance.
        params: VdcParams.
        initial_parameters, initial_joint_parameters, lower, upper, joint_lower,
            joint_upper: see above.
        plant_context: the plant context to read geometry and nominal parameters from
            (default: a default context).

    References:
        Zhu W.-H., Virtual Decomposition Control, Springer 2010 (the formulation of eqs.
        1-20); Wensing, Kim, Slotine, Linear matrix inequalities for physically consistent
        inertial parameter identification, IEEE RA-L 2017 (the validity test).
    """

    def __init__(
        self,
        plant,
        model_instance,
        params: VdcParams = VdcParams(),
        initial_parameters=None,
        initial_joint_parameters=None,
        lower=None,
        upper=None,
        joint_lower=None,
        joint_upper=None,
        plant_context=None,
    ):
        super().__init__()
        if not isinstance(params, VdcParams):
            raise ValueError(f"params must be a VdcParams, got {type(params).__name__}")
        self._params = params
        chain = VdcChain(plant, model_instance, plant_context)
        self._chain = chain
        n = chain.n
        self._n = n
        ctx = plant.CreateDefaultContext() if plant_context is None else plant_context
        nominal, nominal_a = TrueParameters(plant, ctx, model_instance, chain)
        self._nominal, self._nominal_a = nominal, nominal_a
        lo_def, hi_def, lo_a_def, hi_a_def = self._default_bounds(nominal, nominal_a)
        self._lo = self._matrix("lower", lower, lo_def, 13)
        self._hi = self._matrix("upper", upper, hi_def, 13)
        self._lo_a = self._matrix("joint_lower", joint_lower, lo_a_def, 4)
        self._hi_a = self._matrix("joint_upper", joint_upper, hi_a_def, 4)
        self._check_bounds("lower", "upper", self._lo, self._hi, LINK_PARAMETER_NAMES)
        self._check_bounds("joint_lower", "joint_upper", self._lo_a, self._hi_a, JOINT_PARAMETER_NAMES)
        theta0 = self._matrix("initial_parameters", initial_parameters, nominal, 13)
        theta_a0 = self._matrix("initial_joint_parameters", initial_joint_parameters, nominal_a, 4)
        self._check_inside("initial_parameters", theta0, self._lo, self._hi, LINK_PARAMETER_NAMES)
        self._check_inside(
            "initial_joint_parameters", theta_a0, self._lo_a, self._hi_a, JOINT_PARAMETER_NAMES
        )
        if params.check_physical_validity:
            valid = _physically_valid(theta0 @ _T.T)
            if not valid.all():
                i = int(np.flatnonzero(~valid)[0])
                raise ValueError(
                    f"initial_parameters[{i}] ({chain.link_names[i]}) is not a physically valid "
                    "rigid body (mass > 0, principal moments >= 0 obeying the triangle inequality)"
                )
        # Gains.
        self._lambda = params.Broadcast("lambda_gain", n, 1)[:, 0]
        self._ks = params.Broadcast("k_s", n, 6)
        self._ka = params.Broadcast("k_a", n, 1)[:, 0]
        self._rho = params.Broadcast("rho", n, 13)
        self._rho_a = params.Broadcast("rho_a", n, 4)
        self._inv_eps = 1.0 / params.coulomb_velocity
        self._h = params.time_step
        self._check_valid = bool(params.check_physical_validity)
        self._ks_lin = self._ks[:, :3].copy()
        self._ks_ang = self._ks[:, 3:].copy()
        self._hrho = self._h * self._rho
        self._hrho_a = self._h * self._rho_a
        # Constants and buffers of _compute.
        self._L = np.tril(np.ones((n, n)))
        self._LT = self._L.T.copy()
        self._Ls = np.tril(np.ones((n, n)), -1)
        self._RB = np.concatenate(
            [
                chain.R_off.reshape(n, 1, 9),
                (chain.R_off @ chain.K).reshape(n, 1, 9),
                (chain.R_off @ chain.K2).reshape(n, 1, 9),
            ],
            axis=1,
        )
        self._scan = tuple(2**k for k in range((n - 1).bit_length()))  # 1, 2, 4, ... < n
        self._axis_p = np.zeros((n, 3, 2))
        self._axis_p[:, :, 0] = chain.axis
        self._axis_p[:-1, :, 1] = chain.p_off[1:]
        self._axis_col = chain.axis[:, :, None].copy()
        self._p0 = chain.p_off[0].copy()
        self._gravity = np.asarray(chain.gravity, float).copy()
        self._ks6 = np.hstack([self._ks_ang, self._ks_lin])
        self._qv = np.zeros((n, 3))
        self._coef = np.ones((n, 1, 3))
        self._XT = np.zeros((n, 6, 6))
        self._S = np.zeros((n, 6))
        self._W = np.zeros((n, 18))
        self._W3 = self._W.reshape(n, 3, 6)
        self._phi = np.zeros((n, 24))
        self._phi_outer = self._phi[:, 6:].reshape(n, 6, 3)
        assert np.shares_memory(self._phi_outer, self._phi) and np.shares_memory(self._W3, self._W)
        self._ya = np.ones((n, 4))
        self._terms = np.zeros((n, 11))
        self._zero_n = np.zeros(n)
        self._zero_1 = np.zeros(1)
        self._one_1 = np.ones(1)
        # Ports.
        self._state = self.DeclareVectorInputPort("state", 2 * n)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._desired_acceleration = self.DeclareVectorInputPort("desired_acceleration", n)
        self._torque = self.DeclareDiscreteState(n)
        self._theta = self.DeclareDiscreteState(theta0.reshape(-1))
        self._theta_a = self.DeclareDiscreteState(theta_a0.reshape(-1))
        self._fault = self.DeclareDiscreteState(1)
        self._counters = self.DeclareDiscreteState(3)  # [faults, saturated samples, validity-limited]
        self.DeclareStateOutputPort("torque", self._torque)
        self.DeclareStateOutputPort("parameters", self._theta)
        self.DeclareStateOutputPort("joint_parameters", self._theta_a)
        self.DeclareStateOutputPort("fault", self._fault)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._h, offset_sec=0.0, update=self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # one step on demand (tests, timing)
        # Instance order <-> chain order.
        self._q_order = chain.q_order
        self._v_order = chain.v_order
        self._identity_order = bool(
            np.array_equal(chain.q_order, np.arange(n)) and np.array_equal(chain.v_order, np.arange(n))
        )
        self._v_inverse = np.argsort(chain.v_order)
        self._limit = chain.effort_limit if self._identity_order else chain.effort_limit[self._v_inverse]
        self._neg_limit = -self._limit

    # ----------------------------------------------------------------------------------
    # Construction helpers.
    def _default_bounds(self, nominal, nominal_a):
        p = self._params
        f, lf = p.bound_fraction, min(p.bound_fraction, 0.99)
        m = nominal[:, :1]
        l = p.length_scale  # noqa: E741
        width = f * np.abs(nominal)
        width[:, 1:4] += f * m * l
        width[:, 4:] += f * m * l**2
        lo, hi = nominal - width, nominal + width
        lo[:, 0], hi[:, 0] = (1 - lf) * nominal[:, 0], (1 + f) * nominal[:, 0]
        lo[:, 4:7] = np.maximum(lo[:, 4:7], 0.0)
        lo[:, 10:13] = np.maximum(lo[:, 10:13], 0.0)
        # Room for the validity repair (_ValidStep): Sigma_O must reach h h^T / m anywhere
        # in the first moments' and the mass's bounds.
        h_max = np.maximum(np.abs(lo[:, 1:4]), np.abs(hi[:, 1:4]))
        hh = h_max[:, :, None] * h_max[:, None, :] / lo[:, :1, None]
        need = np.column_stack([hh[:, 0, 0], hh[:, 1, 1], hh[:, 2, 2], hh[:, 0, 1], hh[:, 0, 2], hh[:, 1, 2]])
        need += width[:, 4:10]
        hi[:, 4:10] = np.maximum(hi[:, 4:10], nominal[:, 4:10] + need)
        lo[:, 7:10] = np.minimum(lo[:, 7:10], nominal[:, 7:10] - need[:, 3:])
        fm = p.friction_max
        lo_a = np.column_stack(
            [(1 - lf) * nominal_a[:, 0], np.zeros(self._n), np.zeros(self._n), -fm * np.ones(self._n)]
        )
        hi_a = np.column_stack(
            [
                (1 + f) * nominal_a[:, 0],
                fm * np.ones(self._n),
                (1 + f) * nominal_a[:, 2] + fm,
                fm * np.ones(self._n),
            ]
        )
        return lo, hi, lo_a, hi_a

    def _matrix(self, name, value, default, width) -> np.ndarray:
        if value is None:
            return np.array(default, dtype=float)
        try:
            a = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a {self._n}x{width} array of numbers, got {value!r}") from None
        if a.shape == (self._n * width,):
            a = a.reshape(self._n, width)
        if a.shape != (self._n, width):
            raise ValueError(f"{name} must be {self._n}x{width} (one row per link), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = np.argwhere(~np.isfinite(a))[0]
            raise ValueError(f"{name}[{bad[0]}][{bad[1]}] must be finite, got {a[tuple(bad)]}")
        return a

    def _check_bounds(self, lo_name, hi_name, lo, hi, names):
        bad = np.argwhere(lo > hi)
        if bad.size:
            i, k = bad[0]
            raise ValueError(
                f"{lo_name}[{i}][{k}] ({self._chain.link_names[i]}, {names[k]}) = {lo[i, k]:g} must be <= "
                f"{hi_name}[{i}][{k}] = {hi[i, k]:g}"
            )

    def _check_inside(self, name, x, lo, hi, names):
        bad = np.argwhere((x < lo) | (x > hi))
        if bad.size:
            i, k = bad[0]
            raise ValueError(
                f"{name}[{i}][{k}] ({self._chain.link_names[i]}, {names[k]}) must be in "
                f"[{lo[i, k]:g}, {hi[i, k]:g}], got {x[i, k]:g}"
            )

    # ----------------------------------------------------------------------------------
    @property
    def params(self) -> VdcParams:
        return self._params

    @property
    def chain(self) -> VdcChain:
        """The chain's geometry (plain numpy), joint and link names."""
        return self._chain

    def NominalParameters(self):
        """(theta (n, 13), theta_a (n, 4)) of the plant the controller was built from."""
        return self._nominal.copy(), self._nominal_a.copy()

    def Bounds(self):
        """(lower, upper, joint_lower, joint_upper) of eqs. 10 and 16."""
        return self._lo.copy(), self._hi.copy(), self._lo_a.copy(), self._hi_a.copy()

    def ComputeTorque(self, x, x_d, qdd_d, theta, theta_a):
        """One evaluation of eqs. 1-20 in the instance's order: (tau (n, unclipped), s (n,
        13), s_a (n, 4)). ``theta`` (n, 13), ``theta_a`` (n, 4)."""
        n = self._n
        x = np.asarray(x, float)
        x_d = np.asarray(x_d, float)
        qdd_d = np.asarray(qdd_d, float)
        if x.shape != (2 * n,) or x_d.shape != (2 * n,) or qdd_d.shape != (n,):
            raise ValueError(
                f"state and desired_state must have {2 * n} entries and desired_acceleration {n}, got "
                f"{x.shape}, {x_d.shape}, {qdd_d.shape}"
            )
        if self._identity_order:
            q, v, q_d, v_d = x[:n], x[n:], x_d[:n], x_d[n:]
        else:
            qo, vo = self._q_order, self._v_order
            q, v, q_d, v_d, qdd_d = x[:n][qo], x[n:][vo], x_d[:n][qo], x_d[n:][vo], qdd_d[vo]
        tau, s, s_a = self._compute(q, v, q_d, v_d, qdd_d, theta, theta_a)
        if not self._identity_order:
            tau = tau[self._v_inverse]
        return tau, s, s_a

    def _compute(self, q, v, q_d, v_d, qdd_d, theta, theta_a):
        """Eqs. 1-20 in chain order (see the class docstring), in spatial vectors
        ([angular; linear]) about the base's origin, in the base's coordinates: every link at
        once in a few stacked products (about 40 numpy calls), buffers allocated once.

        Joint j's axis is S_j = [a_j; o_j x a_j], V_i = sum_{j<=i} S_j qdot_j (and V_ri with
        qdot_r), d/dt S_j = V_j x S_j (the spatial cross product), so the required
        acceleration is A_ri = sum_{j<=i} (V_j x S_j) qdot_rj + S_j qddot_rj, less the base's
        g. The motion transform X_i = [[R^T, 0], [-R^T (o x), R^T]] carries them into B_i;
        eq. 9's law and eq. 11's signal are the bilinear maps _CF, _CS of the features there
        (see _LinkLaw); the net forces go back to the base's origin by X_i^T, their suffix
        sums are the cut forces (eq. 13) and tau_air = S_i . F_ri (eq. 19)."""
        n = self._n
        L, LT = self._L, self._LT
        lam = self._lambda
        qv = self._qv  # [v, qdot_r, qddot_r] (n, 3)
        qv[:, 0] = v
        np.multiply(lam, q_d - q, out=qv[:, 1])
        qv[:, 1] += v_d  # eq. 7
        vr = qv[:, 1]
        np.multiply(lam, v_d - v, out=qv[:, 2])
        qv[:, 2] += qdd_d
        ar = qv[:, 2]
        # Eqs. 1-2: ^{B_{i-1}}R_{B_i} = R_off + sin q R_off K + (1 - cos q) R_off K^2, and the
        # frames in the base (a prefix product, log2 n stacked steps).
        coef = self._coef  # [1, sin q, 1 - cos q]
        np.sin(q, out=coef[:, 0, 1])
        np.cos(q, out=coef[:, 0, 2])
        np.subtract(1.0, coef[:, 0, 2], out=coef[:, 0, 2])
        R = np.matmul(coef, self._RB).reshape(n, 3, 3)
        for d in self._scan:
            R[d:] = R[:-d] @ R[d:]
        AP = R @ self._axis_p  # [a_i, R_i p_off_{i+1}] in the base
        o = np.dot(self._Ls, AP[:, :, 1])
        o += self._p0  # the origins of B_i in the base
        XT = self._XT  # X_i^T = [[R, (o x) R], [0, R]]
        XT[:, :3, :3] = R
        XT[:, 3:, 3:] = R
        SoR = np.matmul(np.dot(o, _EPS9).reshape(n, 3, 3), R)
        XT[:, :3, 3:] = SoR
        S = self._S
        S[:, :3] = AP[:, :, 0]
        np.matmul(SoR, self._axis_col, out=S[:, 3:, None])
        # Eqs. 3-8: [V, V_r] of every link about the base's origin, then A_r.
        W = self._W  # [V, V_r, A_r] (n, 18)
        W[:, :12] = np.dot(L, (S[:, None, :] * qv[:, :2, None]).reshape(n, 12))
        Sdot = np.dot((W[:, :6, None] * S[:, None, :]).reshape(n, 36), _CRM)
        Sdot *= vr[:, None]
        Sdot += S * ar[:, None]
        W[:, 12:] = np.dot(L, Sdot)
        W[:, 15:] -= self._gravity
        B = self._W3 @ XT  # rows: X_i V, X_i V_r, X_i A_r in B_i
        # Eq. 9: Y_i theta_i + K_si (V_r - V); eq. 11's s_i = Y_i^T (V_r - V).
        phi = self._phi
        phi[:, :6] = B[:, 2]
        np.multiply(B[:, 0, :, None], B[:, 1, None, :3], out=self._phi_outer)
        dV = B[:, 1] - B[:, 0]
        Y = np.dot(phi, _CY).reshape(n, 6, 13)
        F = np.matmul(Y, theta[:, :, None])[:, :, 0]
        F += self._ks6 * dV
        s = np.matmul(dV[:, None, :], Y)[:, 0]
        # Eqs. 13, 19: the net forces about the base's origin, summed from the tip.
        Fc = np.dot(LT, np.matmul(XT, F[:, :, None])[:, :, 0])
        # Eqs. 14, 15, 18, 20.
        ya = self._ya
        ya[:, 0] = ar
        np.multiply(vr, self._inv_eps, out=ya[:, 1])
        np.tanh(ya[:, 1], out=ya[:, 1])
        ya[:, 2] = vr
        dvr = vr - v
        terms = self._terms  # [S_i * F_ri (6), Y_ai * theta_ai (4), k_ai dqdot_r]
        np.multiply(S, Fc, out=terms[:, :6])
        np.multiply(ya, theta_a, out=terms[:, 6:10])
        np.multiply(self._ka, dvr, out=terms[:, 10])
        return terms.sum(axis=1), s, ya * dvr[:, None]

    def _update(self, context, discrete_state):
        n = self._n
        x = self._state.Eval(context)
        x_d = self._desired_state.Eval(context)
        qdd_d = (
            self._desired_acceleration.Eval(context)
            if self._desired_acceleration.HasValue(context)
            else self._zero_n
        )
        theta = context.get_discrete_state(self._theta).get_value().reshape(n, 13)
        theta_a = context.get_discrete_state(self._theta_a).get_value().reshape(n, 4)
        # A finite sum has finite terms; a non-finite one is looked at term by term.
        ok = math.isfinite(x.sum() + x_d.sum() + qdd_d.sum()) or (
            np.isfinite(x).all() and np.isfinite(x_d).all() and np.isfinite(qdd_d).all()
        )
        if ok:
            tau, s, s_a = self.ComputeTorque(x, x_d, qdd_d, theta, theta_a)
            ok = math.isfinite(tau.sum() + s.sum() + s_a.sum())
        if not ok:
            counters = np.array(context.get_discrete_state(self._counters).get_value())
            counters[0] += 1
            discrete_state.set_value(self._fault, self._one_1)
            discrete_state.set_value(self._counters, counters)
            return  # torque and estimates held
        # discrete_state starts as a copy of the context's: the counters are written only
        # when one moves.
        counted = None
        clipped = np.minimum(np.maximum(tau, self._neg_limit), self._limit)
        if (clipped != tau).any():
            counted = np.array(context.get_discrete_state(self._counters).get_value())
            counted[1] += 1
        new = np.minimum(np.maximum(theta + self._hrho * s, self._lo), self._hi)  # eqs. 10-12
        if self._check_valid and not _all_valid(new):
            good = _rows_valid(new[:, 0], (new @ _TEJ).reshape(-1, 4, 4))  # the stack failed
            if not good.all():
                if counted is None:
                    counted = np.array(context.get_discrete_state(self._counters).get_value())
                counted[2] += 1
                bad = ~good
                new[bad] = self._ValidStep(theta[bad], new[bad], self._lo[bad], self._hi[bad])
        new_a = np.minimum(np.maximum(theta_a + self._hrho_a * s_a, self._lo_a), self._hi_a)  # eqs. 16-17
        discrete_state.set_value(self._torque, clipped)
        discrete_state.set_value(self._theta, new.reshape(-1))
        discrete_state.set_value(self._theta_a, new_a.reshape(-1))
        discrete_state.set_value(self._fault, self._zero_1)
        if counted is not None:
            discrete_state.set_value(self._counters, counted)

    @staticmethod
    def _ValidStep(old: np.ndarray, new: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Rows of ``new`` (inside their bounds, not physically valid) made valid with m and
        m r kept: the central second moment Sigma_c = Sigma_O - h h^T / m gets its negative
        eigenvalues raised to 1e-6 of its largest (>= 1e-12 m), the added PSD matrix going
        into Sigma_O's entries theta_5..theta_10 (Sigma_O,xx = theta_5 + (theta_12 +
        theta_13 - theta_11) / 2, Sigma_O,xy = theta_8, ...), then clipped to [lo, hi];
        rows still invalid take _ShortenedStep from ``old`` (valid) toward ``new``."""
        theta = new.copy()
        pi = theta @ _T.T
        m = pi[:, 0]
        h = pi[:, 1:4]
        sigma = (pi @ _EJ).reshape(-1, 4, 4)[:, :3, :3] - h[:, :, None] * h[:, None, :] / m[:, None, None]
        w, U = np.linalg.eigh(sigma)
        floor = np.maximum(1e-6 * w[:, -1:], 1e-12 * m[:, None])
        D = (U * (np.maximum(w, floor) - w)[:, None, :]) @ U.transpose(0, 2, 1)
        theta[:, 4:7] += np.diagonal(D, axis1=1, axis2=2)
        theta[:, 7] += D[:, 0, 1]
        theta[:, 8] += D[:, 0, 2]
        theta[:, 9] += D[:, 1, 2]
        theta = np.clip(theta, lo, hi)
        still = (
            ~_physically_valid(theta @ _T.T) if not _all_valid(theta) else np.zeros(len(theta), dtype=bool)
        )
        if still.any():
            theta[still] = VirtualDecompositionController._ShortenedStep(old[still], new[still])
        return theta

    @staticmethod
    def _ShortenedStep(old: np.ndarray, new: np.ndarray, halvings: int = 4) -> np.ndarray:
        """Per row, old + 2^-k (new - old) for the smallest k <= ``halvings`` that is
        physically valid, else old (which is valid: the estimates start valid and only
        valid steps are taken). Both ends inside the box bounds, so is every point between."""
        out = old.copy()
        pending = np.ones(len(old), dtype=bool)
        step = new - old
        for k in range(1, halvings + 1):
            trial = old[pending] + 0.5**k * step[pending]
            ok = _physically_valid(trial @ _T.T)
            rows = np.flatnonzero(pending)[ok]
            out[rows] = trial[ok]
            pending[rows] = False
            if not pending.any():
                break
        return out

    # ----------------------------------------------------------------------------------
    def GetParameterEstimates(self, context) -> dict:
        """{link name: theta_hat_i (13)} and, under "joints", {joint name: theta_hat_ai (4)}."""
        theta = context.get_discrete_state(self._theta).value().reshape(self._n, 13)
        theta_a = context.get_discrete_state(self._theta_a).value().reshape(self._n, 4)
        out = {name: theta[i].copy() for i, name in enumerate(self._chain.link_names)}
        out["joints"] = {name: theta_a[i].copy() for i, name in enumerate(self._chain.joint_names)}
        return out

    def GetParameterArrays(self, context):
        """(theta_hat (n, 13), theta_hat_a (n, 4))."""
        return (
            context.get_discrete_state(self._theta).value().reshape(self._n, 13).copy(),
            context.get_discrete_state(self._theta_a).value().reshape(self._n, 4).copy(),
        )

    def SetParameterEstimates(self, context, theta, theta_a=None) -> None:
        """Sets theta_hat (n x 13) and optionally theta_hat_a (n x 4) in ``context`` (inside
        their bounds, else ValueError)."""
        theta = self._matrix("theta", theta, None, 13)
        self._check_inside("theta", theta, self._lo, self._hi, LINK_PARAMETER_NAMES)
        context.SetDiscreteState(int(self._theta), theta.reshape(-1))
        if theta_a is not None:
            theta_a = self._matrix("theta_a", theta_a, None, 4)
            self._check_inside("theta_a", theta_a, self._lo_a, self._hi_a, JOINT_PARAMETER_NAMES)
            context.SetDiscreteState(int(self._theta_a), theta_a.reshape(-1))

    def EstimatedSpatialInertias(self, context) -> list:
        """Per link, the estimate as a Drake SpatialInertia about B_i's origin, in B_i (the
        joint's child frame; with welded bodies lumped in)."""
        theta = context.get_discrete_state(self._theta).value().reshape(self._n, 13)
        return [SpatialInertiaFromParameters(t) for t in theta]

    def WriteParametersToPlant(self, plant, plant_context, context) -> None:
        """Writes the estimated link inertias into ``plant_context`` (a plant built from the
        same model, e.g. a computed-torque baseline's): each link body gets the lumped
        estimate, shifted to its body frame, and the bodies welded to it get zero mass and
        inertia (their share is in the estimate); the actuators' reflected inertia is not
        written (Drake's rotor inertia is a model parameter, not a context one)."""
        ch = self._chain
        for i, M in enumerate(self.EstimatedSpatialInertias(context)):
            X_BM = ch._X_BM[i]
            M_B = M.ReExpress(X_BM.rotation()).Shift(-X_BM.translation())
            for index, _ in ch._lumped[i]:
                body = plant.get_body(index)
                if index == ch.link_body_index[i]:
                    body.SetSpatialInertiaInBodyFrame(plant_context, M_B)
                else:
                    body.SetSpatialInertiaInBodyFrame(plant_context, SpatialInertia.Zero())

    def GetFaultCount(self, context) -> int:
        """Samples refused as non-finite (torque and estimates held)."""
        return int(context.get_discrete_state(self._counters).value()[0])

    def GetSaturationCount(self, context) -> int:
        """Samples whose torque was clipped to the effort limits."""
        return int(context.get_discrete_state(self._counters).value()[1])

    def GetValidityLimitCount(self, context) -> int:
        """Samples in which a link's adaptation step was shortened or refused to keep its
        estimate physically valid."""
        return int(context.get_discrete_state(self._counters).value()[2])
