"""The leg's parameters: anthropometry, tone and impairment (LegParams, a trial's LegTone),
the passive-torque law, and the posture that puts the ankle on the boot's strap."""

import dataclasses as dc
import typing

import numpy as np
from pydrake.math import RotationMatrix

from rehab_drake.common.validation import check_in_range, check_int, check_vector
from rehab_drake.limbs.leg.riener_edrich import RienerEdrichLinearTone, RienerEdrichResidualTorques
from rehab_drake.models.lower_limb_pr4.kinematics import P_PLATFORM_STRAP, LowerLimbPr4Kinematics

JOINT_NAMES = ("hip", "knee", "ankle")

#: The elastic tone models of ``LegParams.tone_model``.
TONE_MODELS = ("linear", "riener_edrich")

#: Radii of gyration of the foot about its centre of mass per foot length, about its x
#: (toward the toes), y (the ankle's axis) and z axes.
FOOT_GYRATION = (0.124, 0.257, 0.245)

#: The largest ``strap_torque_damping h / I_foot`` (h the plant's step, I_foot the foot's
#: pitch inertia, ``LegParams.foot_pitch_inertia``) a leg may have. The strap is a bushing,
#: a force element the discrete plant applies explicitly, so its damping on the light foot
#: diverges past the explicit bound c h / I = 2 (measured on the knee path at 10 ms: 1.85
#: runs, 2.6 diverges within seconds to a 20 ms oscillation of the ankle and 1300 N through
#: the boot, or the solver's "Hessian is NaN"). 1.5 keeps a quarter of the bound in hand.
STRAP_DAMPING_STEP_LIMIT = 1.5


def _check_per_joint(name, values, lo, hi, unit):
    """Three values (hip, knee, ankle), each in [lo, hi]: ``name[knee]`` in the message."""
    check_vector(name, values, 3)
    for joint, v in zip(JOINT_NAMES, values, strict=True):
        check_in_range(f"{name}[{joint}]", v, lo, hi, unit)


