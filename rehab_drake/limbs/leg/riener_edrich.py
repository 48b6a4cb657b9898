"""Passive elastic joint moments of the lower limb: Riener and Edrich (1999).

R. Riener, T. Edrich, "Identification of passive elastic joint moments in the lower
extremities", *J. Biomech.* 32(5):539-544, 1999 (doi:10.1016/S0021-9290(99)00009-3). Ten
healthy subjects, relaxed; a double-exponential fit per joint in which the angles of the
adjacent joints enter through the bi-articular muscles (hamstrings, rectus femoris,
gastrocnemius). Angles in degrees, moments in N m, as published:

    M_hip   = exp(1.4655 - 0.0034 phi_K - 0.0750 phi_H)
              - exp(1.3403 - 0.0226 phi_K + 0.0305 phi_H) + 8.072
    M_knee  = exp(1.800 - 0.0460 phi_A - 0.0352 phi_K + 0.0217 phi_H)
              - exp(-3.971 - 0.0004 phi_A + 0.0495 phi_K - 0.0128 phi_H)
              - 4.820 + exp(2.220 - 0.150 phi_K)
    M_ankle = exp(2.1016 - 0.0843 phi_A - 0.0176 phi_K)
              - exp(-7.9763 + 0.1949 phi_A + 0.0008 phi_K) - 1.792

Sign conventions (the published ones, fixed by the coupling the paper describes, below):
phi_H hip flexion +, phi_K knee flexion +, phi_A ankle *plantarflexion* + (0 = foot at right
angles to the shank); each moment is + in the direction of its own angle (M_hip flexing,
M_knee flexing, M_ankle plantarflexing), so each law is restoring (dM/dphi < 0).

Where the constants come from, and the copies that disagree: the coefficients are those of
the paper's eqs. for hip, knee and ankle as restated by later users of the model. Copies
differ in two ways, and both were checked here against what the model must do:

- the sign of the ankle angle: copies written with dorsiflexion + flip the signs of every
  phi_A coefficient (and of the ankle moment). The published form is the one above, with
  plantarflexion +: then the knee's flexing moment grows with *dorsiflexion* (-0.0460 phi_A:
  the gastrocnemius, a knee flexor, is stretched by dorsiflexion), the ankle's
  plantarflexing moment grows with knee *extension* (-0.0176 phi_K: the gastrocnemius again),
  the hip's extending moment grows with knee extension (-0.0226 phi_K: the hamstrings) and
  the knee's flexing moment with hip flexion (+0.0217 phi_H: the hamstrings). The tests pin
  each of these directions;
- the digits of the knee's hyper-extension term: ``exp(2.220 - 0.150 phi_K)``; a copy with
  1.50 would give 9 N m at full extension and 1.7e4 N m at 5 deg of hyper-extension, not a
  passive moment. With 0.150 it gives 9.2 N m at 0 deg, 41 N m at -10 deg.

The tests pin the moments at a handful of postures to 1e-9 (computed from the formulas
above: what is pinned is this transcription) and the physiological checks listed.

In the leg of ``rehab_drake.limbs.leg`` (joint angles a, b, c of ``LegParams``): hip flexion
phi_H = seat_hip_flexion_deg - a (a seated patient with an upright trunk has 90 deg of hip
flexion with the thigh horizontal, a = 0), knee flexion phi_K = b, ankle plantarflexion
phi_A = c (foot flat at a + b + c = 90 deg, and at right angles to the shank when the
shank is vertical). The generalized torques on (a, b, c) are (-M_hip, M_knee, M_ankle).
"""

import numpy as np

#: (sign, constant, coefficients on (phi_H, phi_K, phi_A)) of each exponential term, and
#: the additive constant, per joint (hip, knee, ankle), as published (degrees, N m).
RIENER_EDRICH_TERMS = {
    "hip": (
        [(+1.0, 1.4655, (-0.0750, -0.0034, 0.0)), (-1.0, 1.3403, (0.0305, -0.0226, 0.0))],
        8.072,
    ),
    "knee": (
        [
            (+1.0, 1.800, (0.0217, -0.0352, -0.0460)),
            (-1.0, -3.971, (-0.0128, 0.0495, -0.0004)),
            (+1.0, 2.220, (0.0, -0.150, 0.0)),
        ],
        -4.820,
    ),
    "ankle": (
        [(+1.0, 2.1016, (0.0, -0.0176, -0.0843)), (-1.0, -7.9763, (0.0, 0.0008, 0.1949))],
        -1.792,
    ),
}

_JOINTS = ("hip", "knee", "ankle")


def RienerEdrichMoments(hip_flexion_deg, knee_flexion_deg, ankle_plantarflexion_deg) -> np.ndarray:
    """The passive moments [M_hip, M_knee, M_ankle] (N m) at the anatomical angles (deg),
    in the published conventions (module docstring). Broadcasts over arrays: the result has
    a leading axis of 3."""
    phi = np.broadcast_arrays(
        np.asarray(hip_flexion_deg, float),
        np.asarray(knee_flexion_deg, float),
        np.asarray(ankle_plantarflexion_deg, float),
    )
    out = []
    for joint in _JOINTS:
        terms, constant = RIENER_EDRICH_TERMS[joint]
        m = np.full(phi[0].shape, constant)
        for sign, c0, coef in terms:
            m = m + sign * np.exp(c0 + coef[0] * phi[0] + coef[1] * phi[1] + coef[2] * phi[2])
        out.append(m)
    return np.array(out)


