"""The virtual-patient population: reproducible from (seed, index), within its ranges,
plain data, and a valid override of the knee experiment's scenario (the leg patients), of
the ankle experiments' (the foot patients, the same people with their own ankles), of
ets-marse-vdc's (the arm-mass patients) and of hman-path's (the user's arm)."""

import dataclasses as dc
import json
import math

import numpy as np
import pytest

from rehab_drake.diagrams.ankle_ilc import LoadAnkleIlcScenario
from rehab_drake.diagrams.ankle_self_paced import LoadAnkleSelfPacedScenario
from rehab_drake.diagrams.knee_self_paced import LoadKneeSelfPacedScenario
from rehab_drake.limbs.foot import TABLE1_MAX_MOMENT, TABLE1_ROM_DEG
from rehab_drake.limbs.foot.params import TABLE1_MOMENT_SD
from rehab_drake.population import ArmMassPatient, FootPatient, HumanArmPatient, Patient, Population
from rehab_drake.population.patients import MOTIONS

#: Leg patients (seed, Patient(index) as a dict) recorded before the foot patients existed:
#: existing sweeps and the saved gate study are keyed by them, so they must not change.
RECORDED_LEG_PATIENTS = [
    (0, dict(index=0, patient_seed=2084654369, sex="male", height=1.7318, mass=58.33, tone_model="linear",
             tone_scale=1.032, impaired=False, knee_limit_deg=62.0, impairment_stiffness=0.0)),
    (0, dict(index=1, patient_seed=543900309, sex="male", height=1.6724, mass=77.78, tone_model="linear",
             tone_scale=0.7346, impaired=True, knee_limit_deg=60.36, impairment_stiffness=386.3)),
    (1, dict(index=2, patient_seed=699438606, sex="female", height=1.6928, mass=67.68, tone_model="linear",
             tone_scale=0.9438, impaired=False, knee_limit_deg=62.0, impairment_stiffness=0.0)),
    (7, dict(index=13, patient_seed=499429650, sex="female", height=1.7341, mass=61.56, tone_model="linear",
             tone_scale=1.8452, impaired=False, knee_limit_deg=62.0, impairment_stiffness=0.0)),
]  # fmt: skip


#: Foot patients (seed, FootPatient(index) as a dict) recorded before the arm patients existed.
RECORDED_FOOT_PATIENTS = [
    (0, dict(index=0, sex="male", height=1.7318, mass=58.33, dorsiflexion_range_deg=25.016,
             plantarflexion_range_deg=44.016, inversion_range_deg=20.892, eversion_range_deg=12.594,
             dorsiflexion_moment=39.49, plantarflexion_moment=43.22, inversion_moment=37.01,
             eversion_moment=47.98, injured=True, injured_range_fraction=0.526)),
    (1, dict(index=2, sex="female", height=1.6928, mass=67.68, dorsiflexion_range_deg=28.97,
             plantarflexion_range_deg=38.181, inversion_range_deg=18.153, eversion_range_deg=10.44,
             dorsiflexion_moment=37.11, plantarflexion_moment=66.4, inversion_moment=45.09,
             eversion_moment=53.9, injured=True, injured_range_fraction=0.515)),
    (7, dict(index=13, sex="female", height=1.7341, mass=61.56, dorsiflexion_range_deg=21.758,
             plantarflexion_range_deg=42.684, inversion_range_deg=15.258, eversion_range_deg=11.804,
             dorsiflexion_moment=14.87, plantarflexion_moment=29.8, inversion_moment=52.49,
             eversion_moment=44.76, injured=False, injured_range_fraction=1.0)),
]  # fmt: skip
#: Every arm setting away from its default: the leg and foot patients must not see them.
ARM_SETTINGS = dict(
    arm_mass_spread=0.5, human_stiffness_spread=0.1, human_period_spread=0.2, human_phase_spread=1.0
)


def test_a_patient_is_reproducible_from_seed_and_index_alone():
    a = Population(seed=3)
    forward = a.Patients(6)
    backward = [a.Patient(i) for i in reversed(range(6))][::-1]
    assert forward == backward
    assert Population(seed=3).Patient(4) == forward[4]
    assert Population(seed=4).Patient(4) != forward[4]
    assert len({p.patient_seed for p in forward}) == 6