@dc.dataclass(frozen=True)
class LegParams:
    """One patient's leg, healthy or impaired (``impaired``), and its trial-to-trial tone.

    Attributes (SI, angles in degrees where the name says so):
        thigh_length, shank_length, foot_length, foot_width: segment lengths (m); the foot
            length is heel to toe.
        thigh_mass, shank_mass, foot_mass: segment masses (kg).
        heel_behind_ankle: heel's distance behind the ankle along the foot (m).
        ankle_height: ankle centre above the sole (m); the boot places its strap frame at
            0.07 m above its sole, so change both together.
        hip_position: hip centre in the world [x, y, z] (m), or None for a seated patient:
            thigh horizontal and knee at 90 deg flexion at the knee-extension start
            (X_m, Z_m, theta, psi) = (-0.18, 0.9, 0, 0).
        strap_force_stiffness, strap_force_damping: bushing translation (N/m, N s/m).
        strap_torque_stiffness, strap_torque_damping: bushing rotation (N m/rad, N m s/rad).
            The damping acts explicitly in the discrete plant on the foot's small pitch
            inertia: ``strap_torque_damping * time_step / foot_pitch_inertia()`` must stay
            at most STRAP_DAMPING_STEP_LIMIT (AddLeg checks it). The default 0.25 gives
            0.96 at 10 ms for the default foot (0.5, the value before, gave 1.93, a few per
            cent from divergence, reached by a 0.78 kg foot); the knee run's figures moved
            by under 1 % with it (peak z 12.19 -> 12.12, the healthy check's 3.68 -> 3.65).
            A leg scaled from anthropometry gets a strap scaled to its foot
            (``StrapScaledToFoot``).
        tone_stiffness: nominal muscle-tone stiffness at hip, knee, ankle (N m/rad).
        tone_damping: nominal muscle-tone damping at hip, knee, ankle (N m s/rad).
        tone_rest_offset_deg: rest posture minus the start posture (deg).
        patient_seed: seed of the random patient (its stiffness multipliers and trials).
        patient_spread: log-normal sigma of the patient's stiffness multipliers.
        trial_spread: relative standard deviation of stiffness and damping per trial.
        trial_rest_spread_deg: standard deviation of the rest posture per trial (deg).
        impaired: adds the knee impairment below.
        knee_rom_limit_deg: knee flexion (deg) below which (more extended) the impaired knee
            resists.
        impairment_stiffness: one-sided knee stiffness beyond the limit (N m/rad).
        impairment_damping: knee damping while beyond the limit (N m s/rad).
        attempts_vary: the impaired patient changes from one attempt to the next (below);
            off by default, so every attempt meets the same limit and stiffness.
        attempt_relax_deg: mean relaxation of the range limit per attempt (deg, [0, 20]).
        attempt_relax_spread_deg: its standard deviation per attempt (deg, [0, 10]).
        attempt_tone_spread: log-normal sigma of the impairment stiffness per attempt
            ([0, 1]).
        attempt_fatigue: fraction of the impairment stiffness lost per attempt ([0, 0.5)).
        attempt_exit_deg: an attempt ends when the knee flexes this far back above the
            limit (deg, [0, 10]).
        tone_model: the elastic muscle tone: "linear" (``tone_stiffness`` toward the start
            posture plus ``tone_rest_offset_deg``, the default) or "riener_edrich" (the
            passive moments of Riener and Edrich 1999, ``riener_edrich``: the double
            exponentials with their cross-joint coupling, each joint's moment scaled by the
            patient's and the trial's multipliers and ``tone_scale`` and shifted by the rest
            offsets, ``RienerEdrichToneTorques``; in the plant the tangent at the start
            posture is the joints' springs, handled implicitly by the discrete plant, and
            the remainder, ``RienerEdrichResidualTorques``, is added by LegPassiveTorques).
        tone_scale: factor on the tone's stiffness, both models ([0.1, 10]; 1 keeps it).
        seat_hip_flexion_deg: hip flexion (deg) with the thigh horizontal (a = 0): 90 for an
            upright trunk; the Riener-Edrich moments read the hip's anatomical angle from it.

    Attempts of the impaired knee (``attempts_vary``; paper 000, section V, Fig. 7: the
    subject's limb met its restriction three times, the therapy then ran to its end). An
    *attempt* is one push of the knee into its impaired range (flexion below the current
    limit) that ends when the robot turns back and the knee leaves the range again
    (flexion above the limit by ``attempt_exit_deg``). The physiological basis is the
    gain in range of motion with repeated stretching (tissue creep and stress relaxation,
    reduced guarding) within one session; the paper states no model, so this one is a
    choice:

    - attempt 0 meets the limit and stiffness of the tone (``trial_tone``), as without the
      model; at the end of attempt k-1 the limit relaxes (extends) by ``r_k = max(0,
      attempt_relax_deg + attempt_relax_spread_deg N(0,1))`` for attempt k: the range never
      shrinks within a session;
    - attempt k's impairment stiffness (and its damping) is the tone's times ``s_k =
      (1 - attempt_fatigue)^k exp(attempt_tone_spread N(0,1))``: the tone varies around a
      median that fatigue lowers;
    - the draws of attempt k come from a generator seeded with (patient_seed, k), so a run
      repeats and a different patient varies differently (``attempt_variation``).

    Ranges: the relaxation is "a few degrees" per attempt (0-20 deg allowed: a single
    stretch rarely gains more); the knee's least flexion on the knee extension is about 50
    deg, so from the default limit of 62 deg about 4 deg per attempt lets the third
    attempt fail and the fourth pass complete, as in the paper. A tone spread of 0.1-0.3
    is the trial-to-trial variability of a relaxed limb (``trial_spread`` is 0.12 between
    demonstrations); fatigue of a few percent per attempt. The exit margin (default 1 deg)
    keeps a knee resting at the limit from counting as many attempts.

    Default: off for the leg; on in the knee experiment's scenario. Against the paper
    (three attempts over the force limit, then the exercise ends) the varying patient is
    the closer one: a fixed patient reverses 5 times in 60 s and never passes phase 0.37
    (peak z 12.7; ``knee_identical_attempts.yaml``), while the knee scenario's patient (limit
    62 deg, 4.5 +- 1 deg relaxation, tone spread 0.15, 5 % fatigue) reverses 3 times, each
    attempt 5-6 deg further (least knee flexion 61.4, 56.0, 50.7 deg, each under 0.7 deg
    past its limit, peak z 11-12) and reaches x_f at 54 s; with its parameters, 8 of 10
    other patient seeds also give exactly three reversals and the end by 55 s (one gives 2,
    one 4 without finishing in 60 s). The knee run's summary measures each attempt
    against that attempt's own limit.
    The leg's own default stays off: without the option a leg is the fixed impairment that
    every other use of it expects, and the default knee run repeats to the bit. Paper 000
    points this way (section VI: thresholds "variable among attempts ... to account for
    the changes in the performance of the patient").
    """

    thigh_length: float = 0.3867
    shank_length: float = 0.3842
    foot_length: float = 0.2023
    foot_width: float = 0.10
    thigh_mass: float = 9.84
    shank_mass: float = 3.84
    foot_mass: float = 0.96
    heel_behind_ankle: float = 0.05
    ankle_height: float = 0.07
    hip_position: typing.Optional[typing.List[float]] = None
    strap_force_stiffness: float = 20000.0
    strap_force_damping: float = 100.0
    strap_torque_stiffness: float = 50.0
    strap_torque_damping: float = 0.25
    tone_stiffness: typing.List[float] = dc.field(default_factory=lambda: [4.0, 6.0, 3.0])
    tone_damping: typing.List[float] = dc.field(default_factory=lambda: [1.0, 0.8, 0.2])
    tone_rest_offset_deg: typing.List[float] = dc.field(default_factory=lambda: [0.0, 0.0, 0.0])
    patient_seed: int = 0
    patient_spread: float = 0.2
    trial_spread: float = 0.12
    trial_rest_spread_deg: float = 1.5
    impaired: bool = False
    knee_rom_limit_deg: float = 62.0
    impairment_stiffness: float = 150.0
    impairment_damping: float = 2.0
    attempts_vary: bool = False
    attempt_relax_deg: float = 4.0
    attempt_relax_spread_deg: float = 1.0
    attempt_tone_spread: float = 0.15
    attempt_fatigue: float = 0.0
    attempt_exit_deg: float = 1.0
    tone_model: str = "linear"
    tone_scale: float = 1.0
    seat_hip_flexion_deg: float = 90.0

    def __post_init__(self):
        for name in ("thigh_length", "shank_length"):
            check_in_range(name, getattr(self, name), 0.2, 0.6, "m")
        check_in_range("foot_length", self.foot_length, 0.1, 0.35, "m")
        check_in_range("foot_width", self.foot_width, 0.05, 0.2, "m")
        check_in_range("thigh_mass", self.thigh_mass, 1.0, 30.0, "kg")
        check_in_range("shank_mass", self.shank_mass, 0.5, 15.0, "kg")
        check_in_range("foot_mass", self.foot_mass, 0.2, 5.0, "kg")
        check_in_range("heel_behind_ankle", self.heel_behind_ankle, 0.0, self.foot_length, "m")
        check_in_range("ankle_height", self.ankle_height, 0.02, 0.15, "m")
        if self.hip_position is not None:
            check_vector("hip_position", self.hip_position, 3, unit="m")
        for name in ("strap_force_stiffness", "strap_torque_stiffness"):
            check_in_range(name, getattr(self, name), 0.0, 1e7, lo_open=True)
        for name in ("strap_force_damping", "strap_torque_damping"):
            check_in_range(name, getattr(self, name), 0.0, 1e5)
        _check_per_joint("tone_stiffness", self.tone_stiffness, 0.0, 500.0, "N m/rad")
        _check_per_joint("tone_damping", self.tone_damping, 0.0, 50.0, "N m s/rad")
        _check_per_joint("tone_rest_offset_deg", self.tone_rest_offset_deg, -45.0, 45.0, "deg")
        check_in_range("patient_spread", self.patient_spread, 0.0, 1.0)
        check_in_range("trial_spread", self.trial_spread, 0.0, 0.5)
        check_in_range("trial_rest_spread_deg", self.trial_rest_spread_deg, 0.0, 10.0, "deg")
        check_in_range("knee_rom_limit_deg", self.knee_rom_limit_deg, 0.0, 150.0, "deg")
        check_in_range("impairment_stiffness", self.impairment_stiffness, 0.0, 1e4, "N m/rad")
        check_in_range("impairment_damping", self.impairment_damping, 0.0, 100.0, "N m s/rad")
        check_int("patient_seed", self.patient_seed, 0, 2**32 - 1)
        if not isinstance(self.attempts_vary, bool):
            raise ValueError(f"attempts_vary must be true or false, got {self.attempts_vary!r}")
        check_in_range("attempt_relax_deg", self.attempt_relax_deg, 0.0, 20.0, "deg")
        check_in_range("attempt_relax_spread_deg", self.attempt_relax_spread_deg, 0.0, 10.0, "deg")
        check_in_range("attempt_tone_spread", self.attempt_tone_spread, 0.0, 1.0)
        check_in_range("attempt_fatigue", self.attempt_fatigue, 0.0, 0.5, hi_open=True)
        check_in_range("attempt_exit_deg", self.attempt_exit_deg, 0.0, 10.0, "deg")
        if self.tone_model not in TONE_MODELS:
            raise ValueError(f"tone_model must be one of {', '.join(TONE_MODELS)}, got {self.tone_model!r}")
        check_in_range("tone_scale", self.tone_scale, 0.1, 10.0)
        check_in_range("seat_hip_flexion_deg", self.seat_hip_flexion_deg, 45.0, 135.0, "deg")

    # -- derived values ----------------------------------------------------------------
    @property
    def l_eq(self) -> tuple:
        """(l_eq_x, l_eq_y, l_eq_z) = (foot length, foot width, tibia length) (paper 000,
        Fig. 3), for the representative force."""
        return (self.foot_length, self.foot_width, self.shank_length)

    @property
    def mass(self) -> float:
        return self.thigh_mass + self.shank_mass + self.foot_mass

    def foot_pitch_inertia(self) -> float:
        """The foot's moment of inertia about its centre of mass and the ankle's axis (y),
        kg m^2: ``foot_mass (FOOT_GYRATION[1] foot_length)^2``."""
        return self.foot_mass * (FOOT_GYRATION[1] * self.foot_length) ** 2

    def check_strap_step(self, time_step: float) -> None:
        """ValueError naming ``strap_torque_damping`` and its allowed range when the strap's
        damping is too large for this foot at a discrete plant's ``time_step`` (s; 0, a
        continuous plant, always passes): see STRAP_DAMPING_STEP_LIMIT."""
        if not time_step > 0:
            return
        inertia = self.foot_pitch_inertia()
        ratio = self.strap_torque_damping * time_step / inertia
        if ratio > STRAP_DAMPING_STEP_LIMIT:
            top = STRAP_DAMPING_STEP_LIMIT * inertia / time_step
            raise ValueError(
                f"strap_torque_damping must be in [0, {top:.3g}] N m s/rad for this foot "
                f"({self.foot_mass:.3g} kg, {self.foot_length:.3g} m: pitch inertia {inertia:.3g} kg m^2) "
                f"at the plant's {time_step:g} s step (the strap acts explicitly: damping x step / "
                f"inertia must stay <= {STRAP_DAMPING_STEP_LIMIT}), got {self.strap_torque_damping:g}"
            )

    def p_WHip(self) -> np.ndarray:
        """The hip centre in the world (m)."""
        if self.hip_position is not None:
            return np.asarray(self.hip_position, float)
        ankle = StrapPosition(LowerLimbPr4Kinematics.HOME)
        return ankle + np.array([-self.thigh_length, 0.0, self.shank_length])

    def start_posture(self) -> np.ndarray:
        """Joint angles [a, b, c] (rad) at the knee-extension start pose."""
        return LegPosture(self, LowerLimbPr4Kinematics.HOME)

    def _patient_multipliers(self) -> np.ndarray:
        rng = np.random.default_rng([self.patient_seed, 0xC0FFEE])
        return np.exp(self.patient_spread * rng.standard_normal(3))

    def trial_tone(self, trial: typing.Optional[int] = None) -> "LegTone":
        """The tone of trial ``trial`` (>= 0) of this patient; None: the patient's mean tone.

        Stiffness = nominal x patient multiplier x (1 + trial_spread N(0,1)), damping
        likewise, rest = start posture + offset + trial_rest_spread_deg N(0,1), each trial
        drawn from the generator seeded with (patient_seed, trial): reproducible.
        """
        if self.tone_model == "riener_edrich":
            k0, rest0 = RienerEdrichLinearTone(self.start_posture(), self.seat_hip_flexion_deg)
        else:
            k0, rest0 = np.asarray(self.tone_stiffness, float), self.start_posture()
        k = k0 * self._patient_multipliers()
        if self.tone_scale != 1.0:
            k = k * self.tone_scale
        d = np.asarray(self.tone_damping, float).copy()
        rest = rest0 + np.deg2rad(self.tone_rest_offset_deg)
        if trial is not None:
            if int(trial) != trial or trial < 0:
                raise ValueError(f"trial must be an integer >= 0, got {trial}")
            rng = np.random.default_rng([self.patient_seed, int(trial) + 1])
            k = k * np.clip(1 + self.trial_spread * rng.standard_normal(3), 0.3, 2.0)
            d = d * np.clip(1 + self.trial_spread * rng.standard_normal(3), 0.3, 2.0)
            rest = rest + np.deg2rad(self.trial_rest_spread_deg) * rng.standard_normal(3)
        reference = ()
        if self.tone_model == "riener_edrich":
            reference = (*(float(v) for v in self.start_posture()), float(self.seat_hip_flexion_deg))
        return LegTone(
            stiffness=tuple(k),
            damping=tuple(d),
            rest=tuple(rest),
            knee_limit=np.deg2rad(self.knee_rom_limit_deg) if self.impaired else -np.inf,
            impairment_stiffness=self.impairment_stiffness if self.impaired else 0.0,
            impairment_damping=self.impairment_damping if self.impaired else 0.0,
            riener_edrich=reference,
        )

    def attempt_variation(self, attempt: int) -> typing.Tuple[float, float]:
        """(relaxation, stiffness scale) of attempt ``attempt`` (>= 0) of the impaired knee:
        the total relaxation of its range limit since attempt 0 (rad, >= 0) and the factor on
        the impairment's stiffness and damping (see the class docstring; (0, 1) for attempt
        0). Drawn from generators seeded with (patient_seed, k), whether or not
        ``attempts_vary`` is on."""
        k = check_int("attempt", attempt, 0)
        relax, scale = 0.0, 1.0
        for j in range(1, k + 1):
            rng = np.random.default_rng([self.patient_seed, 0xA77E, j])
            r_j, n_j = rng.standard_normal(2)
            relax += max(0.0, self.attempt_relax_deg + self.attempt_relax_spread_deg * r_j)
            if j == k:
                scale = (1.0 - self.attempt_fatigue) ** k * np.exp(self.attempt_tone_spread * n_j)
        return float(np.deg2rad(relax)), float(scale)


