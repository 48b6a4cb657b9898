"""Kinematics of the 3-PRS ankle rehabilitation robot of paper 001 (section 3.1, eqs. 1-3).

Geometry (paper 001 sections 3.1 and 5.1; the paper gives no dimensions, so the values in
``Ankle3PrsGeometry`` are choices plausible for an ankle robot, listed there):

- Base frame A (the paper's fixed frame, put here at the centre of the base, not at leg 1):
  origin on the base's top surface at the centre of the equilateral triangle of the rails,
  z up. Leg n (n = 1, 2, 3) stands at azimuth theta_n = -90, 30, 150 degrees: leg 1 under the
  heel (-y), legs 2 and 3 under the forefoot. The foot points along +y.
- Leg n: a vertical rail at horizontal position R_b u_n (u_n = [cos theta_n, sin theta_n, 0]);
  the actuated prismatic coordinate q_n (paper's q1, q6, q8) is the height of the revolute axis
  B_n measured from its home height b0 (as an incremental encoder zeroed at the home pose):
  B_n = R_b u_n + (b0 + q_n) e_z.
- A coupling bar of length l_r (paper's l_r) from B_n to the spherical joint P_n; the revolute
  axis is horizontal and tangential, so the bar stays in the vertical plane through the base's
  centre and u_n. Its angle alpha_n (paper's q2, q7, q9) is measured from the vertical, positive
  when the bar leans inward: P_n = B_n + l_r (cos alpha_n e_z - sin alpha_n u_n).
- Platform frame P_m at the centre of the triangle of spherical joints (circumradius R_p,
  side l_m = sqrt(3) R_p, the paper's l_m); P_n = p + R r_n with r_n = R_p u_n.
- Orientation R = Rz(phi) Ry(beta) Rx(gamma) (Drake's RollPitchYaw(gamma, beta, phi)):
  roll gamma about x (the foot's medio-lateral axis: +gamma = dorsiflexion, Table 1), pitch
  beta about y (the foot's long axis: +beta = inversion of a right foot), yaw phi about z.
- Task coordinates: pose = [z, beta, gamma] (heave, pitch, roll). The 3-PRS constraint that
  every P_n stays in its leg's vertical plane fixes the parasitic motions, in closed form:
  tan(phi) = sin(beta) sin(gamma) / (cos(beta) + cos(gamma)), x = (2/3) sum_n s_n g_n,
  y = -(2/3) sum_n c_n g_n with g_n = R_p (-r11 c s - r12 s^2 + r21 c^2 + r22 c s)_n,
  c_n = cos theta_n, s_n = sin theta_n (derived from v_n . P_n = 0, v_n = e_z x u_n). They do
  not depend on z.

Velocity (paper eq. 3): dotting eq. 2 with the bar's unit vector w_n = u_{B_n P_n} and
differentiating gives, with twist [v; omega] of P_m (linear first, as in the paper, NOT Drake's
SpatialVelocity order [omega; v]), J_x [v; omega] = J_q qdot with J_x rows
[w_n^T, (R r_n x w_n)^T] and J_q = diag(w_n . e_z). J_m (eq. 4) maps [zdot, betadot, gammadot]
to [v; omega] (it holds the parasitic derivatives and the Euler-rate-to-omega map), so eq. 5
gives J_x J_m posedot = J_q qdot: ``inverse_velocity_map = J_q^-1 J_x J_m`` (task to actuated)
and ``forward_velocity_map = (J_x J_m)^-1 J_q`` (actuated to task).

Actuators (section 5.1): ball screw of lead L = 20 mm driven by an Aerotech BMS465 AH
servomotor, continuous stall torque 2.86 Nm and peak 11.43 Nm. Through an ideal screw
(efficiency 1, a choice) the linear force is F = 2 pi tau / L: 898.5 N continuous, 3590.8 N
peak. The SDF uses the peak force as the actuator effort limit.
"""

import dataclasses as dc
import math

import numpy as np

