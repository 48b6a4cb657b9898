"""Virtual patients: a seeded population of legs, feet and arms, each a plain scenario override.

A ``Population`` draws patient ``i`` from a generator seeded with (population seed, i), so
any patient is reproducible alone, in any order, on any machine: ``Population(seed).Patient(i)``.
A patient is plain data (numbers, strings, a bool) and comes in four kinds, one per limb
model, chosen by the sweep from the experiment's scenario (``sweep.PatientKind``):

- ``Patient`` (the knee experiment, a scenario with ``leg: LegParams``): its ``Override()``
  is the ``leg:`` section, with the segments scaled from stature and body mass by de Leva
  (1996) (``rehab_drake.limbs.leg.anthropometry``);
- ``FootPatient`` (the ankle experiments, a scenario with ``foot: FootParams``):
  ``Population.FootPatient(i)`` is the same person as ``Patient(i)`` (sex, stature, body
  mass: the same draw, ``Population._person``) with an ankle of its own; its ``Override()``
  is the ``foot:`` section (``FootParams`` scales the foot and shank from stature and mass
  itself, Winter 2009);
- ``ArmMassPatient`` (ets-marse-vdc, paper 002, a scenario with ``arm: ArmMassParams``):
  ``Population.ArmMassPatient(i)``, the same person with an arm mass of its own; its
  ``Override()`` is the ``arm:`` section (body mass and the segments' mass scale);
- ``HumanArmPatient`` (hman-path, paper 003, a scenario with ``human: HumanArmParams``):
  ``Population.HumanArmPatient(i)``, the same person with the user's arm of eq. 11 of its
  own; its ``Override()`` is the ``human:`` section and the ``omega`` the user moves at.

``OverrideYaml()`` is the override's YAML text (what a sweep task ships) and ``Fields()`` the
patient's values as ``patient.*`` columns of a sweep table.

The distribution (choices, stated; the papers give none):

- sex: male or female with probability ``female_fraction``;
- stature: normal, mean 1.741 m (male) / 1.635 m (female), sd 0.07 m, clipped to
  ``height_range``; body mass from a body-mass index uniform in ``bmi_range``;
- tone: the ``LegParams`` patient seed (its own tone multipliers and trials) and a
  log-normal ``tone_scale`` (sigma ``tone_spread``, clipped to ``tone_scale_range``) on the
  tone model ``tone_model``;
- impairment: with probability ``impaired_fraction`` an impaired patient, whose knee
  resists extension below a range limit uniform in ``knee_limit_range_deg`` with a
  stiffness uniform in ``impairment_stiffness_range``; a healthy patient has no
  impairment (stiffness 0), so every stage of the knee run sees a healthy leg.

The foot's own values come from a second generator, seeded (population seed, i,
``FOOT_STREAM``), so adding them changed no draw of the leg patients (tested against
values recorded before the feet existed):

- ranges of motion: uniform within paper 001 Table 1's ranges (``TABLE1_ROM_DEG``:
  dorsiflexion 20.3-29.8 deg, plantarflexion 37.6-45.75, inversion 14.5-22, eversion
  10-17). Table 1 gives only the ranges' ends (from its source's subjects), no spread, and
  a uniform draw takes those ends as they are; the four are drawn independently (the
  source gives no correlation).
- maximum passive moments: normal with Table 1's mean and SD (``TABLE1_MAX_MOMENT``,
  ``TABLE1_MOMENT_SD``: 34.1 +- 14.5, 48.1 +- 12.2, 33.1 +- 16.5, 40.1 +- 9.2 N m), each
  drawn independently, clipped to mean +- ``foot_moment_clip_sd`` SD (default 1.5:
  dorsiflexion 12.35-55.85, plantarflexion 29.8-66.4, inversion 8.35-57.85, eversion
  26.3-53.9 N m; a moment is left unclipped with probability 0.87). Why 1.5 and not 2: at
  2 SD the inversion moment may fall to 0.1 N m, an ankle with hardly any passive
  resistance, which Table 1's sources did not measure; and with every moment at +2 SD on
  Table 1's smallest ranges the injured ankle of ankle-self-paced pushes the boot with
  105.5 N, over the supervisor's 104 N stop, at +1.5 SD with 103 N (measured: 75 kg,
  injured range fraction 0.5). Every clip allowed (up to 2 SD) runs in both ankle
  experiments (measured at the extremes: smallest and largest ranges, moments at -2 and
  +2 SD, 43 to 114 kg).
- injury: with probability ``foot_injured_fraction`` an injured ankle, which keeps a
  fraction uniform in ``foot_injured_range_fraction_range`` (default 0.5-0.8) of each
  range (``FootParams.injured_range_fraction``); a healthy ankle keeps all of it
  (``injured: false``, fraction 1). Why 0.5 at the low end: ankle-ilc's plant steps 5 ms,
  and with Table 1's smallest ranges and every moment at +2 SD its closed chains stay
  within the 1e-5 m the robot model is held to (``RECOMMENDED_TIME_STEPS``) at fraction
  0.5 (at most 8.1e-6 m, measured, 43 to 114 kg) but not at 0.3 (1.04e-5 m, and a 43 kg
  patient's injured ankle reaches the supervisor's force stop) nor at 0.1 and 0.2
  (1.09e-5 m, a force stop at 75 kg); 0.5 is also ``FootParams``' default injured ankle.
  Why 0.8 at the high end: an injury still well short of the healthy range; with 0.5-0.8,
  64 % of the injured ankles have a dorsiflexion range at or below ankle-self-paced's
  0.3 rad (17.2 deg) exercise (the others a milder injury the exercise may not reach) and
  about half an eversion range below ankle-ilc's 0.15 rad inversion-eversion.
  ankle-self-paced's stage 3 always takes ``injured: true`` (its stages 1-2 the healthy
  ranges), so there a healthy patient's stage 3 sees the full ranges: every stage sees a
  healthy foot, as with the knee's healthy leg. ``foot_injured_range_fraction_range`` may
  go down to 0.1 (runs, measured, with the gap and stops above).

Each arm's own values come from a generator of its own too, seeded (population seed, i,
``ARM_MASS_STREAM``) and (population seed, i, ``HUMAN_ARM_STREAM``), so the arms changed
no draw of the leg and foot patients (tested against values recorded before the arms):

- ets-marse-vdc's arm (``ArmMassPatient``): ``body_mass`` is the person's mass (43-114 kg
  over the default stature and BMI ranges); the arm segments' mass scale is drawn as the
  controller comparison draws its simulated subjects: ``SampleArmScales`` (uniform in
  1 +- spread), with the comparison's own spread by default (``arm_mass_spread`` = 0.3,
  ``ComparisonParams.spread``; in [0, 0.5], whence the scale stays in ``ArmMassParams``'
  [0.5, 1.5]). Stature does not enter: the arm's segment lengths are those the exoskeleton
  is fitted to (``EtsMarseDimensions``). As in the comparison, the controllers' nominal
  model holds the patient's body mass at scale 1 and the plant the patient's scale. In
  the comparison experiment itself (``experiment: comparison``) the body mass is the
  patient's and each subject's scale the comparison's own draw.
- hman-path's user (``HumanArmPatient``): drawn as a trial of the multiple-trial study
  draws its user, by the same function (``hman_path.trials.DrawTrialUser``), around the
  packaged scenario's user (``hman_path.yaml``: K_h 200 N/m, period 1 s, phase -0.1 rad)
  with the study's spreads by default (``HmanTrialsParams``): stiffness x and y apart,
  uniform within 1 +- ``human_stiffness_spread`` (0.25: 150-250 N/m); the user's period
  within 1 +- ``human_period_spread`` (0.05: 0.95-1.05 s), rounded to the 1 ms control
  step, the robot's circle running at it (``omega`` = 2 pi / period, as section 4.5 sets
  omega from the user's own speed); the phase within +- ``human_phase_spread`` rad (0.05)
  of -0.1 rad; the offset and sign kept. The trials' disturbance (eq. 12) is not drawn: it
  is the setup's unknown force, not the user's. Sex, stature and body mass are the
  person's, recorded but not used: eq. 11's arm has no mass or length.
"""