def StrapScaledToFoot(foot_mass: float, foot_length: float) -> dict:
    """``strap_torque_stiffness`` and ``strap_torque_damping`` of a boot's strap sized to a
    foot of ``foot_mass`` (kg) and ``foot_length`` (m): the default strap's, scaled with the
    foot's pitch inertia against the default foot's, so the foot-in-boot rotation keeps the
    default's natural frequency and damping ratio, and its damping step ratio (0.96 at
    10 ms, STRAP_DAMPING_STEP_LIMIT) whatever the patient's size."""
    default = LegParams()
    scale = dc.replace(default, foot_mass=foot_mass, foot_length=foot_length).foot_pitch_inertia()
    scale /= default.foot_pitch_inertia()
    return dict(
        strap_torque_stiffness=float(default.strap_torque_stiffness * scale),
        strap_torque_damping=float(default.strap_torque_damping * scale),
    )


@dc.dataclass(frozen=True)
class LegTone:
    """The realised passive-torque parameters of one trial (from ``LegParams.trial_tone``).

    stiffness, damping, rest: per joint (hip, knee, ankle), N m/rad, N m s/rad, rad.
    knee_limit: knee flexion (rad) below which the impairment acts (-inf: healthy).
    riener_edrich: empty for the linear tone; for the Riener-Edrich tone its reference
        (q0 = the start posture's a, b, c in rad, then the seat's hip flexion in deg): the
        elastic torque is then ``RienerEdrichToneTorques(q, stiffness, rest, q0, seat)``,
        of which ``-stiffness (q - rest)`` (the springs) is the tangent at q - o = q0.
    """

    stiffness: tuple
    damping: tuple
    rest: tuple
    knee_limit: float
    impairment_stiffness: float
    impairment_damping: float
    riener_edrich: tuple = ()

    def ResidualTorques(self, q) -> np.ndarray:
        """The elastic torque beyond the springs ``-stiffness (q - rest)`` at angles q (rad):
        zero for the linear tone, ``RienerEdrichResidualTorques`` for the Riener-Edrich one."""
        if not self.riener_edrich:
            return np.zeros(3)
        reference = self.riener_edrich
        return RienerEdrichResidualTorques(q, self.stiffness, self.rest, reference[:3], reference[3])

    def impairment_vector(self) -> np.ndarray:
        """[knee_limit, impairment_stiffness, impairment_damping] (LegPassiveTorques')."""
        return np.array([max(self.knee_limit, -1e3), self.impairment_stiffness, self.impairment_damping])

    def vector(self) -> np.ndarray:
        return np.concatenate(
            [
                self.stiffness,
                self.damping,
                self.rest,
                [max(self.knee_limit, -1e3), self.impairment_stiffness, self.impairment_damping],
            ]
        )


