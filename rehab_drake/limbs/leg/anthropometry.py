"""Segment masses and lengths of the leg scaled from stature and body mass: de Leva (1996).

P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
*J. Biomech.* 29(9):1223-1230, 1996, Table 4 (segment lengths of the reference subjects,
mass fractions of body mass). The reference subjects: male 1741 mm, 73.0 kg; female
1735 mm, 61.9 kg. Lengths scale with stature, masses with body mass:

=========  =======================  =======================
segment    male: mass %, length mm  female: mass %, length mm
=========  =======================  =======================
thigh      14.16, 422.2 (HJC-KJC)   14.78, 368.5
shank       4.33, 434.0 (KJC-LMAL)   4.81, 432.3
foot        1.37, 258.1 (HEEL-TTIP)  1.29, 228.3
=========  =======================  =======================

(HJC, KJC: hip and knee joint centres; LMAL: lateral malleolus; TTIP: tip of the longest
toe.) The centres of mass and radii of gyration of ``AddLeg`` are the male table's
percentages of these lengths already (``rehab_drake.limbs.leg`` docstring), so a scaled leg
keeps its proportions.

Choices: the heel lies 25 % of the foot length behind the ankle and the foot's width is
38 % of its length (the leg's default 0.10 m for a 0.26 m foot); the ankle height stays the
leg's 0.07 m, which the boot's strap frame is built for (``LegParams.ankle_height``).
"""

from rehab_drake.common.validation import check_in_range
from rehab_drake.limbs.leg.params import StrapScaledToFoot

#: de Leva (1996), Table 4: (mass fraction, length / stature) per segment, and the
#: reference stature (m) and mass (kg), per sex.
DE_LEVA_1996 = {
    "male": dict(
        stature=1.741,
        mass=73.0,
        thigh=(0.1416, 0.4222 / 1.741),
        shank=(0.0433, 0.4340 / 1.741),
        foot=(0.0137, 0.2581 / 1.741),
    ),
    "female": dict(
        stature=1.735,
        mass=61.9,
        thigh=(0.1478, 0.3685 / 1.735),
        shank=(0.0481, 0.4323 / 1.735),
        foot=(0.0129, 0.2283 / 1.735),
    ),
}


def LegAnthropometry(height: float, mass: float, sex: str = "male") -> dict:
    """The ``LegParams`` fields of a leg scaled from stature ``height`` (m, [1.2, 2.2]) and
    body mass ``mass`` (kg, [30, 200]) by de Leva (1996): thigh, shank and foot lengths and
    masses, foot width, heel position and ankle height, and the boot's strap sized to the
    foot (``StrapScaledToFoot``: a light foot in the default strap would make the discrete
    plant diverge). A plain dict, so it serves as a scenario override (``leg: {...}``)."""
    if sex not in DE_LEVA_1996:
        raise ValueError(f"sex must be one of {', '.join(DE_LEVA_1996)}, got {sex!r}")
    check_in_range("height", height, 1.2, 2.2, "m")
    check_in_range("mass", mass, 30.0, 200.0, "kg")
    table = DE_LEVA_1996[sex]
    out = {}
    for segment in ("thigh", "shank", "foot"):
        fraction, length = table[segment]
        out[f"{segment}_mass"] = float(fraction * mass)
        out[f"{segment}_length"] = float(length * height)
    out["foot_width"] = float(0.38 * out["foot_length"])
    out["heel_behind_ankle"] = float(0.25 * out["foot_length"])
    out.update(StrapScaledToFoot(out["foot_mass"], out["foot_length"]))
    return out
