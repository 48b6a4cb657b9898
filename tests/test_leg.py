"""The patient's leg of paper 000 on the 3UPS+RPU robot: statics, tone, impairment, params."""

import dataclasses as dc

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource

from rehab_drake.common.config import LoadConfig
from rehab_drake.diagrams.stations import AddLowerLimbPr4Station
from rehab_drake.limbs.leg import (
    ImpairmentTorque,
    LegGeneralizedForces,
    LegParams,
    LegPosture,
    PassiveTorques,
    StrapPosition,
)
from rehab_drake.models.lower_limb_pr4.exercises import KneeExtensionPath, KneePathJointTrajectory
from rehab_drake.models.lower_limb_pr4.generate_sdf import BOOT_MASS
from rehab_drake.models.lower_limb_pr4.kinematics import (
    LoopClosureGaps,
    LowerLimbPr4Kinematics,
)
from rehab_drake.systems.force_sensing import ForceTorqueSensorParams

G = 9.81


def test_params_validate_and_load_from_yaml():
    with pytest.raises(ValueError, match="thigh_mass"):
        LegParams(thigh_mass=-1)
    with pytest.raises(ValueError, match=r"tone_stiffness\[knee\]"):
        LegParams(tone_stiffness=[1.0, -2.0, 1.0])
    with pytest.raises(ValueError, match="hip_position"):
        LegParams(hip_position=[0.0, 1.0])
    p = LoadConfig(LegParams, data="impaired: true\nknee_rom_limit_deg: 70.0\n")
    assert p.impaired and p.knee_rom_limit_deg == 70.0 and p.thigh_length == 0.3867
    assert LegParams().l_eq == (0.2023, 0.10, 0.3842)


def test_posture_puts_ankle_on_the_strap_with_the_foot_flat():
    p = LegParams()
    np.testing.assert_allclose(np.rad2deg(p.start_posture()), [0.0, 90.0, 0.0], atol=1e-9)
    for pose in KneeExtensionPath()[1][::100]:
        a, b, c = LegPosture(p, pose)
        hip = p.p_WHip()
        knee = hip + p.thigh_length * np.array([np.cos(a), 0, -np.sin(a)])
        ankle = knee + p.shank_length * np.array([np.cos(a + b), 0, -np.sin(a + b)])
        np.testing.assert_allclose(ankle, StrapPosition(pose), atol=1e-12)
        assert a + b + c == pytest.approx(np.pi / 2)
        assert 0.5 < b < np.pi / 2 + 1e-9  # a knee flexion between ~30 and 90 deg
    with pytest.raises(ValueError, match="cannot reach"):
        LegPosture(p, np.array([0.6, 0.9, 0, 0]))


def test_trials_vary_reproducibly_and_impairment_from_the_same_params():
    p = LegParams(patient_seed=7)
    t0, t1 = p.trial_tone(0), p.trial_tone(1)
    assert t0 == p.trial_tone(0) and t0 != t1
    assert not np.allclose(t0.stiffness, t1.stiffness)
    assert LegParams(patient_seed=8).trial_tone(0) != t0
    imp = dc.replace(p, impaired=True)
    ti = imp.trial_tone(0)
    assert ti.stiffness == t0.stiffness and ti.knee_limit == pytest.approx(np.deg2rad(62.0))
    assert t0.knee_limit == -np.inf and t0.impairment_stiffness == 0.0
    q = np.array([0.1, np.deg2rad(55.0), 0.5])
    extra = PassiveTorques(ti, q, np.zeros(3)) - PassiveTorques(t0, q, np.zeros(3))
    assert extra[1] == pytest.approx(imp.impairment_stiffness * np.deg2rad(7.0))
    assert extra[0] == extra[2] == 0.0


def _station(leg_params, time_step=0.005, tare=False, pose=LowerLimbPr4Kinematics.HOME):
    builder = DiagramBuilder()
    st = AddLowerLimbPr4Station(
        builder,
        plant_config=MultibodyPlantConfig(time_step=time_step, discrete_contact_approximation="sap"),
        leg_params=leg_params,
        pose=pose,
        sensor_params=ForceTorqueSensorParams(time_step=0.01, tare=tare, tare_samples=5, tare_start=0.05),
    )
    return builder, st