#: Leg azimuths theta_n (rad) in the base frame: leg 1 under the heel, legs 2, 3 forward.
LEG_ANGLES = np.deg2rad([-90.0, 30.0, 150.0])
#: Joint names in the SDF: actuated prismatic (paper q1, q6, q8) and passive revolute
#: (paper q2, q7, q9) joints of legs 1..3; ball joint (paper q3, q4, q5) at P1.
PRISMATIC_JOINTS = ("leg1_prismatic", "leg2_prismatic", "leg3_prismatic")
REVOLUTE_JOINTS = ("leg1_revolute", "leg2_revolute", "leg3_revolute")
BALL_JOINT = "leg1_spherical"
PLATFORM_BODY = "platform"
BAR_BODIES = ("leg1_bar", "leg2_bar", "leg3_bar")
SENSOR_WELD = "sensor_weld"


def BallScrewForce(motor_torque: float, lead: float) -> float:
    """Linear force (N) of an ideal ball screw of ``lead`` (m/rev) under ``motor_torque`` (Nm)."""
    return 2.0 * math.pi * motor_torque / lead


@dc.dataclass(frozen=True)
class Ankle3PrsGeometry:
    """Dimensions of the 3-PRS (m, kg, Nm). Paper 001 gives only the lead and the motor
    limits (section 5.1) and the rest heave 0.3 m (section 5.2.3); the others are choices.

    Attributes:
        base_radius: R_b, horizontal distance of the rails from the base centre (choice).
        platform_radius: R_p, circumradius of the spherical joints (choice; l_m = sqrt(3) R_p).
        bar_length: l_r, length of the coupling bars (choice).
        home_heave: z of the home pose (paper 5.2.3: rest heave 0.3 m, roll = pitch = 0).
        stroke_lower, stroke_upper: prismatic travel about the home height (choice).
        lead: ball-screw lead (paper 5.1: 20 mm).
        motor_continuous_torque, motor_peak_torque: paper 5.1 (2.86 Nm, 11.43 Nm).
    """

    base_radius: float = 0.25
    platform_radius: float = 0.15
    bar_length: float = 0.20
    home_heave: float = 0.30
    stroke_lower: float = -0.10
    stroke_upper: float = 0.25
    lead: float = 0.020
    motor_continuous_torque: float = 2.86
    motor_peak_torque: float = 11.43

    def __post_init__(self):
        for name in (
            "base_radius",
            "platform_radius",
            "bar_length",
            "home_heave",
            "lead",
            "motor_continuous_torque",
            "motor_peak_torque",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        gap = self.base_radius - self.platform_radius
        if not abs(gap) < self.bar_length:
            raise ValueError(
                f"bar_length must exceed |base_radius - platform_radius| = {abs(gap)}, got {self.bar_length}"
            )
        if not self.stroke_lower < 0 < self.stroke_upper:
            raise ValueError(
                f"stroke must satisfy stroke_lower < 0 < stroke_upper, got "
                f"[{self.stroke_lower}, {self.stroke_upper}]"
            )
        if not self.motor_peak_torque >= self.motor_continuous_torque:
            raise ValueError(
                f"motor_peak_torque must be >= motor_continuous_torque "
                f"({self.motor_continuous_torque}), got {self.motor_peak_torque}"
            )

    @property
    def home_bar_angle(self) -> float:
        """alpha_0, the bars' lean from vertical at the home pose (rad)."""
        return math.asin((self.base_radius - self.platform_radius) / self.bar_length)

    @property
    def home_joint_height(self) -> float:
        """b0, height of the revolute axes B_n above the base at the home pose (q = 0)."""
        return self.home_heave - self.bar_length * math.cos(self.home_bar_angle)

    @property
    def platform_side(self) -> float:
        """l_m = sqrt(3) R_p, the distance between spherical joints (eq. 1)."""
        return math.sqrt(3.0) * self.platform_radius

    @property
    def continuous_force(self) -> float:
        """Continuous actuator force (N): 2 pi * 2.86 Nm / 20 mm = 898.5 N."""
        return BallScrewForce(self.motor_continuous_torque, self.lead)

    @property
    def peak_force(self) -> float:
        """Peak actuator force (N), the SDF's effort limit: 2 pi * 11.43 Nm / 20 mm = 3590.8 N."""
        return BallScrewForce(self.motor_peak_torque, self.lead)


@dc.dataclass(frozen=True)
class Ankle3PrsJacobian:
    """Velocity maps of the 3-PRS at one pose (paper 001 eqs. 3-5).

    Attributes:
        J_x: (3, 6) Cartesian Jacobian of eq. 3, columns [vx vy vz wx wy wz].
        J_q: (3, 3) diagonal joint Jacobian of eq. 3.
        J_m: (6, 3) map [zdot, betadot, gammadot] -> [v; omega] (eq. 4).
        inverse_velocity_map: (3, 3) qdot = J_q^-1 J_x J_m posedot.
        forward_velocity_map: (3, 3) posedot = (J_x J_m)^-1 J_q qdot (actuated to task).
    """

    J_x: np.ndarray
    J_q: np.ndarray
    J_m: np.ndarray
    inverse_velocity_map: np.ndarray
    forward_velocity_map: np.ndarray

    @property
    def condition_number(self) -> float:
        return float(np.linalg.cond(self.inverse_velocity_map))


def _rotation(phi, beta, gamma):
    """R = Rz(phi) Ry(beta) Rx(gamma), vectorised: inputs (T,), output (T, 3, 3)."""
    cf, sf = np.cos(phi), np.sin(phi)
    cb, sb = np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    R = np.empty(np.shape(phi) + (3, 3))
    R[..., 0, 0] = cf * cb
    R[..., 0, 1] = cf * sb * sg - sf * cg
    R[..., 0, 2] = cf * sb * cg + sf * sg
    R[..., 1, 0] = sf * cb
    R[..., 1, 1] = sf * sb * sg + cf * cg
    R[..., 1, 2] = sf * sb * cg - cf * sg
    R[..., 2, 0] = -sb
    R[..., 2, 1] = cb * sg
    R[..., 2, 2] = cb * cg
    return R


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class Ankle3PrsKinematics:
    """Inverse, forward and velocity kinematics of the 3-PRS of paper 001 (eqs. 1-5).

    Poses are [z, beta, gamma] (heave m, pitch rad, roll rad), shape (3,) or (T, 3); joint
    vectors q = [q1, q6, q8] (m, from the home height), same shapes. See the module docstring
    for frames and conventions.

    Args:
        geometry: the robot's dimensions (see Ankle3PrsGeometry).
    """

    def __init__(self, geometry: Ankle3PrsGeometry = Ankle3PrsGeometry()):
        self.geometry = geometry
        c, s = np.cos(LEG_ANGLES), np.sin(LEG_ANGLES)
        self._c, self._s = c, s
        self._c_list, self._s_list = [float(v) for v in c], [float(v) for v in s]
        self.u = np.stack([c, s, np.zeros(3)], axis=1)  # (3 legs, 3) radial unit vectors
        self.r_P = geometry.platform_radius * self.u  # spherical joints in the platform frame
        self.b_xy = geometry.base_radius * self.u  # rail positions (z = 0)
        self.home_pose = np.array([geometry.home_heave, 0.0, 0.0])

    # ----------------------------------------------------------------- helpers
    @staticmethod
    def _as_poses(pose, name="pose"):
        arr = np.asarray(pose, dtype=float)
        single = arr.ndim == 1
        arr2 = np.atleast_2d(arr)
        if arr2.ndim != 2 or arr2.shape[1] != 3:
            raise ValueError(f"{name} must have shape (3,) or (T, 3), got {arr.shape}")
        if not np.all(np.isfinite(arr2)):
            raise ValueError(f"{name} must be finite, got {arr}")
        return arr2, single

    def parasitic(self, pose):
        """The parasitic motions [x, y, phi] (m, m, rad) that follow from [z, beta, gamma].

        Closed form (module docstring); they depend on beta and gamma only. Shape like pose.
        """
        P, single = self._as_poses(pose)
        beta, gamma = P[:, 1], P[:, 2]
        phi = np.arctan2(np.sin(beta) * np.sin(gamma), np.cos(beta) + np.cos(gamma))
        R = _rotation(phi, beta, gamma)
        x, y = self._xy_from_rotation(R)
        out = np.stack([x, y, phi], axis=1)
        return out[0] if single else out

    def _xy_from_rotation(self, R):
        c, s, Rp = self._c, self._s, self.geometry.platform_radius
        g = Rp * (
            -R[..., 0, 0, None] * c * s
            - R[..., 0, 1, None] * s**2
            + R[..., 1, 0, None] * c**2
            + R[..., 1, 1, None] * c * s
        )  # (T, 3)
        x = (2.0 / 3.0) * np.sum(s * g, axis=-1)
        y = -(2.0 / 3.0) * np.sum(c * g, axis=-1)
        return x, y

    def platform_transform(self, pose):
        """Position p_AP (T, 3) and rotation R_AP (T, 3, 3) of the platform frame in A."""
        P, single = self._as_poses(pose)
        par = self.parasitic(P)
        p = np.stack([par[:, 0], par[:, 1], P[:, 0]], axis=1)
        R = _rotation(par[:, 2], P[:, 1], P[:, 2])
        return (p[0], R[0]) if single else (p, R)

    def spherical_points(self, pose):
        """Spherical-joint centres P_n in the base frame, shape (3, 3) or (T, 3, 3) [leg, xyz]."""
        P, single = self._as_poses(pose)
        p, R = self.platform_transform(P)
        pts = p[:, None, :] + np.einsum("tij,nj->tni", R, self.r_P)
        return pts[0] if single else pts

    # ----------------------------------------------------------------- inverse
    def _legs_from_points(self, pts, where="pose"):
        """(q, alpha) from spherical points (T, 3, 3); raises ValueError naming the leg."""
        g = self.geometry
        d = g.base_radius - np.einsum("tni,ni->tn", pts, self.u)  # inward horizontal reach
        ratio = d / g.bar_length
        bad = np.abs(ratio) >= 1.0
        if np.any(bad):
            t, n = np.argwhere(bad)[0]
            raise ValueError(
                f"{where} unreachable: leg {n + 1} coupling bar (l_r = {g.bar_length} m) "
                f"cannot span the horizontal distance {d[t, n]:.4f} m to its spherical joint "
                f"(sample {t})"
            )
        alpha = np.arcsin(ratio)
        q = pts[..., 2] - g.bar_length * np.cos(alpha) - g.home_joint_height
        self._check_stroke(q, f"{where} unreachable: leg {{leg}} prismatic joint would need q = {{q:.4f}} m")
        return q, alpha

    def _check_stroke(self, q, what: str) -> None:
        """Raises ValueError if a joint of q (T, 3) leaves the stroke; ``what`` is the
        message's start, formatted with the leg's number ``leg``, ``q`` and ``sample``."""
        g = self.geometry
        outside = (q < g.stroke_lower - 1e-12) | (q > g.stroke_upper + 1e-12)
        if np.any(outside):
            t, n = np.argwhere(outside)[0]
            raise ValueError(
                what.format(leg=n + 1, q=q[t, n], sample=t)
                + f", outside its stroke [{g.stroke_lower}, {g.stroke_upper}] m (sample {t})"
            )

    def inverse(self, pose):
        """Actuated joints q = [q1, q6, q8] (m) of pose [z, beta, gamma] (analytic).

        Vectorised over (T, 3). Raises ValueError naming the leg when a bar cannot reach or
        a prismatic joint would leave its stroke.
        """
        P, single = self._as_poses(pose)
        if single:
            q = self.inverse_one(float(P[0, 0]), float(P[0, 1]), float(P[0, 2]))
            if q is not None:
                return q
        try:
            q, _ = self._legs_from_points(self.spherical_points(P), where="pose")
        except ValueError as e:
            if not single:
                raise
            # the pose named only on failure: formatting it on every call costs more than the IK
            raise ValueError(str(e).replace("pose", f"pose {P[0]}", 1)) from None
        return q[0] if single else q

    def inverse_one(self, z: float, beta: float, gamma: float):
        """``inverse`` of one pose [z, beta, gamma] in scalar arithmetic (the 100 Hz
        command's path, several times faster than the vectorised one, the same to rounding):
        q (a (3,) array), or None when the pose is unreachable (``inverse`` then raises the
        message naming the leg)."""
        g = self.geometry
        sb, cb, sg, cg = math.sin(beta), math.cos(beta), math.sin(gamma), math.cos(gamma)
        phi = math.atan2(sb * sg, cb + cg)
        sf, cf = math.sin(phi), math.cos(phi)
        r00, r01 = cf * cb, cf * sb * sg - sf * cg  # the rows of R used (first two columns)
        r10, r11 = sf * cb, sf * sb * sg + cf * cg
        r20, r21 = -sb, cb * sg
        rp = g.platform_radius
        legs = list(zip(self._c_list, self._s_list, strict=True))
        gx = gy = 0.0
        for c, s in legs:  # the parasitic x, y (``_xy_from_rotation``)
            gn = rp * (-r00 * c * s - r01 * s * s + r10 * c * c + r11 * c * s)
            gx += s * gn
            gy += c * gn
        x, y = (2.0 / 3.0) * gx, -(2.0 / 3.0) * gy
        q = np.empty(3)
        for n, (c, s) in enumerate(legs):
            px = x + rp * (r00 * c + r01 * s)
            py = y + rp * (r10 * c + r11 * s)
            pz = z + rp * (r20 * c + r21 * s)
            ratio = (g.base_radius - (px * c + py * s)) / g.bar_length
            if not abs(ratio) < 1.0:
                return None
            qn = pz - g.bar_length * math.sqrt(1.0 - ratio * ratio) - g.home_joint_height
            if qn < g.stroke_lower - 1e-12 or qn > g.stroke_upper + 1e-12:
                return None
            q[n] = qn
        return q

    def passive_angles(self, pose):
        """Revolute angles alpha = [q2, q7, q9] (rad, bar lean from vertical, inward > 0)."""
        P, single = self._as_poses(pose)
        _, alpha = self._legs_from_points(self.spherical_points(P))
        return alpha[0] if single else alpha

    # ----------------------------------------------------------------- forward
    def _points_from_legs(self, q, alpha):
        g = self.geometry
        pts = self.b_xy - g.bar_length * np.sin(alpha)[:, None] * self.u
        pts = pts + (
            (g.home_joint_height + q + g.bar_length * np.cos(alpha))[:, None] * np.array([0.0, 0.0, 1.0])
        )
        return pts

    def closure_residual(self, q, alpha):
        """The loop-closure equations of paper 001 eq. 1, Gamma_1..3 (m), for one q and alpha."""
        pts = self._points_from_legs(np.asarray(q, float), np.asarray(alpha, float))
        lm = self.geometry.platform_side
        pairs = ((0, 1), (0, 2), (2, 1))
        return np.array([np.linalg.norm(pts[i] - pts[j]) - lm for i, j in pairs])

    def _forward_one(self, q, alpha0, tol, max_iter):
        g = self.geometry
        alpha = alpha0.copy()
        pairs = ((0, 1), (0, 2), (2, 1))
        lm = g.platform_side
        for _ in range(max_iter):
            pts = self._points_from_legs(q, alpha)
            dP = -g.bar_length * (
                np.cos(alpha)[:, None] * self.u + np.sin(alpha)[:, None] * np.array([0.0, 0.0, 1.0])
            )
            F = np.empty(3)
            J = np.zeros((3, 3))
            for k, (i, j) in enumerate(pairs):
                diff = pts[i] - pts[j]
                dist = np.linalg.norm(diff)
                F[k] = dist - lm
                e = diff / dist
                J[k, i] += e @ dP[i]
                J[k, j] -= e @ dP[j]
            if np.max(np.abs(F)) < tol:
                return alpha, pts
            alpha = alpha - np.linalg.solve(J, F)
        raise ValueError(
            f"forward kinematics did not converge for q = {q} (|Gamma| = "
            f"{np.max(np.abs(F)):.2e} m after {max_iter} Newton steps)"
        )

    def pose_from_points(self, pts):
        """[z, beta, gamma] and parasitic [x, y, phi] from the three spherical points (3, 3)."""
        centre = pts.mean(axis=0)
        H = (self.r_P - self.r_P.mean(axis=0)).T @ (pts - centre)
        U, _, Vt = np.linalg.svd(H)
        D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
        R = Vt.T @ D @ U.T
        beta = -math.asin(np.clip(R[2, 0], -1.0, 1.0))
        gamma = math.atan2(R[2, 1], R[2, 2])
        phi = math.atan2(R[1, 0], R[0, 0])
        return np.array([centre[2], beta, gamma]), np.array([centre[0], centre[1], phi])

    def forward(self, q, pose_guess=None, tol: float = 1e-13, max_iter: int = 50):
        """Platform pose [z, beta, gamma] of joints q, by Newton on eq. 1's Gamma = 0.

        The unknowns are the passive revolute angles; the start is IK of ``pose_guess``
        (default: the home pose). Vectorised over (T, 3); each row starts from the previous
        row's solution. Raises ValueError if q leaves the stroke or Newton fails.
        """
        Q, single = self._as_poses(q, name="q")
        out = np.empty_like(Q)
        self._check_stroke(Q, "q (leg {leg}) = {q} m")
        guess = self.home_pose if pose_guess is None else np.asarray(pose_guess, float)
        alpha = self.passive_angles(np.atleast_2d(guess)[0])
        for t, qt in enumerate(Q):
            alpha, pts = self._forward_one(qt, alpha, tol, max_iter)
            out[t], _ = self.pose_from_points(pts)
        return out[0] if single else out

    # ----------------------------------------------------------------- velocity
    def parasitic_derivatives(self, pose):
        """d[x, y, phi]/d[beta, gamma], shape (3, 2) for one pose (analytic)."""
        P, _ = self._as_poses(pose)
        beta, gamma = P[0, 1], P[0, 2]
        cb, sb, cg, sg = math.cos(beta), math.sin(beta), math.cos(gamma), math.sin(gamma)
        N, D = sb * sg, cb + cg
        den = N * N + D * D
        dphi = np.array([(cb * sg * D + N * sb) / den, (sb * cg * D + N * sg) / den])
        phi = math.atan2(N, D)
        Rz = _rotation(np.array(phi), np.array(0.0), np.array(0.0))
        Ry = _rotation(np.array(0.0), np.array(beta), np.array(0.0))
        Rx = _rotation(np.array(0.0), np.array(0.0), np.array(gamma))
        R = Rz @ Ry @ Rx
        ex, ey, ez = np.eye(3)
        dR_dphi = _skew(ez) @ R
        dR_dbeta = Rz @ _skew(ey) @ Ry @ Rx + dR_dphi * dphi[0]
        dR_dgamma = R @ _skew(ex) + dR_dphi * dphi[1]
        out = np.empty((3, 2))
        for k, dR in enumerate((dR_dbeta, dR_dgamma)):
            dx, dy = self._xy_from_rotation(dR[None])  # linear in R
            out[:, k] = [dx[0], dy[0], dphi[k]]
        return out

    def jacobian(self, pose) -> Ankle3PrsJacobian:
        """J_x, J_q (eq. 3), J_m (eq. 4) and the velocity maps of eq. 5 at one pose."""
        P, single = self._as_poses(pose)
        if not single and len(P) != 1:
            raise ValueError(f"jacobian takes one pose of shape (3,), got {np.shape(pose)}")
        pose1 = P[0]
        p, R = self.platform_transform(pose1)
        pts = self.spherical_points(pose1)
        _, alpha = self._legs_from_points(pts[None])
        alpha = alpha[0]
        w = np.cos(alpha)[:, None] * np.array([0.0, 0.0, 1.0]) - np.sin(alpha)[:, None] * self.u
        rho = pts - p
        J_x = np.hstack([w, np.cross(rho, w)])
        J_q = np.diag(w[:, 2])
        dpar = self.parasitic_derivatives(pose1)
        phi, beta = self.parasitic(pose1)[2], pose1[1]
        Rz = _rotation(np.array(phi), np.array(0.0), np.array(0.0))
        RzRy = _rotation(np.array(phi), np.array(beta), np.array(0.0))
        ez = np.array([0.0, 0.0, 1.0])
        # omega = ez phidot + Rz ey betadot + Rz Ry ex gammadot, phidot = dphi . [bdot, gdot]
        omega_beta = ez * dpar[2, 0] + Rz[:, 1]
        omega_gamma = ez * dpar[2, 1] + RzRy[:, 0]
        J_m = np.zeros((6, 3))
        J_m[2, 0] = 1.0
        J_m[0, 1:], J_m[1, 1:] = dpar[0], dpar[1]
        J_m[3:, 1], J_m[3:, 2] = omega_beta, omega_gamma
        JxJm = J_x @ J_m
        inv_map = np.linalg.solve(J_q, JxJm)
        fwd_map = np.linalg.solve(JxJm, J_q)
        return Ankle3PrsJacobian(J_x, J_q, J_m, inv_map, fwd_map)

    # ----------------------------------------------------------------- plant helpers
    def ball_joint_rpy(self, pose):
        """Roll-pitch-yaw of the ball joint at P1 (platform relative to bar 1, both frames
        aligned at the home pose), for setting the plant's state."""
        from pydrake.math import RollPitchYaw, RotationMatrix

        p, R_AP = self.platform_transform(pose)
        alpha = self.passive_angles(pose)
        a0 = self.geometry.home_bar_angle
        R_bar = _bar_rotation(LEG_ANGLES[0], alpha[0])
        R_bar_home = _bar_rotation(LEG_ANGLES[0], a0)
        # bar-1 frame orientation at alpha relative to its home orientation, then platform:
        R_F = R_bar @ R_bar_home.T  # parent joint frame F (aligned with A at home)
        return RollPitchYaw(RotationMatrix(R_F.T @ R_AP)).vector()


def _bar_rotation(theta, alpha):
    """World orientation of a bar frame: Rz(theta) then rotation by alpha about -y."""
    Rz = _rotation(np.array(theta), np.array(0.0), np.array(0.0))
    Ry = _rotation(np.array(0.0), np.array(-alpha), np.array(0.0))
    return Rz @ Ry


def SetAnkle3PrsPose(
    plant, context, model_instance, pose, kinematics: Ankle3PrsKinematics | None = None, velocities=True
):
    """Sets all nine joint coordinates of the 3-PRS in ``context`` to the closed-loop
    configuration of ``pose`` = [z, beta, gamma] (and zero velocities if ``velocities``)."""
    kin = kinematics or Ankle3PrsKinematics()
    q = kin.inverse(pose)
    alpha = kin.passive_angles(pose)
    a0 = kin.geometry.home_bar_angle
    for n in range(3):
        plant.GetJointByName(PRISMATIC_JOINTS[n], model_instance).set_translation(context, q[n])
        plant.GetJointByName(REVOLUTE_JOINTS[n], model_instance).set_angle(context, alpha[n] - a0)
    ball = plant.GetJointByName(BALL_JOINT, model_instance)
    ball.set_angles(context, kin.ball_joint_rpy(pose))
    if velocities:
        v = plant.GetVelocities(context, model_instance)
        plant.SetVelocities(context, model_instance, np.zeros_like(v))


def PlatformPoseFromPlant(plant, context, model_instance):
    """[z, beta, gamma] and parasitic [x, y, phi] of the platform frame in the base frame,
    from the plant (the base is welded to the world at the origin)."""
    from pydrake.math import RollPitchYaw

    X_WB = plant.GetFrameByName("base", model_instance).CalcPoseInWorld(context)
    X_WP = plant.GetFrameByName(PLATFORM_BODY, model_instance).CalcPoseInWorld(context)
    X_BP = X_WB.inverse() @ X_WP
    rpy = RollPitchYaw(X_BP.rotation())
    p = X_BP.translation()
    return np.array([p[2], rpy.pitch_angle(), rpy.roll_angle()]), np.array([p[0], p[1], rpy.yaw_angle()])


def LoopClosureGap(plant, context, model_instance, kinematics: Ankle3PrsKinematics | None = None) -> float:
    """Largest distance (m) between the two points of the loop-closing ball constraints
    (bar 2 and bar 3 ends vs. the platform's spherical joints P2, P3)."""
    kin = kinematics or Ankle3PrsKinematics()
    platform = plant.GetBodyByName(PLATFORM_BODY, model_instance)
    X_WP = platform.EvalPoseInWorld(context)
    gap = 0.0
    for n in (1, 2):
        bar = plant.GetBodyByName(BAR_BODIES[n], model_instance)
        p_end = bar.EvalPoseInWorld(context) @ np.array([0.0, 0.0, kin.geometry.bar_length])
        gap = max(gap, float(np.linalg.norm(p_end - X_WP @ kin.r_P[n])))
    return gap
