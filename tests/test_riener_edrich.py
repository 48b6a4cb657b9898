"""Riener and Edrich (1999) passive joint moments, their use as the leg's tone, and the
de Leva (1996) anthropometric scaling."""

import dataclasses as dc
import math

import numpy as np
import pytest

from rehab_drake.common.config import ConfigError
from rehab_drake.diagrams.knee_self_paced import LoadKneeSelfPacedScenario
from rehab_drake.limbs.leg import (
    LegAnthropometry,
    LegParams,
    RienerEdrichLegStiffness,
    RienerEdrichLegTorques,
    RienerEdrichLinearTone,
    RienerEdrichMoments,
    RienerEdrichStiffness,
)
from rehab_drake.limbs.leg.params import PassiveTorques
from rehab_drake.limbs.leg.riener_edrich import RienerEdrichResidualTorques, RienerEdrichToneTorques

e = math.exp


def _published(h, k, a):
    """The three equations as printed (deg, N m; plantarflexion +), typed independently of
    the module's coefficient table."""
    hip = e(1.4655 - 0.0034 * k - 0.0750 * h) - e(1.3403 - 0.0226 * k + 0.0305 * h) + 8.072
    knee = (
        e(1.800 - 0.0460 * a - 0.0352 * k + 0.0217 * h)
        - e(-3.971 - 0.0004 * a + 0.0495 * k - 0.0128 * h)
        - 4.820
        + e(2.220 - 0.150 * k)
    )
    ankle = e(2.1016 - 0.0843 * a - 0.0176 * k) - e(-7.9763 + 0.1949 * a + 0.0008 * k) - 1.792
    return np.array([hip, knee, ankle])


#: (phi_H, phi_K, phi_A) deg -> (M_hip, M_knee, M_ankle) N m, pinned.
PINNED = {
    (0, 0, 0): (8.5815181627, 10.4181237612, 6.3869027346),
    (90, 90, 0): (0.2977272164, -3.5377294105, -0.1143735291),
    (30, 60, -10): (5.9862524829, -2.8468743254, 4.8180567222),
    (-10, 5, 20): (14.5684177273, 1.1294334939, -0.4213703057),
}


@pytest.mark.parametrize("posture", list(PINNED))
def test_moments_match_the_published_equations_at_pinned_points(posture):
    got = RienerEdrichMoments(*posture)
    np.testing.assert_allclose(got, _published(*posture), rtol=0, atol=1e-12)
    np.testing.assert_allclose(got, PINNED[posture], rtol=0, atol=1e-9)


def test_each_moment_is_restoring_over_the_measured_ranges():
    rng = np.random.default_rng(0)
    for h, k, a in zip(
        rng.uniform(-10, 100, 50), rng.uniform(0, 110, 50), rng.uniform(-25, 35, 50), strict=True
    ):
        J = RienerEdrichStiffness(h, k, a)
        assert np.all(np.diag(J) < 0), (h, k, a, J)


def test_bi_articular_coupling_has_the_physiological_direction():
    """The signs fix the ankle convention (plantarflexion +): the gastrocnemius, stretched
    by dorsiflexion and knee extension, flexes the knee and plantarflexes the ankle; the
    hamstrings, stretched by hip flexion and knee extension, flex the knee and extend the
    hip."""
    M = RienerEdrichMoments
    assert M(30, 20, -20)[1] > M(30, 20, 0)[1] + 1.0  # dorsiflexion -> more knee flexing
    assert M(30, 10, -15)[2] > M(30, 60, -15)[2] + 1.0  # knee extended -> more plantarflexing
    assert M(80, 10, 0)[0] < M(80, 80, 0)[0] - 1.0  # knee extended -> more hip extending
    assert M(90, 20, 0)[1] > M(0, 20, 0)[1] + 1.0  # hip flexed -> more knee flexing


def test_the_hyperextension_term_has_the_digits_0150():
    """exp(2.220 - 0.150 phi_K): tens of N m at 10 deg of hyper-extension (45.0 N m), not the
    3.0e7 N m (exp(2.220 + 15.0)) a copy with 1.50 gives."""
    m = RienerEdrichMoments(0, -10, 0)[1]
    assert 40 < m < 60
    assert RienerEdrichMoments(0, 60, 0)[1] < 0  # flexed knee: an extending moment