import dataclasses as dc
import functools
import math
import typing

import numpy as np
import yaml

from rehab_drake.common.validation import check_in_range, check_int
from rehab_drake.limbs.foot.params import TABLE1_MAX_MOMENT, TABLE1_MOMENT_SD, TABLE1_ROM_DEG
from rehab_drake.limbs.leg.anthropometry import LegAnthropometry
from rehab_drake.limbs.leg.params import TONE_MODELS

#: Mean stature (m) per sex (de Leva's male reference; a typical adult female).
MEAN_HEIGHT = {"male": 1.741, "female": 1.635}

#: The ankle's motions, in ``FootParams``' order (``<motion>_range``, ``<motion>_moment``).
MOTIONS = ("dorsiflexion", "plantarflexion", "inversion", "eversion")

#: The third entry of the foot's generator seed (population seed, index, FOOT_STREAM): a
#: stream of its own, so the foot's draws leave the leg patient's (seeded (seed, index))
#: exactly as they were.
FOOT_STREAM = 0xF007
#: The third entry of the arm generators' seeds (population seed, index, stream): ets-marse-vdc's
#: arm mass and hman-path's user, each a stream of its own (the leg's and foot's untouched).
ARM_MASS_STREAM = 0xA4A5
HUMAN_ARM_STREAM = 0x4A4D


