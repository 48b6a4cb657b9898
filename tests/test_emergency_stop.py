"""SoftEmergencyStop: paper 001, section 4.7 and section 5.2.3 (Figs. 14-15)."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from rehab_drake.learning import fit_dmp
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics
from rehab_drake.systems import (
    PhaseStoppingDmp,
    PhaseStoppingDmpParams,
    SoftEmergencyStop,
    SoftEmergencyStopParams,
)

TS = 0.01
PRESSES = ((19.0, 24.0), (44.0, 53.0))  # s, as in paper 001's Figs. 14-15
DURATION = 65.0
#: Rest reached (within 1e-4 m of it on every joint) at most this long after a press, with
#: the default parameters (tau = 3 s, goal time constant 0.4 s); measured 3.2 s (1 mm: 2.2 s).
REST_TIME = 3.5  # s
#: Bounds on the command's finite differences at 10 ms. Measured in the Figs. 14-15 run:
#: max |dv| per step 0.0022 m/s and jerk 6.4 m/s^3 (at a press, from the goal filter's
#: first step), 2.4 m/s^3 at a release, 0.6 m/s^3 at the hand-back; the exercise alone
#: (amplitude 0.08 m, period 5 s) 0.0013 m/s per step and 0.16 m/s^3.
MAX_DV = 0.005  # m/s per step (an acceleration step of 0.5 m/s^2)
MAX_JERK = 10.0  # m/s^3


def _rest():
    """The 3-PRS's rest pose of section 5.2.3 (heave 0.3 m, roll = pitch = 0) in joints."""
    return Ankle3PrsKinematics().inverse(np.array([0.3, 0.0, 0.0]))


class PhaseExercise(LeafSystem):
    """A simple exercise whose phase s (s) advances by nu h each step; q = c + A sin(w s + p)."""

    def __init__(self, offset, amplitude, period, shift):
        super().__init__()
        self.c, self.A = np.asarray(offset, float), np.asarray(amplitude, float)
        self.w, self.p = 2 * np.pi / period, np.asarray(shift, float)
        n = self.c.size
        self.nu = self.DeclareVectorInputPort("relative_velocity", 1)
        self.s = self.DeclareDiscreteState(1)
        self.q = self.DeclareDiscreteState(self.Pose(0.0))
        self.DeclareStateOutputPort("phase", self.s)
        self.DeclareStateOutputPort("position", self.q)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=TS, offset_sec=0.0, update=self._update)
        self.n = n

    def Pose(self, s):
        """Starts at rest: the sine's amplitude fades in (quintic) over the first 2 s of phase."""
        u = min(max(s / 2.0, 0.0), 1.0)
        return self.c + u**3 * (10 - 15 * u + 6 * u * u) * self.A * np.sin(self.w * s + self.p)

    def _update(self, context, state):
        s = context.get_discrete_state(self.s).GetAtIndex(0) + float(self.nu.Eval(context)[0]) * TS
        state.get_mutable_value(self.s)[0] = s
        state.set_value(self.q, self.Pose(s))


class Button(LeafSystem):
    """1 during the given [start, end) intervals, 0 otherwise; ``bad`` times give NaN."""

    def __init__(self, presses, bad=()):
        super().__init__()
        self.presses, self.bad = presses, bad
        self.DeclareVectorOutputPort("button", 1, self._calc)

    def _calc(self, context, out):
        t = context.get_time()
        if any(lo <= t < hi for lo, hi in self.bad):
            out.SetAtIndex(0, math.nan)
        else:
            out.SetAtIndex(0, float(any(lo - 1e-9 <= t < hi - 1e-9 for lo, hi in self.presses)))


class BadCommand(LeafSystem):
    """Passes a command through, NaN during the ``bad`` intervals."""

    def __init__(self, n, bad):
        super().__init__()
        self.bad = bad
        self.u = self.DeclareVectorInputPort("u", n)
        self.DeclareVectorOutputPort("y", n, self._calc)

    def _calc(self, context, out):
        t = context.get_time()
        u = self.u.Eval(context)
        out.SetFromVector(np.full(u.size, math.nan) if any(lo <= t < hi for lo, hi in self.bad) else u)