def test_patients_stay_within_the_ranges():
    pop = Population(seed=1)
    patients = pop.Patients(300)
    heights = np.array([p.height for p in patients])
    bmi = np.array([p.mass / p.height**2 for p in patients])
    assert heights.min() >= 1.50 and heights.max() <= 1.95
    assert bmi.min() >= 19.0 - 0.01 and bmi.max() <= 30.0 + 0.01
    tone = np.array([p.tone_scale for p in patients])
    assert tone.min() >= 0.5 and tone.max() <= 2.0
    impaired = [p for p in patients if p.impaired]
    assert 0.4 < len(impaired) / len(patients) < 0.6
    assert all(58.0 <= p.knee_limit_deg <= 68.0 and 150 <= p.impairment_stiffness <= 450 for p in impaired)
    assert all(p.impairment_stiffness == 0.0 for p in patients if not p.impaired)
    assert {p.sex for p in patients} == {"male", "female"}


def test_a_patient_is_plain_data_and_a_valid_knee_override():
    patient = Population(seed=2, tone_model="riener_edrich").Patient(5)
    text = json.dumps(dc.asdict(patient))
    assert Patient(**json.loads(text)) == patient
    scenario = LoadKneeSelfPacedScenario(data=patient.OverrideYaml())
    leg = scenario.leg
    assert leg.patient_seed == patient.patient_seed
    assert leg.tone_model == "riener_edrich" and leg.tone_scale == patient.tone_scale
    assert leg.impairment_stiffness == patient.impairment_stiffness
    assert leg.mass == pytest.approx(patient.mass * (0.1416 + 0.0433 + 0.0137), rel=0.05)
    assert leg.attempts_vary  # the rest of the scenario's leg is kept
    assert set(patient.Fields()) == {f"patient.{f.name}" for f in dc.fields(Patient)}


def test_bad_population_settings_name_the_field():
    with pytest.raises(ValueError, match="height_range"):
        Population(height_range=(1.9, 1.5))
    with pytest.raises(ValueError, match="impaired_fraction"):
        Population(impaired_fraction=1.5)
    with pytest.raises(ValueError, match="tone_model"):
        Population(tone_model="x")
    with pytest.raises(ValueError, match="index"):
        Population().Patient(-1)


def test_the_leg_patients_are_those_recorded_before_the_feet():
    for seed, recorded in RECORDED_LEG_PATIENTS:
        assert dc.asdict(Population(seed=seed).Patient(recorded["index"])) == recorded
        # the foot's settings are the foot's alone
        other = Population(seed=seed, foot_injured_fraction=1.0, foot_moment_clip_sd=0.5, **ARM_SETTINGS)
        assert dc.asdict(other.Patient(recorded["index"])) == recorded


def test_a_foot_patient_is_the_leg_patients_person_reproducible_and_plain():
    pop = Population(seed=3)
    feet = pop.FootPatients(6)
    assert feet == [pop.FootPatient(i) for i in reversed(range(6))][::-1]
    assert Population(seed=3).FootPatient(4) == feet[4]
    assert Population(seed=4).FootPatient(4) != feet[4]
    for foot, leg in zip(feet, pop.Patients(6), strict=True):
        assert (foot.index, foot.sex, foot.height, foot.mass) == (leg.index, leg.sex, leg.height, leg.mass)
    assert len({f.dorsiflexion_moment for f in feet}) == 6 and len({f.eversion_range_deg for f in feet}) == 6
    text = json.dumps(dc.asdict(feet[2]))
    assert FootPatient(**json.loads(text)) == feet[2]
    assert set(feet[2].Fields()) == {f"patient.{f.name}" for f in dc.fields(FootPatient)}
    with pytest.raises(ValueError, match="index"):
        pop.FootPatient(-1)


