"""JointAdmittance (paper 002, eqs. 25-27): step response, mode and gain switching, limits,
faults."""

import logging

import numpy as np
import pytest
from helpers import PlanarArm
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from rehab_drake.models import AddRobot
from rehab_drake.models.ets_marse.exercises import REST_POSTURE
from rehab_drake.models.ets_marse.kinematics import EtsMarseKinematics
from rehab_drake.systems.joint_admittance import (
    HIGH_HELP_DAMPING,
    HIGH_HELP_STIFFNESS,
    LOW_HELP_DAMPING,
    LOW_HELP_STIFFNESS,
    JointAdmittance,
    JointAdmittanceParams,
)

H = 1e-3


Q0 = np.array([0.3, 0.6, 0.4])
PARAMS3 = JointAdmittanceParams(stiffness=(2.0, 4.0, 1.0), damping=(1.0, 1.0, 2.0))


@pytest.fixture(scope="module")
def ets_kin():
    plant = MultibodyPlant(1e-3)
    AddRobot(plant, "ets_marse")
    plant.Finalize()
    return EtsMarseKinematics(plant)


def _fixed(system, q, v, q_d, qdot_d, wrench):
    """(simulator, context) of the system alone with its inputs fixed."""
    sim = Simulator(system)
    ctx = sim.get_mutable_context()
    system.GetInputPort("state").FixValue(ctx, np.concatenate([q, v]))
    system.GetInputPort("desired_state").FixValue(ctx, np.concatenate([q_d, qdot_d]))
    system.GetInputPort("handle_wrench").FixValue(ctx, wrench)
    return sim, ctx


def _steps(sim, system, ctx, n_steps, port="delta_q"):
    """The output after k = 1..n_steps updates. AdvanceTo(k h) does the updates at 0, h, ...,
    (k - 1) h (the one at k h waits for the next step), so that is the output held at k h."""
    out = []
    for k in range(1, n_steps + 1):
        sim.AdvanceTo(k * H)
        out.append(system.GetOutputPort(port).Eval(ctx).copy())
    return np.array(out)


def test_step_response_equals_first_order_response():
    arm = PlanarArm()
    adm = JointAdmittance(arm, PARAMS3, wrench_size=3)
    F = np.array([3.0, -2.0, 0.0])
    sim, ctx = _fixed(adm, Q0, np.zeros(3), Q0, np.zeros(3), F)
    dq = _steps(sim, adm, ctx, 2000)
    tau = arm.jacobian(Q0, "position").T @ F
    np.testing.assert_allclose(adm.GetOutputPort("joint_torque").Eval(ctx), tau, rtol=0, atol=1e-15)
    K, C = np.array(PARAMS3.stiffness), np.array(PARAMS3.damping)
    t_end = (np.arange(2000) + 1)[:, None] * H  # the update at t_k gives Dq(t_k + h)
    analytic = tau / K * (1 - np.exp(-K * t_end / C))
    err = np.abs(dq - analytic).max()
    assert err < 1e-13, err  # exact for a held torque: rounding only
    np.testing.assert_allclose(dq[-1] / (tau / K), 1 - np.exp(-2.0 * K / C), rtol=1e-12)  # 1-8 time constants
    # q_a = q_d + Dq (assistive) and its rate is the secant of Dq
    x = adm.GetOutputPort("desired_state").Eval(ctx)
    np.testing.assert_allclose(x[:3], Q0 + dq[-1], atol=1e-15)
    np.testing.assert_allclose(x[3:], (dq[-1] - dq[-2]) / H, rtol=1e-6)


def test_paper_gains_on_ets_marse_wrench(ets_kin):
    """Default (high-help) gains, a 6-wrench on the ETS-MARSE: tau = J^T F, eq. 26 over 1 s."""
    adm = JointAdmittance(ets_kin)
    assert adm.num_joints == 7
    W = np.array([0.1, 0.0, -0.2, 2.0, 5.0, -1.0])  # [m; f], frame 0
    sim, ctx = _fixed(adm, REST_POSTURE, np.zeros(7), REST_POSTURE, np.zeros(7), W)
    dq = _steps(sim, adm, ctx, 1000)[-1]
    tau = ets_kin.jacobian(REST_POSTURE, "pose").T @ W
    K, C = np.array(HIGH_HELP_STIFFNESS), np.array(HIGH_HELP_DAMPING)
    np.testing.assert_allclose(dq, tau / K * (1 - np.exp(-K * 1.0 / C)), rtol=1e-11)
    # the reading of the units: over 1 s the admittance is nearly a damper, Dq ~ tau t / C
    np.testing.assert_allclose(dq, tau * 1.0 / C, rtol=0.031)  # K t / (2 C) <= 3 % (joint 2)