def test_leg_torques_and_their_stiffness_in_the_legs_joint_angles():
    q = np.deg2rad([10.0, 70.0, 5.0])  # thigh 10 deg below horizontal: hip flexion 80 deg
    tau = RienerEdrichLegTorques(q)
    M = RienerEdrichMoments(80.0, 70.0, 5.0)
    np.testing.assert_allclose(tau, [-M[0], M[1], M[2]], atol=1e-12)
    K = RienerEdrichLegStiffness(q)
    h = 1e-6
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        numeric = -(RienerEdrichLegTorques(q + dq) - RienerEdrichLegTorques(q - dq)) / (2 * h)
        np.testing.assert_allclose(K[:, j], numeric, rtol=1e-5, atol=1e-6)
    assert np.all(np.diag(K) > 0)


def test_the_linear_tone_matches_moment_and_slope_at_the_start_posture():
    params = LegParams(tone_model="riener_edrich")
    q0 = params.start_posture()
    k, rest = RienerEdrichLinearTone(q0)
    np.testing.assert_allclose(-k * (q0 - rest), RienerEdrichLegTorques(q0), atol=1e-12)
    np.testing.assert_allclose(k, np.diag(RienerEdrichLegStiffness(q0)), atol=1e-12)
    # the seated start (hip 90, knee 90, ankle 0 deg): 13.6, 5.07, 8.11 N m/rad
    np.testing.assert_allclose(k, [13.608, 5.074, 8.109], atol=2e-3)
    # the patient's mean tone: these times the patient's own multipliers, scaled
    mean = params.trial_tone()
    scaled = dc.replace(params, tone_scale=2.0).trial_tone()
    np.testing.assert_allclose(np.array(scaled.stiffness), 2 * np.array(mean.stiffness), rtol=1e-12)
    np.testing.assert_allclose(mean.rest, rest, atol=1e-12)


def test_the_default_tone_is_unchanged_and_the_option_validates():
    p = LegParams()
    assert (p.tone_model, p.tone_scale) == ("linear", 1.0)
    mult = np.exp(0.2 * np.random.default_rng([0, 0xC0FFEE]).standard_normal(3))
    assert p.trial_tone().stiffness == tuple(np.array([4.0, 6.0, 3.0]) * mult)
    with pytest.raises(ValueError, match="tone_model"):
        LegParams(tone_model="hill")
    with pytest.raises(ValueError, match="tone_scale"):
        LegParams(tone_scale=0.0)
    scenario = LoadKneeSelfPacedScenario(data="leg: {tone_model: riener_edrich}")
    assert scenario.leg.tone_model == "riener_edrich" and scenario.leg.patient_seed == 7
    with pytest.raises(ConfigError, match="leg.tone_model"):
        LoadKneeSelfPacedScenario(data="leg: {tone_model: nope}")


def test_de_leva_scaling_reproduces_the_reference_subjects():
    male = LegAnthropometry(1.741, 73.0, "male")
    assert male["thigh_length"] == pytest.approx(0.4222)
    assert male["shank_length"] == pytest.approx(0.4340)
    assert male["foot_length"] == pytest.approx(0.2581)
    assert male["thigh_mass"] == pytest.approx(0.1416 * 73.0)
    female = LegAnthropometry(1.735, 61.9, "female")
    assert female["thigh_length"] == pytest.approx(0.3685)
    assert female["shank_mass"] == pytest.approx(0.0481 * 61.9)
    tall = LegAnthropometry(1.90, 90.0, "male")
    assert tall["shank_length"] == pytest.approx(0.4340 * 1.90 / 1.741)
    LegParams(**tall)  # a valid leg
    with pytest.raises(ValueError, match="height"):
        LegAnthropometry(2.5, 70.0)
    with pytest.raises(ValueError, match="sex"):
        LegAnthropometry(1.7, 70.0, "x")