def RienerEdrichStiffness(hip_flexion_deg, knee_flexion_deg, ankle_plantarflexion_deg) -> np.ndarray:
    """The 3 x 3 matrix dM_i/dphi_j (N m/deg) at one posture (deg): rows hip, knee, ankle;
    columns phi_H, phi_K, phi_A. The diagonal is negative (restoring)."""
    phi = np.array([hip_flexion_deg, knee_flexion_deg, ankle_plantarflexion_deg], float)
    J = np.zeros((3, 3))
    for i, joint in enumerate(_JOINTS):
        for sign, c0, coef in RIENER_EDRICH_TERMS[joint][0]:
            J[i] += sign * np.exp(c0 + np.dot(coef, phi)) * np.asarray(coef)
    return J


def LegAnatomicalAngles(q, seat_hip_flexion_deg: float = 90.0) -> np.ndarray:
    """[phi_H, phi_K, phi_A] (deg) of the leg's joint angles q = [a, b, c] (rad)."""
    a, b, c = np.rad2deg(np.asarray(q, float))
    return np.array([seat_hip_flexion_deg - a, b, c])


#: d(phi_H, phi_K, phi_A)/d(a, b, c) (deg/rad) and the torque signs on (a, b, c).
_LEG_SIGNS = np.array([-1.0, 1.0, 1.0])


def RienerEdrichLegTorques(q, seat_hip_flexion_deg: float = 90.0) -> np.ndarray:
    """The generalized torques (N m) on the leg's joints (a, b, c) at angles q (rad)."""
    phi = LegAnatomicalAngles(q, seat_hip_flexion_deg)
    return _LEG_SIGNS * RienerEdrichMoments(*phi)


def RienerEdrichLegStiffness(q, seat_hip_flexion_deg: float = 90.0) -> np.ndarray:
    """-d tau/dq (N m/rad, 3 x 3) of ``RienerEdrichLegTorques`` at q (rad): the leg's
    passive stiffness matrix there, its diagonal positive."""
    phi = LegAnatomicalAngles(q, seat_hip_flexion_deg)
    J = RienerEdrichStiffness(*phi) * np.rad2deg(1.0)  # N m/rad in phi
    return -(_LEG_SIGNS[:, None] * J * _LEG_SIGNS[None, :])


def RienerEdrichLinearTone(q0, seat_hip_flexion_deg: float = 90.0):
    """(stiffness, rest) per joint of the leg's linear springs that match the Riener-Edrich
    torque and its direct slope at posture q0 (rad): ``tau = -k (q - rest)`` equals the
    published moment at q0 with ``k = -d tau_j/d q_j``; the cross-joint terms of the slope
    are left out (a spring per joint)."""
    q0 = np.asarray(q0, float)
    k = np.diag(RienerEdrichLegStiffness(q0, seat_hip_flexion_deg)).copy()
    if not np.all(k > 0):
        raise ValueError(f"the Riener-Edrich moments are not restoring at q = {q0} rad (stiffness {k})")
    tau0 = RienerEdrichLegTorques(q0, seat_hip_flexion_deg)
    return k, q0 + tau0 / k


def RienerEdrichToneTorques(q, stiffness, rest, q0, seat_hip_flexion_deg: float = 90.0) -> np.ndarray:
    """The leg's elastic tone (N m on a, b, c at angles q, rad) in the Riener-Edrich model
    as one trial realises it: the published moments, coupling and all, scaled per joint by
    the trial's multiplier and shifted by its rest offset,

        tau_j(q) = m_j tau_RE,j(q - o),   m = stiffness / k0,   o = rest - rest0,

    with (k0, rest0) = ``RienerEdrichLinearTone(q0)``. So the linear tone of the same
    ``stiffness`` and ``rest`` is this law's tangent (value and direct slope) at q - o = q0,
    and ``stiffness = k0``, ``rest = rest0`` give the published moments unchanged."""
    k0, rest0 = RienerEdrichLinearTone(q0, seat_hip_flexion_deg)
    m = np.asarray(stiffness, float) / k0
    offset = np.asarray(rest, float) - rest0
    return m * RienerEdrichLegTorques(np.asarray(q, float) - offset, seat_hip_flexion_deg)


def RienerEdrichResidualTorques(q, stiffness, rest, q0, seat_hip_flexion_deg: float = 90.0) -> np.ndarray:
    """``RienerEdrichToneTorques`` less the linear springs ``-stiffness (q - rest)``: the part of
    the nonlinear tone the plant's springs do not carry (zero, with zero slope on the
    diagonal, at q - o = q0)."""
    q = np.asarray(q, float)
    springs = -np.asarray(stiffness, float) * (q - np.asarray(rest, float))
    return RienerEdrichToneTorques(q, stiffness, rest, q0, seat_hip_flexion_deg) - springs