def test_low_help_completion_and_time_constants():
    low, high = JointAdmittanceParams.LowHelp(), JointAdmittanceParams.HighHelp()
    assert low.stiffness == LOW_HELP_STIFFNESS == (0.1, 0.12, 0.1, 0.1, 0.04, 0.04, 0.04)
    assert low.damping == high.damping == LOW_HELP_DAMPING == HIGH_HELP_DAMPING
    assert high == JointAdmittanceParams()
    # the paper's six low-help values are those of joints 1-3 and 5-7; joint 4 completed as 2 x high
    paper_six = (0.1, 0.12, 0.1, 0.04, 0.04, 0.04)
    assert low.stiffness[:3] + low.stiffness[4:] == paper_six
    ratio = np.array(low.stiffness) / np.array(high.stiffness)
    assert np.all(ratio >= 1.6) and ratio[3] == 2.0
    tau_high = np.array(high.damping) / np.array(high.stiffness)
    np.testing.assert_allclose(tau_high, [100, 16.67, 83.33, 200, 250, 250, 250], rtol=1e-3)


def test_mode_switch_blends_without_jump():
    arm = PlanarArm()
    adm = JointAdmittance(arm, PARAMS3, wrench_size=3)
    q = Q0 + np.array([0.2, -0.1, 0.05])  # measured q off the desired q_d = Q0
    sim, ctx = _fixed(adm, q, np.zeros(3), Q0, np.zeros(3), np.array([1.0, 0.5, 0.0]))
    qa = []
    for k in range(1, 1001):
        if k == 301:
            adm.SetMode(ctx, "active")  # the updates from 0.3 s on blend
        sim.AdvanceTo(k * H)
        qa.append(adm.GetOutputPort("desired_state").Eval(ctx)[:3].copy())
        if k == 300 + 250:
            assert adm.GetModeBlend(ctx) == pytest.approx(0.5, abs=1e-12)  # half-way at 0.25 s
    qa = np.array(qa)
    dq = adm.GetOutputPort("delta_q").Eval(ctx)
    jumps = np.abs(np.diff(qa, axis=0)).max(axis=0)
    # smoothstep over 0.5 s: at most 1.5 |q - q_d| h / 0.5 per step, plus the admittance's own step
    tau = arm.jacobian(q, "position").T @ np.array([1.0, 0.5, 0.0])
    bound = 1.5 * np.abs(q - Q0) * H / 0.5 + H * np.abs(tau) / np.array(PARAMS3.damping) + 1e-12
    assert np.all(jumps < bound), (jumps, bound)
    assert adm.GetModeBlend(ctx) == 1.0
    np.testing.assert_allclose(qa[-1], q + dq, atol=1e-15)  # eq. 27 after the blend
    # the same through the mode input port, and back
    adm2 = JointAdmittance(arm, dataclass_replace(PARAMS3, mode="active"), wrench_size=3)
    sim2, ctx2 = _fixed(adm2, q, np.zeros(3), Q0, np.zeros(3), np.zeros(3))
    adm2.GetInputPort("mode").FixValue(ctx2, [0.0])
    sim2.AdvanceTo(0.6)
    assert adm2.GetModeBlend(ctx2) == 0.0
    np.testing.assert_allclose(adm2.GetOutputPort("desired_state").Eval(ctx2)[:3], Q0, atol=1e-15)


def dataclass_replace(params, **kw):
    import dataclasses

    return dataclasses.replace(params, **kw)