@pytest.mark.parametrize("loader", [LoadAnkleIlcScenario, LoadAnkleSelfPacedScenario])
def test_a_foot_patient_is_a_valid_override_of_both_ankle_experiments(loader):
    pop = Population(seed=2, foot_injured_fraction=1.0)
    patient = pop.FootPatient(5)
    foot = loader(data=patient.OverrideYaml()).foot
    assert foot.body_mass == patient.mass and foot.body_height == patient.height
    for motion in MOTIONS:
        assert getattr(foot, f"{motion}_range") == pytest.approx(
            math.radians(getattr(patient, f"{motion}_range_deg")), abs=1e-12
        )
        assert getattr(foot, f"{motion}_moment") == getattr(patient, f"{motion}_moment")
    assert foot.injured and foot.injured_range_fraction == patient.injured_range_fraction
    assert foot.knee_weight_share == loader().foot.knee_weight_share  # the rest of the foot is kept
    assert foot.foot_mass == pytest.approx(0.0145 * patient.mass)  # FootParams' own scaling


def test_foot_patients_stay_within_their_ranges():
    patients = Population(seed=1).FootPatients(400)
    for motion in MOTIONS:
        lo, hi = TABLE1_ROM_DEG[motion]
        ranges = np.array([getattr(p, f"{motion}_range_deg") for p in patients])
        assert lo <= ranges.min() and ranges.max() <= hi
        assert ranges.min() < lo + 0.1 * (hi - lo) and ranges.max() > hi - 0.1 * (hi - lo)  # spread over it
        mean, sd = TABLE1_MAX_MOMENT[motion], TABLE1_MOMENT_SD[motion]
        moments = np.array([getattr(p, f"{motion}_moment") for p in patients])
        assert mean - 1.5 * sd - 0.01 <= moments.min() and moments.max() <= mean + 1.5 * sd + 0.01
        assert abs(moments.mean() - mean) < 0.15 * sd and 0.6 * sd < moments.std() < 0.95 * sd
        assert np.sum(moments == round(mean + 1.5 * sd, 2)) > 0  # clipped at the stated interval
    injured = [p for p in patients if p.injured]
    assert 0.4 < len(injured) / len(patients) < 0.6
    fractions = np.array([p.injured_range_fraction for p in injured])
    assert fractions.min() >= 0.5 and fractions.max() <= 0.8 and fractions.std() > 0.05
    assert all(p.injured_range_fraction == 1.0 for p in patients if not p.injured)
    tight = Population(seed=1, foot_moment_clip_sd=0.0, foot_injured_fraction=0.0).FootPatients(20)
    assert {p.dorsiflexion_moment for p in tight} == {TABLE1_MAX_MOMENT["dorsiflexion"]}
    assert not any(p.injured for p in tight)
    severe = Population(seed=1, foot_injured_fraction=1.0, foot_injured_range_fraction_range=(0.6, 0.6))
    assert {(p.injured, p.injured_range_fraction) for p in severe.FootPatients(20)} == {(True, 0.6)}


def test_bad_foot_settings_name_the_field_and_its_range():
    with pytest.raises(ValueError, match=r"foot_moment_clip_sd must be in \[0, 2\], got 2.5"):
        Population(foot_moment_clip_sd=2.5)
    with pytest.raises(ValueError, match=r"foot_injured_fraction must be in \[0, 1\], got -0.1"):
        Population(foot_injured_fraction=-0.1)
    for bad in ((0.05, 0.8), (0.8, 0.5), (0.5, 1.2), (0.5,)):
        with pytest.raises(
            ValueError, match=r"foot_injured_range_fraction_range must be \[low, high\] with 0.1 <= low"
        ):
            Population(foot_injured_range_fraction_range=bad)


def test_the_foot_patients_are_those_recorded_before_the_arms():
    for seed, recorded in RECORDED_FOOT_PATIENTS:
        assert dc.asdict(Population(seed=seed).FootPatient(recorded["index"])) == recorded
        assert dc.asdict(Population(seed=seed, **ARM_SETTINGS).FootPatient(recorded["index"])) == recorded


def test_the_arm_spreads_default_to_the_experiments_own():
    from rehab_drake.diagrams.ets_marse_vdc.scenario import ComparisonParams
    from rehab_drake.diagrams.hman_path.scenario import HmanTrialsParams

    pop, trials = Population(), HmanTrialsParams()
    assert pop.arm_mass_spread == ComparisonParams().spread
    assert pop.human_stiffness_spread == trials.stiffness_spread
    assert pop.human_period_spread == trials.period_spread
    assert pop.human_phase_spread == trials.phase_spread