def test_still_robot_sensor_reads_the_legs_weight_share():
    """Leg without tone, robot holding a pose: the sensor reads the boot's weight plus the
    share of the leg's weight a hand statics computation gives (pin joints, 1 %)."""
    p = LegParams(tone_stiffness=[0, 0, 0])
    pose = np.array([-0.1, 0.86, 0.0, 0.0])
    builder, st = _station(p, pose=pose)
    q = st.kinematics.inverse(pose)
    from pydrake.systems.primitives import ConstantVectorSource

    src = builder.AddSystem(ConstantVectorSource(np.r_[q, np.zeros(4)]))
    builder.Connect(src.get_output_port(), st.plant.get_desired_state_input_port(st.robot))
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(1.0)
    ctx = st.plant.GetMyContextFromRoot(sim.get_context())
    w = st.sensor.get_output_port(0).Eval(st.sensor.GetMyContextFromRoot(sim.get_context()))

    # Hand computation: a, b, c from the plant; unknown strap wrench (Fx, Fz, My) on the foot
    # at the ankle; zero moment about the hip, knee and ankle of everything distal to them.
    a, b, c = [j.get_angle(ctx) for j in st.limb.joints]
    hip = p.p_WHip()
    ex = lambda ang: np.array([np.cos(ang), -np.sin(ang)])  # noqa: E731  (x, z) unit vector
    H = hip[[0, 2]]
    K = H + p.thigh_length * ex(a)
    A = K + p.shank_length * ex(a + b)
    f_ang = a + b + c - np.pi / 2
    cT = H + 0.4095 * p.thigh_length * ex(a)
    cS = K + 0.4459 * p.shank_length * ex(a + b)
    fx, fz = -p.heel_behind_ankle + 0.4415 * p.foot_length, -0.5 * p.ankle_height
    cF = A + fx * ex(f_ang) + fz * np.array([np.sin(f_ang), np.cos(f_ang)])
    W = {"T": (cT, p.thigh_mass), "S": (cS, p.shank_mass), "F": (cF, p.foot_mass)}

    def moment(about, bodies):  # gravity moment about +y of the listed segments
        # moment_y = z*Fx - x*Fz with r relative; F = (0, -m g)
        return sum((W[k][0][0] - about[0]) * W[k][1] * G for k in bodies)

    # Strap wrench on the foot (fx_s, fz_s at A, my_s): moment_y of force at r is
    # (r_z fx - r_x fz). Equilibrium: moment about each joint = 0.
    def row(about):
        r = A - about
        return [r[1], -r[0], 1.0]

    M = np.array([row(A), row(K), row(H)])
    rhs = -np.array([moment(A, "F"), moment(K, "SF"), moment(H, "TSF")])
    fx_s, fz_s, my_s = np.linalg.solve(M, rhs)
    # The sensor reads what boot + leg exert on the robot at the weld (0.09 m below the
    # ankle), in the platform's axes (theta = psi = 0): minus the strap wrench on the foot,
    # plus the boot's weight.
    expected_fz = -fz_s - BOOT_MASS * G  # the foot pushes on the boot with -(fx_s, fz_s)
    expected_fx = -fx_s
    assert w[5] == pytest.approx(expected_fz, rel=0.01)
    assert w[3] == pytest.approx(expected_fx, rel=0.01, abs=0.01 * abs(expected_fz))
    total_leg = p.mass * G
    assert 0.2 * total_leg < fz_s < 0.8 * total_leg
    assert LoopClosureGaps(st.plant, ctx, st.robot).max() < 1e-5
    # The static posture solver agrees with the simulation (leg at rest, no residual torque).
    assert np.abs(LegGeneralizedForces(st.plant, ctx, st.limb, p.trial_tone())).max() < 0.05


def _force_along_path(params, time_step=0.005, duration=12.0):
    builder, st = _station(params, time_step=time_step, tare=True)
    traj = KneePathJointTrajectory(st.kinematics, duration_s=duration, hold_s=0.5)
    src = builder.AddSystem(TrajectorySource(traj, output_derivative_order=1))
    builder.Connect(src.get_output_port(), st.plant.get_desired_state_input_port(st.robot))
    diagram = builder.Build()
    sim = Simulator(diagram)
    sctx = st.sensor.GetMyContextFromRoot(sim.get_context())
    pctx = st.plant.GetMyContextFromRoot(sim.get_context())
    rows = []
    for t in np.arange(0.5, duration, 0.25):
        sim.AdvanceTo(t)
        w = st.sensor.get_output_port(0).Eval(sctx)
        rows.append(
            [
                t,
                np.linalg.norm([w[3], w[5], w[1] / 0.5, w[2] / 0.5]),
                st.limb.knee.get_angle(pctx),
                LoopClosureGaps(st.plant, pctx, st.robot).max(),
            ]
        )
    return np.array(rows)