def test_gain_switch_is_rate_limited(ets_kin):
    adm = JointAdmittance(ets_kin)
    W = np.array([0, 0, 0, 0, 8.0, 0])
    sim, ctx = _fixed(adm, REST_POSTURE, np.zeros(7), REST_POSTURE, np.zeros(7), W)
    sim.AdvanceTo(0.5)
    low = JointAdmittanceParams.LowHelp()
    adm.SetGains(ctx, low.stiffness, low.damping)
    rates, Ks = [], []
    for k in range(501, 1400):
        sim.AdvanceTo(k * H)
        rates.append(adm.GetOutputPort("desired_state").Eval(ctx)[7:].copy())
        Ks.append(adm.GetGains(ctx)[0])
    Ks = np.array(Ks)
    # ln K rises at 1/s: joint 4 doubles in ln 2 = 0.693 s, joint 3 (x 1.667) in 0.511 s
    k4 = np.flatnonzero(Ks[:, 3] >= low.stiffness[3] * (1 - 1e-12))[0] + 1
    k3 = np.flatnonzero(Ks[:, 2] >= low.stiffness[2] * (1 - 1e-12))[0] + 1
    assert abs(k4 * H - np.log(2.0)) <= 1.5e-3 and abs(k3 * H - np.log(0.1 / 0.06)) <= 1.5e-3
    np.testing.assert_allclose(Ks[-1], low.stiffness, rtol=1e-12)
    rates = np.array(rates)
    assert np.abs(np.diff(rates, axis=0)).max() < 1e-4 * np.abs(rates).max()  # no jump in qdot_a
    # non-positive gains are refused, naming the parameter
    with pytest.raises(ValueError, match=r"damping\[1\] must be in \(0"):
        adm.SetGains(ctx, low.stiffness, (5.0, -1.0, 5, 10, 5, 5, 5))
    with pytest.raises(ValueError, match=r"stiffness\[0\]"):
        JointAdmittanceParams(stiffness=(0.0,) + HIGH_HELP_STIFFNESS[1:])
    with pytest.raises(ValueError, match="stiffness must have 7 entries"):
        adm.SetGains(ctx, (1.0, 1.0), low.damping)
    # a bad gains input is ignored and counted
    adm.GetInputPort("gains").FixValue(ctx, np.full(14, np.nan))
    sim.AdvanceTo(1.41)
    assert adm.GetRejectedInputCount(ctx) >= 10
    np.testing.assert_allclose(adm.GetGains(ctx)[0], low.stiffness, rtol=1e-12)


def test_joint_limit_saturates_without_windup(caplog):
    arm = PlanarArm(upper=(2.5, 0.8, 2.5))
    adm = JointAdmittance(arm, PARAMS3, wrench_size=3)
    q = np.array([0.3, 0.7, 0.4])
    sim, ctx = _fixed(adm, q, np.zeros(3), q, np.zeros(3), np.zeros(3))
    tau_dir = arm.jacobian(q, "position")[:2, 1]  # the force that drives joint 2 up
    F = np.array([*(5.0 * tau_dir / np.linalg.norm(tau_dir)), 0.0])
    adm.GetInputPort("handle_wrench").FixValue(ctx, F)
    with caplog.at_level(logging.WARNING, logger="rehab_drake.systems.joint_admittance"):
        out = _steps(sim, adm, ctx, 3000, "desired_state")
    assert out[:, 1].max() <= 0.8 and out[-1, 1] == 0.8
    n_sat = int(np.sum(out[:, 1] == 0.8))
    assert adm.GetLimitCount(ctx) == n_sat > 1000
    assert sum("joint 2 command saturated at its upper limit" in r.message for r in caplog.records) == 1
    dq = adm.GetOutputPort("delta_q").Eval(ctx)
    assert dq[1] == pytest.approx(0.8 - 0.7, abs=1e-15)  # Dq held at the limit, not wound up
    # pushing back leaves the limit at the next step
    adm.GetInputPort("handle_wrench").FixValue(ctx, -F)
    sim.AdvanceTo(3000 * H)
    assert adm.GetOutputPort("desired_state").Eval(ctx)[1] < 0.8