def PassiveTorques(tone: LegTone, q, v) -> np.ndarray:
    """Muscle tone and impairment torques [hip, knee, ankle] (N m) at angles q, rates v.

    ``tau = -k (q - rest) - d v`` (plus ``tone.ResidualTorques(q)`` for the Riener-Edrich
    tone); impaired knee, when ``b < knee_limit``:
    ``tau_knee += k_i (knee_limit - b) - d_i min(v_knee, 0)`` (it pushes toward flexion and
    damps only further extension). In the plant the elastic tone is a ``RevoluteSpring``
    per joint and the viscous tone the joints' damping (``SetLegTone``); only the
    impairment is a Python system (``LegPassiveTorques``).
    """
    q = np.asarray(q, float)
    v = np.asarray(v, float)
    tau = -np.asarray(tone.stiffness) * (q - np.asarray(tone.rest)) - np.asarray(tone.damping) * v
    if tone.riener_edrich:
        tau = tau + tone.ResidualTorques(q)
    tau[1] += ImpairmentTorque(
        tone.knee_limit, tone.impairment_stiffness, tone.impairment_damping, q[1], v[1]
    )
    return tau


def ImpairmentTorque(knee_limit, k_i, d_i, b, b_dot) -> float:
    """The impaired knee's one-sided torque (N m) at flexion b and rate b_dot: ``k_i
    (knee_limit - b) - d_i min(b_dot, 0)`` below the limit, else 0."""
    excess = knee_limit - b
    if excess > 0:
        return k_i * excess - d_i * min(b_dot, 0.0)
    return 0.0