def Run(presses=PRESSES, duration=DURATION, bad_button=(), bad_command=(), params=SoftEmergencyStopParams()):
    kin_rest = _rest()
    builder = DiagramBuilder()
    ex = builder.AddSystem(PhaseExercise([0.01, 0.0, -0.01], [0.08, 0.06, 0.05], 5.0, [0.0, 1.0, 2.0]))
    stop = builder.AddSystem(SoftEmergencyStop(kin_rest, params, initial_position=ex.Pose(0.0)))
    button = builder.AddSystem(Button(presses, bad_button))
    builder.Connect(button.get_output_port(), stop.GetInputPort("button"))
    if bad_command:
        cmd = builder.AddSystem(BadCommand(3, bad_command))
        builder.Connect(ex.GetOutputPort("position"), cmd.get_input_port())
        builder.Connect(cmd.get_output_port(), stop.GetInputPort("exercise_position"))
    else:
        builder.Connect(ex.GetOutputPort("position"), stop.GetInputPort("exercise_position"))
    builder.Connect(stop.GetOutputPort("relative_velocity"), ex.GetInputPort("relative_velocity"))
    logs = {
        name: LogVectorOutput(stop.GetOutputPort(name), builder, TS)
        for name in ("position", "velocity", "relative_velocity", "mode")
    }
    logs["phase"] = LogVectorOutput(ex.GetOutputPort("phase"), builder, TS)
    logs["exercise"] = LogVectorOutput(ex.GetOutputPort("position"), builder, TS)
    logs["button"] = LogVectorOutput(button.get_output_port(), builder, TS)
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(duration)
    ctx = sim.get_context()
    out = {k: log.FindLog(ctx).data().T.copy() for k, log in logs.items()}
    out["t"] = logs["position"].FindLog(ctx).sample_times().copy()
    out["faults"] = stop.GetFaultCount(stop.GetMyContextFromRoot(ctx))
    out["rest"] = kin_rest
    out["ex"] = ex
    return out


def Differences(q, h=TS):
    v = np.diff(q, axis=0) / h
    a = np.diff(v, axis=0) / h
    return v, a, np.diff(a, axis=0) / h


@pytest.fixture(scope="module")
def run():
    return Run()


def test_rest_pose_of_the_3prs_is_zero_joints():
    np.testing.assert_allclose(_rest(), 0.0, atol=1e-12)


def test_travel_to_rest_and_back(run):
    t, q, mode = run["t"], run["position"], run["mode"][:, 0]
    for lo, hi in PRESSES:
        k = np.searchsorted(t, lo + REST_TIME)
        assert np.max(np.abs(q[k] - run["rest"])) < 1e-4, f"rest not reached {REST_TIME} s after {lo} s"
        # at rest until the release
        held = (t >= lo + REST_TIME) & (t < hi)
        assert np.max(np.abs(q[held] - run["rest"])) < 1e-4
        assert np.all(mode[(t > lo + 0.02) & (t < hi)] == SoftEmergencyStop.TO_REST)
        # after the release: back, hand back, follow
        after = mode[(t > hi + 0.02) & (t < hi + 10.0)]
        assert SoftEmergencyStop.BACK in after and SoftEmergencyStop.HAND_BACK in after
        assert after[-1] == SoftEmergencyStop.FOLLOW
    # once back, the command is the exercise's again (one step behind it)
    follow = (mode == SoftEmergencyStop.FOLLOW)[1:]
    np.testing.assert_allclose(q[1:][follow], run["exercise"][:-1][follow], atol=1e-12)
    assert run["faults"] == 0


def test_phase_held_while_pressed_and_resumed(run):
    """The exercise's phase stands still from the press until the command is back at the
    pose it left, then resumes from the same value; over the hand-back ramp (a quintic
    smoothstep) it loses half the ramp's time."""
    t, s, nu, mode = run["t"], run["phase"][:, 0], run["relative_velocity"][:, 0], run["mode"][:, 0]
    lost = 0.0
    for lo, hi in PRESSES:
        k_back = np.flatnonzero((t > hi) & (mode == SoftEmergencyStop.HAND_BACK))[0]
        held = (t >= lo + 0.02) & (t <= t[k_back])
        assert np.ptp(s[held]) == 0.0, "the exercise's phase moved while held"
        assert np.all(nu[held] == 0.0)
        k_follow = np.flatnonzero((t > hi) & (mode == SoftEmergencyStop.FOLLOW))[0]
        assert s[k_follow + 100] - s[k_follow] == pytest.approx(1.0, abs=1e-9)  # nominal pace again
        lost += t[k_back] - lo + SoftEmergencyStopParams().handback_time / 2
    assert s[-1] == pytest.approx(np.sum(nu[:-1]) * TS, abs=1e-9)
    assert s[-1] == pytest.approx(t[-1] - lost, abs=0.05)