def test_nan_force_holds_the_command_and_wrong_size_is_refused():
    arm = PlanarArm()
    adm = JointAdmittance(arm, PARAMS3, wrench_size=3)
    sim, ctx = _fixed(adm, Q0, np.zeros(3), Q0, np.zeros(3), np.array([1.0, 1.0, 0.0]))
    sim.AdvanceTo(0.2)
    held = adm.GetOutputPort("desired_state").Eval(ctx).copy()
    adm.GetInputPort("handle_wrench").FixValue(ctx, [np.nan, 0.0, 0.0])
    sim.AdvanceTo(0.3)
    x = adm.GetOutputPort("desired_state").Eval(ctx)
    np.testing.assert_array_equal(x[:3], held[:3])
    np.testing.assert_array_equal(x[3:], 0.0)
    assert adm.IsFaulted(ctx) and adm.GetFaultCount(ctx) == 100
    assert adm.GetOutputPort("status").Eval(ctx)[2] == 1.0
    adm.GetInputPort("handle_wrench").FixValue(ctx, [1.0, 1.0, 0.0])
    sim.AdvanceTo(0.31)
    assert not adm.IsFaulted(ctx) and adm.GetFaultCount(ctx) == 100
    assert np.abs(adm.GetOutputPort("desired_state").Eval(ctx)[:3] - held[:3]).max() < 0.01
    # the wrench port is sized at construction: a wrong-size source is refused
    builder = DiagramBuilder()
    adm6 = builder.AddSystem(JointAdmittance(arm, PARAMS3))
    src = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    with pytest.raises(RuntimeError, match="size"):
        builder.Connect(src.get_output_port(), adm6.GetInputPort("handle_wrench"))
    with pytest.raises(ValueError, match="wrench_size"):
        JointAdmittance(arm, PARAMS3, wrench_size=4)
    with pytest.raises(ValueError, match="3 joints"):
        JointAdmittance(arm)  # the paper's 7 gains on a 3-joint arm


@pytest.mark.parametrize("mode", ["assistive", "active"])
def test_anti_windup_rebases_the_deflection_on_the_accepted_command(mode):
    """Anti-windup at a virtual wall: while ``command_refused`` > 0.5, Dq is re-based to
    q_accepted - base before eq. 26's step (base = q_d assistive, q active, eq. 27), so
    Dq_{k+1} = a (q_accepted - base) + (1 - a) tau / K and q_a = base + Dq_{k+1} starts from
    the accepted command; with the walls accepting, Dq goes on from its own value."""
    arm = PlanarArm()
    params = dataclass_replace(PARAMS3, mode=mode)
    adm = JointAdmittance(arm, params, wrench_size=3)
    q, q_d = Q0 + np.array([0.05, -0.04, 0.03]), Q0
    F = np.array([2.0, -1.0, 0.0])
    sim, ctx = _fixed(adm, q, np.zeros(3), q_d, np.zeros(3), F)
    accepted = Q0 + np.array([-0.1, 0.2, 0.15])
    adm.GetInputPort("accepted_desired_state").FixValue(ctx, np.concatenate([accepted, np.zeros(3)]))
    adm.GetInputPort("command_refused").FixValue(ctx, [1.0])
    base = q if mode == "active" else q_d
    K, C = np.array(PARAMS3.stiffness), np.array(PARAMS3.damping)
    a = np.exp(-H * K / C)
    tau = arm.jacobian(q, "position").T @ F
    dq = _steps(sim, adm, ctx, 1)[-1]
    expected = a * (accepted - base) + (1 - a) * tau / K
    np.testing.assert_allclose(dq, expected, rtol=0, atol=1e-14)
    x = adm.GetOutputPort("desired_state").Eval(ctx)
    np.testing.assert_allclose(x[:3], base + expected, rtol=0, atol=1e-14)
    # from the accepted command, one step on: the leak h K / C and the push h tau / C
    assert np.all(np.abs(x[:3] - accepted) <= H * (K * np.abs(accepted - base) + np.abs(tau)) / C)
    # the walls accept again: no re-base, the admittance integrates from its own Dq
    adm.GetInputPort("command_refused").FixValue(ctx, [0.0])
    dq2 = _steps(sim, adm, ctx, 2)[-1]
    np.testing.assert_allclose(dq2, a * expected + (1 - a) * tau / K, rtol=0, atol=1e-14)


def _active_at(arm, q, F, params):
    """(simulator, context) of an active-mode admittance with the robot held at ``q``."""
    adm = JointAdmittance(arm, params, wrench_size=3)
    sim, ctx = _fixed(adm, q, np.zeros(len(q)), q, np.zeros(len(q)), F)
    adm.SetInitialPosition(ctx, q)
    return adm, sim, ctx