def test_impaired_leg_force_rises_steeply_past_its_range_and_healthy_does_not():
    p = LegParams()
    healthy = _force_along_path(p)
    impaired = _force_along_path(dc.replace(p, impaired=True))
    assert np.all(np.isfinite(healthy)) and np.all(np.isfinite(impaired))
    # Healthy: the tared force norm grows smoothly to ~10-25 N (the lab's demos: ~18 N).
    assert 8 < healthy[-1, 1] < 25 and healthy[:4, 1].max() < 1.5
    assert np.abs(np.diff(healthy[:, 1])).max() < 3.0  # N per 0.25 s
    # Impaired: identical until the knee reaches its limit, then far above the healthy.
    lim = np.deg2rad(p.knee_rom_limit_deg)
    before = impaired[:, 2] > lim + np.deg2rad(1)
    np.testing.assert_allclose(impaired[before, 1], healthy[before, 1], atol=0.1)
    after = impaired[:, 2] < lim - np.deg2rad(3)
    assert after.any()
    assert np.all(impaired[after, 1] > healthy[after, 1] + 20)
    slope_imp = np.diff(impaired[:, 1]).max()
    slope_h = np.diff(healthy[:, 1]).max()
    assert slope_imp > 5 * slope_h
    assert max(healthy[:, 3].max(), impaired[:, 3].max()) < 1e-5


def test_set_tone_changes_the_trial_in_the_context():
    """The trial's tone lives in the Context: springs, damping and the impairment."""
    p = LegParams(impaired=True)
    builder, st = _station(p)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    tone = p.trial_tone(3)
    st.SetLegTone(ctx, tone)
    torques = st.limb_systems["passive_torques"]
    np.testing.assert_allclose(
        torques.GetTone(torques.GetMyContextFromRoot(ctx)),
        tone.impairment_vector(),
    )
    pctx = st.plant.GetMyContextFromRoot(ctx)
    assert st.limb.knee.GetDampingVector(pctx)[0] == pytest.approx(tone.damping[1])
    for spring, k, rest in zip(st.limb.springs, tone.stiffness, tone.rest, strict=True):
        assert spring.GetStiffness(pctx) == pytest.approx(k)
        assert spring.GetNominalAngle(pctx) == pytest.approx(rest)
    # the plant's springs plus the impairment system give PassiveTorques at rest
    from pydrake.multibody.tree import MultibodyForces

    def force_elements(context):
        forces = MultibodyForces(st.plant)
        st.plant.CalcForceElementsContribution(context, forces)
        return forces.generalized_forces().copy()

    pctx = st.plant.GetMyMutableContextFromRoot(ctx)
    with_springs = force_elements(pctx)
    for spring in st.limb.springs:
        spring.SetStiffness(pctx, 0.0)
    spring_torques = with_springs - force_elements(pctx)
    vi = [j.velocity_start() for j in st.limb.joints]
    impairment = torques.get_output_port(0).Eval(torques.GetMyContextFromRoot(ctx))
    mask = np.ones(impairment.size, bool)
    mask[st.limb.knee.velocity_start()] = False
    assert np.all(impairment[mask] == 0)
    q = [j.get_angle(pctx) for j in st.limb.joints]
    np.testing.assert_allclose(
        spring_torques[vi] + impairment[vi],
        PassiveTorques(tone, q, np.zeros(3)),
        atol=1e-9,
    )


def test_a_healthy_leg_needs_no_python_torque_system():
    builder, st = _station(LegParams())
    assert "passive_torques" not in st.limb_systems
    ctx = builder.Build().CreateDefaultContext()
    tone = LegParams().trial_tone(2)
    st.SetLegTone(ctx, tone)
    pctx = st.plant.GetMyContextFromRoot(ctx)
    assert st.limb.springs[1].GetStiffness(pctx) == pytest.approx(tone.stiffness[1])


