"""The patient's leg for paper 000: thigh, shank and foot strapped to the robot's boot.

In three modules by concern: ``params`` (LegParams, LegTone, the passive-torque law and the
posture geometry), ``plant`` (AddLeg, SetLegTone, the static posture) and ``passive_torques``
(the impaired knee's LegPassiveTorques); every public name is importable from here.

The leg moves in the sagittal (tibiofemoral) plane x-z of the robot: hip, knee and ankle are
revolute joints about +y. The hip is fixed in the world where a seated patient's hip would
be; the foot is strapped to the boot of ``lower_limb_pr4`` by a compliant bushing
(``LinearBushingRollPitchYaw`` between the boot's ``boot_strap`` frame and the foot frame at
the ankle). Gravity acts through the plant; ``LegPassiveTorques`` adds the patient's
visco-elastic muscle tone and, for the impaired leg, a stiff one-sided knee torque beyond a
range-of-motion limit (the strap of the paper's Fig. 1b). With ``LegParams.attempts_vary``
the impaired patient changes between attempts (the range limit relaxes, the tone varies,
fatigue builds; seeded, discrete state of LegPassiveTorques), so stage 3 can end as paper
000's did (section V, Fig. 7: three attempts, then the exercise completes).

Joint angles (rad), all about +y (the seated patient faces +x, z is up, so y points to the
patient's left):

- hip ``a``: declination of the thigh below the horizontal (+x points from hip toward knee
  at a = 0); a = 0 is a seated patient's horizontal thigh;
- knee ``b``: knee flexion (0 = straight leg);
- ankle ``c``: plantarflexion (+, toes down) / dorsiflexion (-); the foot is flat
  (sole parallel to the platform at theta = 0) when ``a + b + c = pi/2``.

Anthropometry: segment masses and lengths of the lab's male leg model (80 kg):
femur / tibia / foot 9.84 / 3.84 / 0.96 kg and 0.3867 / 0.3842 / 0.2023 m
(``docs/limbs.md``). Centres of mass and sagittal radii of
gyration from de Leva (1996), "Adjustments to Zatsiorsky-Seluyanov's segment inertia
parameters", J. Biomech. 29(9):1223-1230, male table: thigh CoM 40.95 % of its length from
the hip (radii of gyration 32.9 / 32.9 / 14.9 %), shank 44.59 % from the knee
(25.5 / 24.9 / 10.3 %), foot 44.15 % from the heel (25.7 / 24.5 / 12.4 %). Foot width 0.10 m
and ankle height 0.07 m are typical adult values (a choice).

Muscle tone (choice, the paper gives none): per joint ``tau = -k (q - q_rest) - d qdot`` (the
viscous part as the plant's joint damping, implicit in the discrete solver), with
``q_rest`` the posture at the start of the knee extension plus a small offset. A seeded
random patient draws its own stiffness multipliers once (log-normal, ``patient_spread``), and
every trial varies stiffness, damping and rest posture around them (``trial_spread``,
``trial_rest_spread_deg``): the healthy demonstrations of Stage 1 differ like a relaxed
limb's do (paper 000, Sec. IV-B 1). Defaults are tuned so that the tared sensor's force norm
rises from ~0 to about 18 N over the exercise, as in the lab's demonstrations (docs/lower_limb_pr4.md).
"""

from rehab_drake.limbs.leg.anthropometry import DE_LEVA_1996, LegAnthropometry
from rehab_drake.limbs.leg.params import (
    FOOT_GYRATION,
    JOINT_NAMES,
    STRAP_DAMPING_STEP_LIMIT,
    TONE_MODELS,
    ImpairmentTorque,
    LegParams,
    LegPosture,
    LegTone,
    PassiveTorques,
    StrapPosition,
    StrapScaledToFoot,
)
from rehab_drake.limbs.leg.passive_torques import AddLegPassiveTorques, LegPassiveTorques
from rehab_drake.limbs.leg.plant import (
    AddLeg,
    LegGeneralizedForces,
    LegHandles,
    SetLegDefaultPose,
    SetLegPositions,
    SetLegStaticPosture,
    SetLegTone,
)
from rehab_drake.limbs.leg.riener_edrich import (
    RienerEdrichLegStiffness,
    RienerEdrichLegTorques,
    RienerEdrichLinearTone,
    RienerEdrichMoments,
    RienerEdrichResidualTorques,
    RienerEdrichStiffness,
    RienerEdrichToneTorques,
)

__all__ = [
    "DE_LEVA_1996",
    "FOOT_GYRATION",
    "JOINT_NAMES",
    "STRAP_DAMPING_STEP_LIMIT",
    "TONE_MODELS",
    "AddLeg",
    "AddLegPassiveTorques",
    "ImpairmentTorque",
    "LegAnthropometry",
    "LegGeneralizedForces",
    "LegHandles",
    "LegParams",
    "LegPassiveTorques",
    "LegPosture",
    "LegTone",
    "PassiveTorques",
    "RienerEdrichLegStiffness",
    "RienerEdrichLegTorques",
    "RienerEdrichLinearTone",
    "RienerEdrichMoments",
    "RienerEdrichResidualTorques",
    "RienerEdrichStiffness",
    "RienerEdrichToneTorques",
    "SetLegDefaultPose",
    "SetLegPositions",
    "SetLegStaticPosture",
    "SetLegTone",
    "StrapPosition",
    "StrapScaledToFoot",
]