def test_a_joint_past_its_limit_is_not_driven_off_it_against_the_user():
    """Active mode (eq. 27, q_a = q + Dq) with joint 2 10 mrad past its upper limit (an inner
    loop's overshoot) and the user pushing it up, into the limit: the command is the limit,
    and Dq keeps no deflection away from it (limit - q = -10 mrad would make the command
    lead q downward once the joint is back, against the user's push)."""
    arm = PlanarArm(upper=(2.5, 0.8, 2.5))
    params = dataclass_replace(PARAMS3, mode="active")
    q = np.array([0.3, 0.81, 0.4])
    tau_dir = arm.jacobian(q, "position")[:2, 1]
    F = np.array([*(5.0 * tau_dir / np.linalg.norm(tau_dir)), 0.0])  # drives joint 2 up
    adm, sim, ctx = _active_at(arm, q, F, params)
    out = _steps(sim, adm, ctx, 50, "desired_state")
    assert np.all(out[:, 1] == 0.8) and np.all(out[:, 4] == 0.0)
    assert adm.GetOutputPort("delta_q").Eval(ctx)[1] == 0.0
    # the joint back inside (at 0.79): the command goes with the user's push, up, at once
    q_back = np.array([0.3, 0.79, 0.4])
    adm.GetInputPort("state").FixValue(ctx, np.concatenate([q_back, np.zeros(3)]))
    sim.AdvanceTo(sim.get_context().get_time() + 2 * H)
    x = adm.GetOutputPort("desired_state").Eval(ctx)
    assert 0.79 < x[1] <= 0.8 and x[4] > 0.0


def test_soft_limits_brake_the_command_to_rest_at_the_limit(caplog):
    """limit_deceleration a: a command sent toward a limit (the plan jumps 0.5 rad past it)
    moves by at most h sqrt(2 a d) per step, d its distance to the limit, so it comes to rest
    there instead of stopping dead; counted and logged; leaving the limit is not held back."""
    arm = PlanarArm(upper=(2.5, 0.8, 2.5))
    a = 5.0
    params = dataclass_replace(PARAMS3, limit_deceleration=a)
    q = np.array([0.3, 0.5, 0.4])
    q_d = np.array([0.3, 1.0, 0.4])
    adm = JointAdmittance(arm, params, wrench_size=3)
    sim, ctx = _fixed(adm, q, np.zeros(3), q_d, np.zeros(3), np.zeros(3))
    adm.SetInitialPosition(ctx, q)
    with caplog.at_level(logging.WARNING, logger="rehab_drake.systems.joint_admittance"):
        out = _steps(sim, adm, ctx, 800, "desired_state")
    q2 = np.concatenate([[0.5], out[:, 1]])
    steps, d = np.diff(q2), 0.8 - q2[:-1]
    assert np.all(steps >= 0) and np.all(steps <= np.sqrt(2 * a * H * H * d) + 1e-15)
    assert q2.max() <= 0.8 and out[-1, 1] == 0.8  # at rest on the limit
    k = int(np.argmax(steps))  # braking: the rate falls to 0 from its peak at the start
    assert k == 0 and steps[-1] == 0.0 and np.all(np.diff(steps[: np.flatnonzero(steps)[-1]]) <= 1e-15)
    # 0.3 rad from rest-at-the-end in the continuous law: sqrt(2 d / a) = 0.35 s
    t_reach = (np.flatnonzero(out[:, 1] == 0.8)[0] + 1) * H
    assert 0.3 < t_reach < 0.5, t_reach
    # qdot_a is the braked command's own rate, 0 at the limit
    np.testing.assert_allclose(out[1:200, 4], steps[1:200] / H, rtol=1e-9)
    assert adm.GetBrakeCount(ctx) == int(np.sum((steps > 0) & (q2[1:] < 0.8))) > 100
    assert adm.GetLimitCount(ctx) >= 1
    messages = [r.message for r in caplog.records]
    assert sum("joint 2 command braked approaching its upper limit" in m for m in messages) == 1
    assert sum("joint 2 command saturated at its upper limit" in m for m in messages) == 1
    # back from the limit: the plan at 0.795, reached at the next step
    adm.GetInputPort("desired_state").FixValue(ctx, np.concatenate([[0.3, 0.795, 0.4], np.zeros(3)]))
    sim.AdvanceTo(sim.get_context().get_time() + 2 * H)
    assert adm.GetOutputPort("desired_state").Eval(ctx)[1] == pytest.approx(0.795, abs=1e-12)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("limit_deceleration", 0.0, r"limit_deceleration must be in \(0, 1000\] rad/s\^2, got 0"),
        ("limit_deceleration", 5e3, r"limit_deceleration must be in \(0, 1000\] rad/s\^2, got 5000"),
        ("limit_margin", 0.5, r"limit_margin must be in \[0, 0.2\] rad, got 0.5"),
    ],
)
def test_a_bad_limit_parameter_names_itself_and_its_range(field, value, message):
    with pytest.raises(ValueError, match=message):
        JointAdmittanceParams(**{field: value})
