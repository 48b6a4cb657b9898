"""The virtual-patient population: reproducible from (seed, index), within its ranges,
plain data, and a valid override of the knee experiment's scenario (the leg patients) and
of the ankle experiments' (the foot patients, the same people with their own ankles)."""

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
from rehab_drake.population import FootPatient, Patient, Population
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
        other = Population(seed=seed, foot_injured_fraction=1.0, foot_moment_clip_sd=0.5)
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