@pytest.mark.parametrize("draw", ["ArmMassPatient", "HumanArmPatient"])
def test_an_arm_patient_is_the_leg_patients_person_reproducible_and_plain(draw):
    pop = Population(seed=3)
    arms = [getattr(pop, draw)(i) for i in range(6)]
    assert arms == getattr(pop, f"{draw}s")(6)
    assert arms == [getattr(pop, draw)(i) for i in reversed(range(6))][::-1]
    assert getattr(Population(seed=3), draw)(4) == arms[4]
    assert getattr(Population(seed=4), draw)(4) != arms[4]
    for arm, leg in zip(arms, pop.Patients(6), strict=True):
        assert (arm.index, arm.sex, arm.height, arm.mass) == (leg.index, leg.sex, leg.height, leg.mass)
    cls = type(arms[2])
    assert cls(**json.loads(json.dumps(dc.asdict(arms[2])))) == arms[2]
    assert set(arms[2].Fields()) == {f"patient.{f.name}" for f in dc.fields(cls)}
    own = [f.name for f in dc.fields(cls) if f.name not in ("index", "sex", "height", "mass")]
    for name in own:  # each patient's arm is its own
        assert len({getattr(a, name) for a in arms}) == 6, name
    with pytest.raises(ValueError, match="index"):
        getattr(pop, draw)(-1)


def test_an_arm_mass_patient_is_a_valid_ets_marse_vdc_override():
    from rehab_drake.diagrams.ets_marse_vdc import LoadEtsMarseVdcScenario

    patient = Population(seed=2).ArmMassPatient(5)
    scenario = LoadEtsMarseVdcScenario(data=patient.OverrideYaml())
    assert scenario.arm.body_mass == patient.mass and scenario.arm.scale == patient.arm_scale
    assert scenario.arm.arm_mass == pytest.approx(0.05 * patient.mass * patient.arm_scale)
    assert scenario.square == LoadEtsMarseVdcScenario().square  # the rest is kept
    assert isinstance(patient, ArmMassPatient)


def test_arm_mass_patients_stay_within_their_ranges():
    scales = np.array([p.arm_scale for p in Population(seed=1).ArmMassPatients(400)])
    assert 0.7 <= scales.min() and scales.max() <= 1.3
    assert scales.min() < 0.73 and scales.max() > 1.27  # spread over the comparison's 1 +- 0.3
    assert abs(scales.mean() - 1.0) < 0.03 and abs(scales.std() - 0.3 / math.sqrt(3)) < 0.015  # uniform
    wide = np.array([p.arm_scale for p in Population(seed=1, arm_mass_spread=0.5).ArmMassPatients(200)])
    assert 0.5 <= wide.min() < 0.55 and 1.45 < wide.max() <= 1.5  # ArmMassParams' own range
    assert {p.arm_scale for p in Population(seed=1, arm_mass_spread=0.0).ArmMassPatients(10)} == {1.0}


def test_a_human_arm_patient_is_a_valid_hman_path_override():
    from rehab_drake.diagrams.hman_path import LoadHmanPathScenario

    patient = Population(seed=2).HumanArmPatient(5)
    scenario = LoadHmanPathScenario(data=patient.OverrideYaml())
    default = LoadHmanPathScenario()
    h = scenario.human
    assert (h.stiffness_x, h.stiffness_y) == (patient.stiffness_x, patient.stiffness_y)
    assert h.phase == patient.phase
    assert h.offset == default.human.offset and h.sign_as_printed == default.human.sign_as_printed
    assert scenario.period == pytest.approx(patient.period, abs=1e-12)  # the robot runs at the user's speed
    assert scenario.learner_params.samples_per_cycle == round(patient.period / scenario.time_step)
    assert scenario.disturbance == default.disturbance and scenario.cycles == default.cycles
    assert isinstance(patient, HumanArmPatient)