def _check_range(name, value, lo, hi, unit=""):
    if len(value) != 2 or not (lo <= value[0] <= value[1] <= hi):
        raise ValueError(f"{name} must be [low, high] with {lo} <= low <= high <= {hi} {unit}, got {value}")


class _PatientData:
    """What every kind of patient does with its ``Override()``: YAML text and table fields."""

    def OverrideYaml(self) -> str:
        """The override as YAML text (what a sweep task ships)."""
        return yaml.safe_dump(self.Override(), sort_keys=True)

    def Fields(self) -> dict:
        """The patient's own values, each prefixed ``patient.`` (a row of a sweep table)."""
        return {f"patient.{k}": v for k, v in dc.asdict(self).items()}


@dc.dataclass(frozen=True)
class Patient(_PatientData):
    """One virtual patient: plain, serialisable values (``dc.asdict`` round-trips).

    index: its index in the population; patient_seed: the leg's own seed (``LegParams``).
    sex, height (m), mass (kg): its anthropometry; tone_model, tone_scale: its tone.
    impaired: whether its knee is restricted; knee_limit_deg, impairment_stiffness (N m/rad):
    the restriction (stiffness 0 when healthy).
    """

    index: int
    patient_seed: int
    sex: str
    height: float
    mass: float
    tone_model: str
    tone_scale: float
    impaired: bool
    knee_limit_deg: float
    impairment_stiffness: float

    def LegOverride(self) -> dict:
        """The ``leg:`` fields of the knee scenario for this patient (plain values)."""
        leg = LegAnthropometry(self.height, self.mass, self.sex)
        leg.update(
            patient_seed=int(self.patient_seed),
            tone_model=self.tone_model,
            tone_scale=float(self.tone_scale),
            knee_rom_limit_deg=float(self.knee_limit_deg),
            impairment_stiffness=float(self.impairment_stiffness),
        )
        return leg

    def Override(self) -> dict:
        """The scenario override as a dict: ``{"leg": {...}}``."""
        return {"leg": self.LegOverride()}


@dc.dataclass(frozen=True)
class FootPatient(_PatientData):
    """One virtual patient of the ankle experiments: plain, serialisable values
    (``dc.asdict`` round-trips).

    index: its index in the population; sex, height (m), mass (kg): the person, the same as
    the leg patient ``Population.Patient(index)``'s. ``*_range_deg``: the healthy ranges of
    motion (deg); ``*_moment``: the maximum passive moments at their limits (N m);
    injured, injured_range_fraction: whether the ankle is injured and the fraction of each
    range it keeps (1 when healthy).
    """

    index: int
    sex: str
    height: float
    mass: float
    dorsiflexion_range_deg: float
    plantarflexion_range_deg: float
    inversion_range_deg: float
    eversion_range_deg: float
    dorsiflexion_moment: float
    plantarflexion_moment: float
    inversion_moment: float
    eversion_moment: float
    injured: bool
    injured_range_fraction: float

    def FootOverride(self) -> dict:
        """The ``foot:`` fields of an ankle scenario (``FootParams``) for this patient:
        body mass and height (``FootParams`` scales the foot and shank from them, Winter
        2009), the ranges in rad, the moments, the injury (plain values)."""
        foot = dict(body_mass=float(self.mass), body_height=float(self.height))
        for motion in MOTIONS:
            foot[f"{motion}_range"] = math.radians(getattr(self, f"{motion}_range_deg"))
            foot[f"{motion}_moment"] = float(getattr(self, f"{motion}_moment"))
        foot.update(injured=bool(self.injured), injured_range_fraction=float(self.injured_range_fraction))
        return foot

    def Override(self) -> dict:
        """The scenario override as a dict: ``{"foot": {...}}``."""
        return {"foot": self.FootOverride()}