def test_attempt_variation_is_seeded_relaxing_and_validated():
    p = LegParams(patient_seed=7, attempts_vary=True)
    assert p.attempt_variation(0) == (0.0, 1.0)
    draws = [p.attempt_variation(k) for k in range(1, 8)]
    assert draws == [LegParams(patient_seed=7).attempt_variation(k) for k in range(1, 8)]
    relax = np.array([d[0] for d in draws])
    assert np.all(np.diff(np.r_[0.0, relax]) >= 0)  # the range never shrinks
    steps = np.rad2deg(np.diff(np.r_[0.0, relax]))
    assert 2.0 < steps.mean() < 6.0 and steps.std() > 0.2  # a few degrees, not all alike
    scales = np.array([d[1] for d in draws])
    assert len(set(np.round(scales, 6))) == len(scales) and np.all((scales > 0.3) & (scales < 3))
    other = LegParams(patient_seed=8).attempt_variation(3)
    assert other != p.attempt_variation(3)
    fixed = LegParams(
        attempt_relax_deg=3.0, attempt_relax_spread_deg=0.0, attempt_tone_spread=0.0, attempt_fatigue=0.1
    )
    assert fixed.attempt_variation(3) == pytest.approx((np.deg2rad(9.0), 0.9**3))
    for field, value in [
        ("attempt_relax_deg", -1.0),
        ("attempt_relax_spread_deg", 11.0),
        ("attempt_tone_spread", 2.0),
        ("attempt_fatigue", 0.5),
        ("attempt_exit_deg", -0.1),
        ("patient_seed", -1),
    ]:
        with pytest.raises(ValueError, match=f"{field} must be"):
            LegParams(**{field: value})
    with pytest.raises(ValueError, match="attempts_vary"):
        LegParams(attempts_vary=1)
    with pytest.raises(ValueError, match="attempt must be"):
        p.attempt_variation(-1)
    loaded = LoadConfig(LegParams, data="attempts_vary: true\nattempt_relax_deg: 3.5\n")
    assert loaded.attempts_vary and loaded.attempt_relax_deg == 3.5


class _AttemptBench:
    """The impaired leg's torque system in a station's context, its knee set and its
    attempts' update applied by hand."""

    def __init__(self, params):
        builder, st = _station(params, time_step=0.01)
        self.diagram = builder.Build()
        self.st = st
        self.root = self.diagram.CreateDefaultContext()
        self.torques = st.limb_systems["passive_torques"]
        self.ctx = self.torques.GetMyMutableContextFromRoot(self.root)
        self.pctx = st.plant.GetMyMutableContextFromRoot(self.root)

    def step(self, knee_deg, knee_rate=0.0):
        """Sets the knee, applies one attempts' update, returns the knee's torque."""
        self.st.limb.knee.set_angle(self.pctx, np.deg2rad(knee_deg))
        self.st.limb.knee.set_angular_rate(self.pctx, knee_rate)
        update = self.torques.EvalUniquePeriodicDiscreteUpdate(self.ctx)
        self.ctx.get_mutable_discrete_state().SetFrom(update)
        return self.torque()

    def torque(self):
        tau = self.torques.get_output_port(0).Eval(self.ctx)
        return tau[self.st.limb.knee.velocity_start()]

    def state(self):
        return self.torques.GetAttemptState(self.ctx)


def test_attempts_count_relax_the_limit_and_vary_the_stiffness():
    p = LegParams(impaired=True, attempts_vary=True, patient_seed=3)
    bench = _AttemptBench(p)
    k_i, d_i = p.impairment_stiffness, p.impairment_damping
    lim0 = np.deg2rad(p.knee_rom_limit_deg)
    s = bench.state()
    assert s == dict(attempts=0, in_range=False, knee_limit=pytest.approx(lim0), scale=1.0)
    assert bench.step(70.0) == 0.0 and bench.state()["attempts"] == 0
    # attempt 1: the knee enters its range; the torque is the tone's (scale 1, limit 62 deg)
    tau = bench.step(61.0, knee_rate=-0.1)
    assert bench.state()["attempts"] == 1 and bench.state()["in_range"]
    assert tau == pytest.approx(ImpairmentTorque(lim0, k_i, d_i, np.deg2rad(61.0), -0.1))
    assert bench.step(60.0) > 0
    # back above the limit but within attempt_exit_deg: still the same attempt
    assert bench.step(62.5) == 0.0
    assert bench.state() == dict(attempts=1, in_range=True, knee_limit=pytest.approx(lim0), scale=1.0)
    # out of the range: attempt 1 ends, attempt 2 gets its relaxation and scale
    bench.step(63.5)
    relax1, scale1 = p.attempt_variation(1)
    s = bench.state()
    assert not s["in_range"] and s["attempts"] == 1
    assert s["knee_limit"] == pytest.approx(lim0 - relax1) and s["scale"] == pytest.approx(scale1)
    assert relax1 > 0 and scale1 != 1.0
    # the old limit no longer resists; the new one does, with the new stiffness
    lim1 = lim0 - relax1
    assert bench.step(np.rad2deg(lim0) - 0.5) == 0.0 and bench.state()["attempts"] == 1
    b = lim1 - np.deg2rad(1.0)
    tau = bench.step(np.rad2deg(b), knee_rate=-0.2)
    assert bench.state()["attempts"] == 2
    assert tau == pytest.approx(ImpairmentTorque(lim1, scale1 * k_i, scale1 * d_i, b, -0.2))
    bench.step(np.rad2deg(lim1) + 1.5)
    assert bench.state()["knee_limit"] == pytest.approx(lim0 - p.attempt_variation(2)[0])
    # the state holds offsets from the tone: a new tone moves every attempt's limit with it
    tone = dc.replace(p, knee_rom_limit_deg=70.0).trial_tone()
    bench.st.SetLegTone(bench.root, tone)
    assert bench.state()["knee_limit"] == pytest.approx(np.deg2rad(70.0) - p.attempt_variation(2)[0])
    # a reset context starts the patient afresh
    fresh = bench.torques.GetMyContextFromRoot(bench.diagram.CreateDefaultContext())
    assert bench.torques.GetAttemptState(fresh)["attempts"] == 0
    assert np.array_equal(bench.torques.GetOutputPort("attempt_state").Eval(bench.ctx)[:2], [2, 0])


