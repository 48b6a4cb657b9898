"""The foot's parameters: paper 001's Table 1 (ranges of motion, maximum passive moments),
the patient's anthropometry (Winter 2009) and the knee support (FootParams)."""

import dataclasses as dc
import math

from rehab_drake.common.validation import (
    check_choice,
    check_in_range,
    check_non_negative,
    check_positive,
)

#: Table 1 of paper 001: ROM ranges (deg) and maximum passive moments (Nm, means, then SDs).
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
#: Their standard deviations (N m): Table 1's 34.1 +- 14.5, 48.1 +- 12.2, 33.1 +- 16.5, 40.1 +- 9.2.
TABLE1_MOMENT_SD = {"dorsiflexion": 14.5, "plantarflexion": 12.2, "inversion": 16.5, "eversion": 9.2}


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
    #: The knee support: the seated patient's thigh holding the shank's knee end.
    knee_weight_share: float = 0.5
    knee_vertical_stiffness: float = 500.0
    knee_horizontal_stiffness: float = 3000.0
    knee_torsion_stiffness: float = 5.0
    knee_force_damping: float = 100.0
    knee_torque_damping: float = 0.5

    def __post_init__(self):
        check_choice("side", self.side, ("right", "left"))
        check_in_range("body_mass", self.body_mass, 20.0, 200.0, "kg", lo_open=True)
        check_in_range("body_height", self.body_height, 1.2, 2.2, "m", lo_open=True)
        for motion in ("dorsiflexion", "plantarflexion", "inversion", "eversion"):
            check_in_range(
                f"{motion}_range", getattr(self, f"{motion}_range"), 0.0, math.pi / 2, "rad", lo_open=True
            )
            check_in_range(
                f"{motion}_moment", getattr(self, f"{motion}_moment"), 0.0, 200.0, "Nm", lo_open=True
            )
        check_in_range("shape", self.shape, 0.0, 20.0, lo_open=True)
        check_in_range("injured_range_fraction", self.injured_range_fraction, 0.0, 1.0, lo_open=True)
        for name in (
            "ankle_damping",
            "knee_vertical_stiffness",
            "knee_horizontal_stiffness",
            "knee_torsion_stiffness",
            "knee_force_damping",
            "knee_torque_damping",
            "foot_com_down",
        ):
            check_non_negative(name, getattr(self, name))
        check_in_range(
            "foot_com_forward", self.foot_com_forward, -0.15, 0.15, "m", lo_open=True, hi_open=True
        )
        check_in_range("knee_weight_share", self.knee_weight_share, 0.0, 1.0)
        if self.knee_weight_share > 0:
            check_positive(
                "knee_vertical_stiffness (with knee_weight_share > 0)", self.knee_vertical_stiffness, "N/m"
            )
        if not isinstance(self.injured, bool):
            raise ValueError(f"injured must be a bool, got {self.injured!r}")

    # Anthropometry (Winter 2009, Table 4.1): fractions of body mass and height.
    foot_mass = property(lambda self: 0.0145 * self.body_mass, doc="kg")
    shank_mass = property(lambda self: 0.0465 * self.body_mass, doc="kg")
    foot_length = property(lambda self: 0.152 * self.body_height, doc="heel to toe, m")
    ankle_height = property(lambda self: 0.039 * self.body_height, doc="ankle centre above the sole, m")
    shank_length = property(lambda self: 0.246 * self.body_height, doc="ankle to knee, m")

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