def test_the_tone_is_the_published_nonlinear_law_with_its_coupling():
    params = LegParams(tone_model="riener_edrich")
    q0 = params.start_posture()
    k0, rest0 = RienerEdrichLinearTone(q0)
    rng = np.random.default_rng(3)
    for _ in range(20):  # the reference's own tangent: the published moments, unchanged
        q = q0 + np.deg2rad(rng.uniform(-25, 25, 3))
        np.testing.assert_allclose(
            RienerEdrichToneTorques(q, k0, rest0, q0), RienerEdrichLegTorques(q), atol=1e-12
        )
    # a trial: multipliers m and rest offsets o, tau = m tau_RE(q - o)
    tone = dc.replace(params, tone_scale=1.7, tone_rest_offset_deg=(2.0, -3.0, 1.0)).trial_tone(4)
    m, o = np.array(tone.stiffness) / k0, np.array(tone.rest) - rest0
    q = q0 + np.deg2rad([10.0, -20.0, 5.0])
    expected = m * RienerEdrichLegTorques(q - o)
    np.testing.assert_allclose(PassiveTorques(tone, q, np.zeros(3)), expected, atol=1e-12)
    # the remainder beyond the springs vanishes, with its direct slope, at q - o = q0
    residual = RienerEdrichResidualTorques(q0 + o, tone.stiffness, tone.rest, q0)
    np.testing.assert_allclose(residual, 0.0, atol=1e-12)
    for j in range(3):
        dq = 1e-6 * np.eye(3)[j]
        slope = (RienerEdrichResidualTorques(q0 + o + dq, tone.stiffness, tone.rest, q0) - residual) / 1e-6
        assert abs(slope[j]) < 1e-4
    # the coupling: flexing the hip 20 deg changes the knee's moment (the hamstrings), which
    # a spring per joint cannot do
    hip = q + np.deg2rad([-20.0, 0.0, 0.0])  # a down: more hip flexion
    assert abs(PassiveTorques(tone, hip, np.zeros(3))[1] - PassiveTorques(tone, q, np.zeros(3))[1]) > 0.2
    linear = dc.replace(tone, riener_edrich=())
    assert PassiveTorques(linear, hip, np.zeros(3))[1] == PassiveTorques(linear, q, np.zeros(3))[1]


def test_the_knee_station_applies_the_nonlinear_tone():
    """Springs (the plant's) plus LegPassiveTorques' output equal the law at a posture far
    from the start, for a healthy leg (the system is added for the tone alone) and an
    impaired one, and a short knee run with it completes."""
    from pydrake.systems.framework import DiagramBuilder

    from rehab_drake.diagrams.stations import AddLowerLimbPr4Station

    for impaired in (False, True):
        params = LegParams(tone_model="riener_edrich", impaired=impaired, tone_scale=1.3)
        b = DiagramBuilder()
        station = AddLowerLimbPr4Station(b, leg_params=params)
        system = station.limb_systems["passive_torques"]
        diagram = b.Build()
        root = diagram.CreateDefaultContext()
        tone = params.trial_tone(2)
        station.SetLegTone(root, tone)
        plant = station.plant
        ctx = plant.GetMyMutableContextFromRoot(root)
        leg = station.limb
        q = params.start_posture() + np.deg2rad([15.0, -25.0, 10.0])
        for joint, value in zip(leg.joints, q, strict=True):
            joint.set_angle(ctx, value)
            joint.set_angular_rate(ctx, 0.0)
        # the plant's springs as set in its context (the bushing to the boot apart)
        springs = np.array(
            [
                -sp.GetStiffness(ctx) * (qj - sp.GetNominalAngle(ctx))
                for sp, qj in zip(leg.springs, q, strict=True)
            ]
        )
        v = [j.velocity_start() for j in leg.joints]
        applied = system.get_output_port(0).Eval(system.GetMyContextFromRoot(root))[v]
        expected = PassiveTorques(tone, q, np.zeros(3))
        np.testing.assert_allclose(springs + applied, expected, atol=1e-9)
        assert np.abs(applied).max() > 0.5  # the nonlinear part is really there
    scenario = LoadKneeSelfPacedScenario(
        data="leg: {tone_model: riener_edrich}\nn_demonstrations: 2\nstage3_duration: 3.0\n"
        "n_basis: 400\npath: {duration: 8.0, hold: 0.5, ramp: 1.0}\n"
    )
    from rehab_drake.diagrams.registry import GetExperiment, RunMetrics

    metrics = RunMetrics(GetExperiment("knee-self-paced"), scenario)
    assert metrics["nan_signals"] == 0 and metrics["max_gap"] < 1e-3