def test_returns_to_the_pose_it_left(run):
    t, q, s = run["t"], run["position"], run["phase"][:, 0]
    for lo, _ in PRESSES:
        k = np.searchsorted(t, lo)
        left = run["ex"].Pose(s[k + 2])  # the held exercise pose
        np.testing.assert_allclose(run["exercise"][k + 5], left, atol=1e-12)
        k_follow = np.flatnonzero((t > lo) & (run["mode"][:, 0] == SoftEmergencyStop.HAND_BACK))[0]
        np.testing.assert_allclose(q[k_follow], left, atol=2e-5)


def test_no_jump_in_command_velocity_or_acceleration(run):
    v, a, j = Differences(run["position"])
    assert np.max(np.abs(np.diff(v, axis=0))) < MAX_DV
    assert np.max(np.abs(j)) < MAX_JERK
    assert np.max(np.abs(a)) < 2.0  # m/s^2
    # the velocity output agrees with the motion (no hidden jump)
    np.testing.assert_allclose(run["velocity"][1:], v, atol=0.005)


def test_jerk_is_bounded_by_the_goal_filter():
    """Without the goal filter (alpha_g large, the goal jumps) the jerk at the press is far
    larger: the filter is what bounds it."""
    fast = Run(presses=((2.0, 6.0),), duration=12.0, params=SoftEmergencyStopParams(alpha_g=1e4))
    slow = Run(presses=((2.0, 6.0),), duration=12.0)
    jerk_fast = np.max(np.abs(Differences(fast["position"])[2]))
    jerk_slow = np.max(np.abs(Differences(slow["position"])[2]))
    assert jerk_slow < MAX_JERK < jerk_fast


def test_pressed_at_time_zero_and_never_released():
    out = Run(presses=((0.0, 1e9),), duration=8.0)
    q, s = out["position"], out["phase"][:, 0]
    np.testing.assert_allclose(q[0], out["ex"].Pose(0.0), atol=1e-12)  # starts at the first pose
    np.testing.assert_allclose(q[-1], out["rest"], atol=1e-6)  # and stays at rest
    assert np.all(s == 0.0) and np.all(out["mode"][1:, 0] == SoftEmergencyStop.TO_REST)
    v, _, j = Differences(q)
    assert np.max(np.abs(np.diff(v, axis=0))) < MAX_DV and np.max(np.abs(j)) < MAX_JERK


def test_release_before_rest_and_press_during_return():
    out = Run(presses=((2.0, 3.0), (4.0, 5.5)), duration=16.0)
    v, _, j = Differences(out["position"])
    assert np.max(np.abs(np.diff(v, axis=0))) < MAX_DV and np.max(np.abs(j)) < MAX_JERK
    assert out["mode"][-1, 0] == SoftEmergencyStop.FOLLOW


def test_non_finite_button_holds_and_is_counted():
    out = Run(presses=((3.0, 6.0),), bad_button=((1.0, 1.1), (4.0, 4.05)), duration=14.0)
    t, q, mode = out["t"], out["position"], out["mode"][:, 0]
    assert out["faults"] == 15
    bad = (t > 1.005) & (t < 1.1)
    assert np.all(mode[bad] == SoftEmergencyStop.FAULT)
    assert np.ptp(q[bad], axis=0).max() == 0.0  # the last command held
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(out["velocity"]))
    assert np.max(np.abs(q[-1] - out["exercise"][-2])) < 1e-12 and mode[-1] == SoftEmergencyStop.FOLLOW


def test_non_finite_command_holds_and_is_counted():
    out = Run(presses=((5.0, 7.0),), bad_command=((1.0, 1.2), (5.5, 5.6)), duration=16.0)
    t, q, mode = out["t"], out["position"], out["mode"][:, 0]
    assert out["faults"] == 30  # 20 held, 10 counted on the way to rest
    assert np.all(mode[(t > 1.005) & (t < 1.2)] == SoftEmergencyStop.FAULT)
    assert np.all(mode[(t > 5.5) & (t < 5.6)] == SoftEmergencyStop.TO_REST)
    assert np.all(np.isfinite(q))
    # recovery returns smoothly: after the hold, no jump in the command
    after = (t > 1.25) & (t < 5.0)
    v = np.diff(q[after], axis=0) / TS
    assert np.max(np.abs(np.diff(v, axis=0))) < MAX_DV
    assert mode[-1] == SoftEmergencyStop.FOLLOW