def StrapPosition(pose) -> np.ndarray:
    """World position of the boot's strap frame (the ankle) at robot pose [X_m, Z_m, theta, psi]."""
    X = np.asarray(pose, float)
    R = RotationMatrix.MakeYRotation(X[2]) @ RotationMatrix.MakeZRotation(X[3])
    return np.array([X[0], 0.0, X[1]]) + R.multiply(P_PLATFORM_STRAP)


def LegPosture(params: LegParams, pose) -> np.ndarray:
    """Joint angles [a, b, c] (rad) that put the ankle at the boot's strap frame with the
    foot flat on the sole at robot pose ``pose`` (knee above the hip-ankle line).

    Raises ValueError if the ankle is out of the leg's reach.
    """
    A = StrapPosition(pose)
    d = A - params.p_WHip()
    lt, ls = params.thigh_length, params.shank_length
    r2 = d[0] ** 2 + d[2] ** 2
    cb = (r2 - lt * lt - ls * ls) / (2 * lt * ls)
    if not -1 < cb < 1:
        raise ValueError(
            f"the leg cannot reach the boot at pose {pose}: hip-ankle distance "
            f"{np.sqrt(r2):.3f} m, reach ({abs(lt - ls):.3f}, {lt + ls:.3f}) m"
        )
    b = np.arccos(cb)
    delta = np.arctan2(-d[2], d[0])
    eps = np.arctan2(ls * np.sin(b), lt + ls * np.cos(b))
    a = delta - eps
    c = np.pi / 2 + pose[2] - a - b
    return np.array([a, b, c])