def test_human_arm_patients_stay_within_their_ranges():
    patients = Population(seed=1).HumanArmPatients(400)
    for name in ("stiffness_x", "stiffness_y"):
        k = np.array([getattr(p, name) for p in patients])
        assert 150.0 <= k.min() < 153.0 and 247.0 < k.max() <= 250.0  # 200 N/m x (1 +- 0.25), uniform
        assert abs(k.std() - 50.0 / math.sqrt(3)) < 2.5
    periods = np.array([p.period for p in patients])
    assert 0.95 <= periods.min() < 0.953 and 1.047 < periods.max() <= 1.05
    assert np.allclose(periods * 1000.0, np.round(periods * 1000.0), atol=1e-9)  # whole 1 ms steps
    phases = np.array([p.phase for p in patients])
    assert -0.15 <= phases.min() < -0.147 and -0.053 < phases.max() <= -0.05
    fixed = Population(seed=1, human_stiffness_spread=0.0, human_period_spread=0.0, human_phase_spread=0.0)
    assert {(p.stiffness_x, p.stiffness_y, p.period, p.phase) for p in fixed.HumanArmPatients(10)} == {
        (200.0, 200.0, 1.0, -0.1)
    }
    wide = np.array([p.period for p in Population(seed=1, human_period_spread=0.2).HumanArmPatients(200)])
    assert 0.8 <= wide.min() < 0.82 and 1.18 < wide.max() <= 1.2


#: TrialScenario's draws (omega, human, disturbance, random_seed) recorded before its user's
#: draw (DrawTrialUser) was shared with the population: the trials study must not change.
RECORDED_TRIALS = [
    (None, "zero", 0, 6.196435214181052, (176.97867137638704, 154.09735239361945, -0.1483472364471471),
     (39.398107176008175, 42.382667318331656, 3.3199073273015394, 3.6884896829519955), 2715582399),
    (None, "resistive", 2, 6.57925163055454, (157.48770463970249, 167.34616475317367, -0.0896219213840556),
     (28.943810849266313, 38.86150545269948, 2.041439018664545, 2.1669310121839804), 4130991039),
    ("random_seed: 7\ntrials: {count: 7, stiffness_spread: 0.4, period_spread: 0.2, phase_spread: 0.9, "
     "disturbance_spread: 1.0}", "zero", 1, 5.545618099893721,
     (197.49385140081972, 236.10565337360092, 0.7655415873617314),
     (47.05282402211919, 17.12912289232375, 4.57518444281274, 4.360244348778303), 657758574),
    ("time_step: 0.002\nlearner: {time_step: 0.002}\nimpedance: {time_step: 0.002}\nrandom_seed: 123",
     "zero", 4, 6.464182414793813, (181.14575202599013, 238.90787742530915, -0.07666668521735283),
     (30.22227564347887, 38.32607202646406, 3.3478135234567494, 3.6865390776927303), 2897071167),
]  # fmt: skip


def test_the_trials_study_draws_what_it_drew_before_the_draw_was_shared():
    from rehab_drake.diagrams.hman_path.scenario import VARIANTS, LoadHmanPathScenario
    from rehab_drake.diagrams.hman_path.trials import TrialScenario

    for text, mode, trial, omega, human, gains, seed in RECORDED_TRIALS:
        s = TrialScenario(LoadHmanPathScenario(VARIANTS["trials"], data=text), mode, trial)
        d = s.disturbance
        assert s.omega == omega and (s.human.stiffness_x, s.human.stiffness_y, s.human.phase) == human
        assert (d.k_d1_x, d.k_d1_y, d.k_d2_x, d.k_d2_y) == gains and s.random_seed == seed


def test_bad_arm_settings_name_the_field_and_its_range():
    with pytest.raises(ValueError, match=r"arm_mass_spread must be in \[0, 0.5\], got 0.6"):
        Population(arm_mass_spread=0.6)
    with pytest.raises(ValueError, match=r"human_stiffness_spread must be in \[0, 0.5\], got -0.1"):
        Population(human_stiffness_spread=-0.1)
    with pytest.raises(ValueError, match=r"human_period_spread must be in \[0, 0.2\], got 0.3"):
        Population(human_period_spread=0.3)
    with pytest.raises(ValueError, match=r"human_phase_spread must be in \[0, 1\] rad, got 1.5"):
        Population(human_phase_spread=1.5)