def test_with_phase_stopping_dmp():
    """The stop composes with PhaseStoppingDmp (fit on a sine): its relative velocity holds
    the DMP's phase while the button is pressed; epsilon (eq. 15) stays 0."""
    t = np.arange(0.0, 10.0 + TS / 2, TS)
    u = np.clip(np.minimum(t, t[-1] - t) / 2.0, 0.0, 1.0)
    fade = u**3 * (10 - 15 * u + 6 * u * u)  # quintic in and out: a demonstration from rest to rest
    q = np.stack(
        [0.06 * np.sin(2 * np.pi * t / 5) * fade, 0.04 * np.sin(2 * np.pi * t / 5 + 1) * fade], axis=1
    )
    dmp = PhaseStoppingDmp(fit_dmp(q, TS), PhaseStoppingDmpParams())

    builder = DiagramBuilder()
    builder.AddSystem(dmp)
    stop = builder.AddSystem(SoftEmergencyStop(np.zeros(2), initial_position=q[0]))
    button = builder.AddSystem(Button(((3.0, 6.0),)))
    zero = builder.AddSystem(ConstantVectorSource([0.0]))
    builder.Connect(button.get_output_port(), stop.GetInputPort("button"))
    builder.Connect(dmp.GetOutputPort("position"), stop.GetInputPort("exercise_position"))
    builder.Connect(stop.GetOutputPort("relative_velocity"), dmp.GetInputPort("relative_velocity"))
    builder.Connect(zero.get_output_port(), dmp.GetInputPort("error_norm"))
    log_q = LogVectorOutput(stop.GetOutputPort("position"), builder, TS)
    log_x = LogVectorOutput(dmp.GetOutputPort("phase"), builder, TS)
    sim = Simulator(builder.Build())
    sim.AdvanceTo(14.0)
    ctx = sim.get_context()
    tt = log_q.FindLog(ctx).sample_times()
    x = log_x.FindLog(ctx).data()[0]
    held = (tt > 3.02) & (tt < 6.0)
    assert np.ptp(x[held]) == 0.0
    assert x[-1] < x[np.flatnonzero(held)[-1]]  # resumed
    qc = log_q.FindLog(ctx).data().T
    v, _, j = Differences(qc)
    assert np.max(np.abs(np.diff(v, axis=0))) < MAX_DV and np.max(np.abs(j)) < MAX_JERK
    assert dmp.GetFaultCount(dmp.GetMyContextFromRoot(ctx)) == 0


def test_bad_parameters_and_sizes():
    with pytest.raises(ValueError, match="tau"):
        SoftEmergencyStopParams(tau=0.0)
    with pytest.raises(ValueError, match="time_step"):
        SoftEmergencyStopParams(time_step=0.5)
    with pytest.raises(ValueError, match="rest_position"):
        SoftEmergencyStop([0.0, math.nan])
    with pytest.raises(ValueError, match="initial_position"):
        SoftEmergencyStop([0.0, 0.0], initial_position=[0.0])
    stop = SoftEmergencyStop(np.zeros(3))
    ctx = stop.CreateDefaultContext()
    stop.SetRestPose(ctx, [0.1, 0.0, 0.0])
    np.testing.assert_array_equal(stop.GetRestPose(ctx), [0.1, 0.0, 0.0])
    assert stop.GetMode(ctx) == SoftEmergencyStop.FOLLOW and stop.GetFaultCount(ctx) == 0


def test_released_while_the_command_is_not_finite_waits_at_rest_for_a_finite_one():
    """The button released (t = 4) during a NaN exercise command (3.9-4.3 s): the stop keeps
    travelling to rest (counted) and returns only from the first finite command; the
    position never becomes non-finite."""
    out = Run(presses=((2.0, 4.0),), bad_command=((3.9, 4.3),), duration=14.0)
    t, q, mode = out["t"], out["position"], out["mode"][:, 0]
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(out["velocity"]))
    released_bad = (t > 4.005) & (t < 4.3)
    assert np.all(mode[released_bad] == SoftEmergencyStop.TO_REST)
    assert SoftEmergencyStop.BACK in mode[(t > 4.3) & (t < 4.4)]
    assert out["faults"] == 40  # every NaN sample counted, none held (mode 1 throughout)
    assert mode[-1] == SoftEmergencyStop.FOLLOW