@dc.dataclass(frozen=True)
class ArmMassPatient(_PatientData):
    """One virtual patient of ets-marse-vdc (paper 002): plain, serialisable values
    (``dc.asdict`` round-trips).

    index: its index in the population; sex, height (m), mass (kg): the person, the same as
    ``Population.Patient(index)``'s. arm_scale: the factor on the arm segments' masses and
    inertias (``ArmMassParams.scale``).
    """

    index: int
    sex: str
    height: float
    mass: float
    arm_scale: float

    def ArmOverride(self) -> dict:
        """The ``arm:`` fields of the ets-marse-vdc scenario (``ArmMassParams``): the body
        mass and the segments' mass scale (plain values)."""
        return dict(body_mass=float(self.mass), scale=float(self.arm_scale))

    def Override(self) -> dict:
        """The scenario override as a dict: ``{"arm": {...}}``."""
        return {"arm": self.ArmOverride()}


@dc.dataclass(frozen=True)
class HumanArmPatient(_PatientData):
    """One virtual patient of hman-path (paper 003): the user's arm of eq. 11, plain,
    serialisable values (``dc.asdict`` round-trips).

    index: its index in the population; sex, height (m), mass (kg): the person, the same as
    ``Population.Patient(index)``'s (not used by eq. 11). stiffness_x, stiffness_y: K_h,
    N/m; period: the user's period, s (a whole number of the 1 ms control step; the robot's
    circle runs at it); phase: the phase of the user's circle, rad.
    """

    index: int
    sex: str
    height: float
    mass: float
    stiffness_x: float
    stiffness_y: float
    period: float
    phase: float

    def HumanOverride(self) -> dict:
        """The ``human:`` fields of the hman-path scenario (``HumanArmParams``): the
        stiffness and the phase (the offset and sign are the scenario's)."""
        return dict(
            stiffness_x=float(self.stiffness_x), stiffness_y=float(self.stiffness_y), phase=float(self.phase)
        )

    def Override(self) -> dict:
        """The scenario override as a dict: ``{"human": {...}, "omega": 2 pi / period}``."""
        return {"human": self.HumanOverride(), "omega": 2 * math.pi / float(self.period)}


@functools.lru_cache(maxsize=1)
def _HmanUserCentre():
    """The packaged hman-path scenario (``hman_path.yaml``): the user the arms are drawn around."""
    from rehab_drake.diagrams.hman_path.scenario import LoadHmanPathScenario

    return LoadHmanPathScenario()