def test_attempts_off_leave_the_system_as_it_was():
    p = LegParams(impaired=True)
    bench = _AttemptBench(p)
    assert bench.ctx.num_discrete_state_groups() == 0
    assert bench.torques.num_output_ports() == 1
    assert bench.torques.GetUniquePeriodicDiscreteUpdateAttribute() is None
    with pytest.raises(ValueError, match="attempts_vary"):
        bench.torques.GetAttemptState(bench.ctx)
    lim0 = np.deg2rad(p.knee_rom_limit_deg)
    bench.st.limb.knee.set_angle(bench.pctx, lim0 - 0.1)
    assert bench.torque() == pytest.approx(p.impairment_stiffness * 0.1)
    # with attempts on, one periodic event at a power-of-two multiple of the plant's step
    on = _AttemptBench(dc.replace(p, attempts_vary=True))
    event = on.torques.GetUniquePeriodicDiscreteUpdateAttribute()
    assert event.period_sec() == pytest.approx(on.torques.ATTEMPT_STEPS * 0.01)
    assert on.torques.ATTEMPT_STEPS in (1, 2, 4, 8, 16)


def test_the_straps_damping_is_checked_against_the_plant_step_and_sized_to_the_foot():
    """The strap (a bushing) acts explicitly in the discrete plant: its damping on the foot's
    pitch inertia must stay within STRAP_DAMPING_STEP_LIMIT at the plant's step. The
    default passes with room; a light foot in a too-damped strap is refused by name; an
    anthropometric leg's strap is sized to its foot and the light foot then runs the path
    at 10 ms with the force of a healthy leg (with the old 0.5 N m s/rad strap it diverged
    to 1300 N)."""
    from rehab_drake.limbs.leg import STRAP_DAMPING_STEP_LIMIT, LegAnthropometry

    p = LegParams()
    assert p.strap_torque_damping * 0.01 / p.foot_pitch_inertia() == pytest.approx(0.963, abs=1e-3)
    p.check_strap_step(0.01)
    light = dc.replace(p, foot_mass=0.5, strap_torque_damping=0.5)
    with pytest.raises(ValueError, match=r"strap_torque_damping must be in \[0, 0.203\] N m s/rad"):
        light.check_strap_step(0.01)
    with pytest.raises(ValueError, match="strap_torque_damping"):
        _station(light, time_step=0.01)
    light.check_strap_step(0.002)  # a finer step takes it
    from rehab_drake.diagrams.knee_self_paced import LoadKneeSelfPacedScenario

    with pytest.raises(ValueError, match=r"leg.strap_torque_damping must be in \[0, 0.389\]"):
        LoadKneeSelfPacedScenario(data="leg: {strap_torque_damping: 0.9}")  # named at load
    small = LegAnthropometry(1.5993, 60.18, "female")  # a 0.78 kg foot
    leg = dc.replace(p, **small)
    ratio = leg.strap_torque_damping * 0.01 / leg.foot_pitch_inertia()
    assert ratio == pytest.approx(0.963, abs=1e-3) and ratio < STRAP_DAMPING_STEP_LIMIT
    assert leg.strap_torque_damping < p.strap_torque_damping
    force = _force_along_path(leg, time_step=0.01, duration=21.0)
    assert np.all(np.isfinite(force)) and force[:, 1].max() < 30.0