@dc.dataclass(frozen=True)
class Population:
    """A seeded distribution of patients (module docstring); ranges are [low, high]."""

    seed: int = 0
    female_fraction: float = 0.5
    height_range: typing.Tuple[float, float] = (1.50, 1.95)
    bmi_range: typing.Tuple[float, float] = (19.0, 30.0)
    tone_model: str = "linear"
    tone_spread: float = 0.3
    tone_scale_range: typing.Tuple[float, float] = (0.5, 2.0)
    impaired_fraction: float = 0.5
    knee_limit_range_deg: typing.Tuple[float, float] = (58.0, 68.0)
    impairment_stiffness_range: typing.Tuple[float, float] = (150.0, 450.0)
    foot_moment_clip_sd: float = 1.5
    foot_injured_fraction: float = 0.5
    foot_injured_range_fraction_range: typing.Tuple[float, float] = (0.5, 0.8)
    #: ets-marse-vdc's arm: the comparison's spread (``ComparisonParams.spread``, tested equal)
    arm_mass_spread: float = 0.3
    #: hman-path's user: the trials study's spreads (``HmanTrialsParams``, tested equal)
    human_stiffness_spread: float = 0.25
    human_period_spread: float = 0.05
    human_phase_spread: float = 0.05

    def __post_init__(self):
        check_int("seed", self.seed, 0, 2**32 - 1)
        check_in_range("female_fraction", self.female_fraction, 0.0, 1.0)
        _check_range("height_range", self.height_range, 1.2, 2.2, "m")
        _check_range("bmi_range", self.bmi_range, 14.0, 45.0, "kg/m^2")
        if self.tone_model not in TONE_MODELS:
            raise ValueError(f"tone_model must be one of {', '.join(TONE_MODELS)}, got {self.tone_model!r}")
        check_in_range("tone_spread", self.tone_spread, 0.0, 1.0)
        _check_range("tone_scale_range", self.tone_scale_range, 0.1, 10.0)
        check_in_range("impaired_fraction", self.impaired_fraction, 0.0, 1.0)
        _check_range("knee_limit_range_deg", self.knee_limit_range_deg, 0.0, 150.0, "deg")
        _check_range("impairment_stiffness_range", self.impairment_stiffness_range, 0.0, 1e4, "N m/rad")
        # at 2 SD the smallest moment, inversion's, is 0.1 N m (> 0, as FootParams needs)
        check_in_range("foot_moment_clip_sd", self.foot_moment_clip_sd, 0.0, 2.0)
        check_in_range("foot_injured_fraction", self.foot_injured_fraction, 0.0, 1.0)
        _check_range("foot_injured_range_fraction_range", self.foot_injured_range_fraction_range, 0.1, 1.0)
        # the ranges of ComparisonParams.spread and HmanTrialsParams' spreads
        check_in_range("arm_mass_spread", self.arm_mass_spread, 0.0, 0.5)
        check_in_range("human_stiffness_spread", self.human_stiffness_spread, 0.0, 0.5)
        check_in_range("human_period_spread", self.human_period_spread, 0.0, 0.2)
        check_in_range("human_phase_spread", self.human_phase_spread, 0.0, 1.0, "rad")

    def _person(self, index: int):
        """Person ``index``'s (generator, sex, height m, mass kg): the first draws of the
        generator seeded (seed, index), which goes on to the leg's own draws."""
        index = check_int("index", index, 0)
        rng = np.random.default_rng([self.seed, index])
        sex = "female" if rng.random() < self.female_fraction else "male"
        height = float(np.clip(MEAN_HEIGHT[sex] + 0.07 * rng.standard_normal(), *self.height_range))
        bmi = float(rng.uniform(*self.bmi_range))
        return rng, sex, round(height, 4), round(bmi * height * height, 2)

    def Patient(self, index: int) -> Patient:
        """Patient ``index`` (>= 0): drawn from the generator seeded (seed, index) alone."""
        index = check_int("index", index, 0)
        rng, sex, height, mass = self._person(index)
        tone = float(np.clip(np.exp(self.tone_spread * rng.standard_normal()), *self.tone_scale_range))
        impaired = bool(rng.random() < self.impaired_fraction)
        limit = float(rng.uniform(*self.knee_limit_range_deg))
        stiffness = float(rng.uniform(*self.impairment_stiffness_range))
        patient_seed = int(rng.integers(0, 2**31 - 1))
        return Patient(
            index=index,
            patient_seed=patient_seed,
            sex=sex,
            height=height,
            mass=mass,
            tone_model=self.tone_model,
            tone_scale=round(tone, 4),
            impaired=impaired,
            knee_limit_deg=round(limit, 2) if impaired else 62.0,
            impairment_stiffness=round(stiffness, 1) if impaired else 0.0,
        )

    def Patients(self, n: int) -> typing.List[Patient]:
        """Patients 0 .. n-1."""
        return [self.Patient(i) for i in range(check_int("n", n, 0))]

    def FootPatient(self, index: int) -> FootPatient:
        """Foot patient ``index`` (>= 0): the person of ``Patient(index)`` (sex, height,
        mass) with the ankle drawn from the generator seeded (seed, index, FOOT_STREAM)
        alone (module docstring)."""
        index = check_int("index", index, 0)
        _, sex, height, mass = self._person(index)
        rng = np.random.default_rng([self.seed, index, FOOT_STREAM])
        ranges = {m: round(float(rng.uniform(*TABLE1_ROM_DEG[m])), 3) for m in MOTIONS}
        k = self.foot_moment_clip_sd
        moments = {}
        for m in MOTIONS:
            mean, sd = TABLE1_MAX_MOMENT[m], TABLE1_MOMENT_SD[m]
            drawn = mean + sd * rng.standard_normal()
            moments[m] = round(float(np.clip(drawn, mean - k * sd, mean + k * sd)), 2)
        injured = bool(rng.random() < self.foot_injured_fraction)
        fraction = float(rng.uniform(*self.foot_injured_range_fraction_range))
        return FootPatient(
            index=index,
            sex=sex,
            height=height,
            mass=mass,
            **{f"{m}_range_deg": ranges[m] for m in MOTIONS},
            **{f"{m}_moment": moments[m] for m in MOTIONS},
            injured=injured,
            injured_range_fraction=round(fraction, 3) if injured else 1.0,
        )

    def FootPatients(self, n: int) -> typing.List[FootPatient]:
        """Foot patients 0 .. n-1."""
        return [self.FootPatient(i) for i in range(check_int("n", n, 0))]

    def ArmMassPatient(self, index: int) -> ArmMassPatient:
        """ets-marse-vdc's patient ``index`` (>= 0): the person of ``Patient(index)`` (sex,
        height, mass) with the arm mass scale drawn as the comparison draws a subject
        (``SampleArmScales``, spread ``arm_mass_spread``) from a seed drawn by the generator
        seeded (seed, index, ARM_MASS_STREAM) alone (module docstring)."""
        from rehab_drake.limbs.arm_mass import SampleArmScales

        index = check_int("index", index, 0)
        _, sex, height, mass = self._person(index)
        rng = np.random.default_rng([self.seed, index, ARM_MASS_STREAM])
        scale = float(SampleArmScales(int(rng.integers(0, 2**32)), 1, self.arm_mass_spread)[0])
        return ArmMassPatient(index=index, sex=sex, height=height, mass=mass, arm_scale=round(scale, 4))

    def ArmMassPatients(self, n: int) -> typing.List[ArmMassPatient]:
        """ets-marse-vdc's patients 0 .. n-1."""
        return [self.ArmMassPatient(i) for i in range(check_int("n", n, 0))]

    def HumanArmPatient(self, index: int) -> HumanArmPatient:
        """hman-path's patient ``index`` (>= 0): the person of ``Patient(index)`` (sex,
        height, mass) with the user's arm drawn as a trial of the multiple-trial study draws
        its user (``hman_path.trials.DrawTrialUser``, the spreads ``human_*_spread``, around
        the packaged scenario's user) by the generator seeded (seed, index,
        HUMAN_ARM_STREAM) alone (module docstring)."""
        from rehab_drake.diagrams.hman_path.scenario import HmanTrialsParams
        from rehab_drake.diagrams.hman_path.trials import DrawTrialUser

        index = check_int("index", index, 0)
        _, sex, height, mass = self._person(index)
        rng = np.random.default_rng([self.seed, index, HUMAN_ARM_STREAM])
        spreads = HmanTrialsParams(
            stiffness_spread=self.human_stiffness_spread,
            period_spread=self.human_period_spread,
            phase_spread=self.human_phase_spread,
        )
        period, human = DrawTrialUser(rng, _HmanUserCentre(), spreads)
        return HumanArmPatient(
            index=index,
            sex=sex,
            height=height,
            mass=mass,
            stiffness_x=round(human.stiffness_x, 2),
            stiffness_y=round(human.stiffness_y, 2),
            period=round(period, 6),
            phase=round(human.phase, 5),
        )

    def HumanArmPatients(self, n: int) -> typing.List[HumanArmPatient]:
        """hman-path's patients 0 .. n-1."""
        return [self.HumanArmPatient(i) for i in range(check_int("n", n, 0))]
