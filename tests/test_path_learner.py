"""PathTrajectoryLearner: paper 003's trajectory learning along the path (eqs. 21-24)."""

import math

import numpy as np
import pytest
from helpers import AddHman
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from rehab_drake.limbs.arm_path import AddHmanUser, HumanPathForceParams
from rehab_drake.systems.path_frame import CirclePath, PathFrame
from rehab_drake.systems.path_learner import (
    PAPER_003_DESIRED_FORCES,
    PathLearnerParams,
    PathTrajectoryLearner,
)

H, N = 1e-3, 1000  # the H-MAN's 1 kHz, samples per 1 s cycle
# The user 0.1 rad behind the robot on the circle and 1 cm off it: the tangential gap
# X_hd,t - X_od,t is about -1 cm + 1 cm sin(omega t).
USER = HumanPathForceParams(phase=-0.1, offset=(0.01, 0.0))
OUTPUTS = ("tangential_offset", "tangential_offset_rate", "force_error", "cycle_force_error_rms", "learning")


class QuasiStaticArm(LeafSystem):
    """The arm model's force, K_h (X_hd(t) - X) (HumanPathForce's law), on a robot that tracks
    its reference exactly: X = X_od + delta_t m."""

    def __init__(self, human: HumanPathForceParams):
        super().__init__()
        self._human = human
        self._K = np.array([human.stiffness_x, human.stiffness_y])
        self._offset = self.DeclareVectorInputPort("tangential_offset", 1)
        self._X_od = self.DeclareVectorInputPort("desired_position", 2)
        self._R = self.DeclareVectorInputPort("rotation", 4)
        self.DeclareVectorOutputPort("force", 2, self._calc)
        self.DeclareVectorOutputPort("position", 2, self._calc_position)

    def _position(self, context):
        return self._X_od.Eval(context) + self._offset.Eval(context)[0] * self._R.Eval(context)[:2]

    def _calc_position(self, context, output):
        output.SetFromVector(self._position(context))

    def _calc(self, context, output):
        output.SetFromVector(self._K * (self._human.path(context.get_time())[0] - self._position(context)))


class TimedForce(LeafSystem):
    """A tangential force f(t), open loop."""

    def __init__(self, f):
        super().__init__()
        self._f = f
        self.DeclareVectorOutputPort("force", 1, lambda c, o: o.SetAtIndex(0, f(c.get_time())))


def _log(builder, port, name, logs):
    logs[name] = builder.AddSystem(VectorLogSink(port.size(), H))
    builder.Connect(port, logs[name].get_input_port())


def _finish(builder, logs, learner, cycles, setup=None):
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    if setup is not None:
        setup(diagram, context)
    sim = Simulator(diagram, context)
    sim.AdvanceTo(cycles * N * H + H / 2)
    out = {name: log.FindLog(context).data().T for name, log in logs.items()}
    out["time"] = next(iter(logs.values())).FindLog(context).sample_times()
    return out, learner, learner.GetMyContextFromRoot(context), sim


def _quasi_static(params, cycles, human=USER, with_path=False):
    """The learner closing the loop through QuasiStaticArm on eq. 25's circle (world force and
    PathFrame's rotation in)."""
    b = DiagramBuilder()
    frame = b.AddSystem(PathFrame(CirclePath(cycles=cycles + 1)))
    learner = b.AddSystem(PathTrajectoryLearner(params, frame if with_path else None))
    arm = b.AddSystem(QuasiStaticArm(human))
    b.Connect(frame.GetOutputPort("desired_position"), arm.GetInputPort("desired_position"))
    b.Connect(frame.GetOutputPort("rotation"), arm.GetInputPort("rotation"))
    b.Connect(frame.GetOutputPort("rotation"), learner.GetInputPort("rotation"))
    b.Connect(learner.GetOutputPort("tangential_offset"), arm.GetInputPort("tangential_offset"))
    b.Connect(arm.GetOutputPort("force"), learner.GetInputPort("force"))
    zero = b.AddSystem(ConstantVectorSource(np.zeros(2)))
    for name in ("position", "velocity"):  # PathFrame's errors are not used here
        b.Connect(zero.get_output_port(), frame.GetInputPort(name))
    logs = {}
    for name in OUTPUTS + (("desired_state", "desired_acceleration") if with_path else ()):
        _log(b, learner.GetOutputPort(name), name, logs)
    _log(b, arm.GetOutputPort("position"), "position", logs)
    _log(b, frame.GetOutputPort("rotation"), "rotation", logs)
    return _finish(b, logs, learner, cycles)


def _cycle_rms(out, cycles):
    """The learner's RMS error of each completed cycle (its output, read mid next cycle)."""
    return np.array([out["cycle_force_error_rms"][(c + 1) * N + N // 2, 0] for c in range(cycles - 1)])


def test_one_update_by_hand():
    learner = PathTrajectoryLearner(PathLearnerParams(desired_force=-2.0))
    context = learner.CreateDefaultContext()
    memory = 0.01 * np.sin(2 * np.pi * np.arange(N) / N)
    learner.SetMemory(context, memory)
    k, f = 250, 1.5
    context.SetTime(k * H)
    learner.GetInputPort("tangential_force").FixValue(context, [f])
    update = learner.EvalUniquePeriodicDiscreteUpdate(context)
    new = update.get_vector(0).value()
    expected = memory.copy()
    expected[k] += 0.004 * (f - (-2.0))  # eq. 24 on the physical force: + phi (f_ht - f_hdt)
    np.testing.assert_allclose(new, expected, rtol=0, atol=1e-15)
    context.SetDiscreteState(update)
    out = {name: learner.GetOutputPort(name).Eval(context)[0] for name in OUTPUTS}
    assert out["tangential_offset"] == pytest.approx(memory[k + 1], abs=1e-15)  # for sample k + 1
    assert out["tangential_offset_rate"] == pytest.approx((memory[k + 2] - memory[k + 1]) / H, rel=1e-9)
    assert out["force_error"] == pytest.approx(3.5) and out["learning"] == 1.0
    # The printed form updates the other way.
    printed = PathTrajectoryLearner(PathLearnerParams(desired_force=-2.0, sign_as_printed=True))
    c2 = printed.CreateDefaultContext()
    c2.SetTime(k * H)
    printed.GetInputPort("tangential_force").FixValue(c2, [f])
    assert printed.EvalUniquePeriodicDiscreteUpdate(c2).get_vector(0).GetAtIndex(k) == pytest.approx(-0.014)
    # The world force is projected on the tangent, from rotation or else from the path.
    for with_rotation in (True, False):
        system = PathTrajectoryLearner(PathLearnerParams(), path=CirclePath(cycles=2))
        c3 = system.CreateDefaultContext()
        c3.SetTime(k * H)  # a quarter cycle: m = (1, 0) on eq. 25's circle
        system.GetInputPort("force").FixValue(c3, [2.0, 5.0])
        if with_rotation:
            system.GetInputPort("rotation").FixValue(c3, [0.6, 0.8, -0.8, 0.6])
        got = system.EvalUniquePeriodicDiscreteUpdate(c3).get_vector(0).GetAtIndex(k)
        assert got == pytest.approx(0.004 * ((0.6 * 2 + 0.8 * 5) if with_rotation else 2.0), rel=1e-9)
    assert PAPER_003_DESIRED_FORCES == {"zero": 0.0, "assistive": -2.0, "resistive": 3.0}


@pytest.mark.parametrize(
    "stiffness, mode",
    [(200.0, "zero"), (200.0, "assistive"), (200.0, "resistive"), (100.0, "assistive"), (400.0, "resistive")],
)
def test_converges_by_one_minus_phi_k_per_cycle_on_the_quasi_static_arm(stiffness, mode):
    """With the arm's force K_h (X_hd - X) and perfect tracking, each sample's error falls by
    1 - phi K_h per cycle (0.2 for the arm model's default 200 N/m)."""
    f_d = PAPER_003_DESIRED_FORCES[mode]
    params = PathLearnerParams(desired_force=f_d, wrap_fade=0.0)  # eq. 24 alone, at every sample
    human = HumanPathForceParams(stiffness_x=stiffness, stiffness_y=stiffness, phase=-0.1, offset=(0.01, 0.0))
    cycles = 8 if stiffness == 200.0 else 10  # |factor| 0.2 or 0.6
    out, learner, context, _ = _quasi_static(params, cycles, human)
    rms = _cycle_rms(out, cycles)
    predicted = params.cycle_factor(stiffness)
    assert predicted == pytest.approx(1 - 0.004 * stiffness)
    big = rms[:-1] > 1e-9
    np.testing.assert_allclose(rms[1:][big] / rms[:-1][big], abs(predicted), rtol=1e-6)
    # N; measured at the last cycle: 2e-4 N for 200 N/m, 0.04-0.13 N for 100 and 400 N/m
    assert rms[0] > 1.0 and rms[-1] < 0.2
    # The fixed point: the robot ahead of the user by -f_hdt / K_h along the tangent.
    last = slice((cycles - 1) * N + 1, cycles * N)
    X, m = out["position"][last], out["rotation"][last, :2]
    X_hd = np.array([human.path(t)[0] for t in out["time"][last]])
    lead = np.einsum("ij,ij->i", X - X_hd, m)
    np.testing.assert_allclose(lead, -f_d / stiffness, atol=0.2 / stiffness)
    assert learner.IsLearning(context) and learner.GetStopCount(context) == 0
    assert learner.GetFaultCount(context) == 0 and learner.GetClipCount(context) == 0


def test_desired_state_is_the_path_moved_by_the_offset_with_its_derivative():
    out, learner, context, _ = _quasi_static(PathLearnerParams(desired_force=-2.0), 2, with_path=True)
    frame = learner.path_frame
    X_d, V_d = out["desired_state"][1:, :2], out["desired_state"][1:, 2:]
    t, delta = out["time"][1:], out["tangential_offset"][1:, 0]
    X_od = np.array([frame.CalcFrame(s)[0] for s in t])
    m = np.array([frame.CalcFrame(s)[2][0] for s in t])
    np.testing.assert_allclose(X_d, X_od + delta[:, None] * m, atol=1e-12)
    # Xdot_d against the derivative of X_d (central differences), away from the cycle wrap.
    inner = (np.abs(t[1:-1] - 1.0) > 2.5 * H) & (t[1:-1] > 2.5 * H)
    dX = (X_d[2:] - X_d[:-2]) / (2 * H)
    np.testing.assert_allclose(V_d[1:-1][inner], dX[inner], atol=2e-3)  # m/s; A omega = 0.63
    # Xdd_d (eq. 14's feed-forward) against the second difference of X_d, the wrap included
    A_d = out["desired_acceleration"][1:]
    ddX = (X_d[2:] - 2 * X_d[1:-1] + X_d[:-2]) / H**2
    assert np.abs(A_d).max() > 3.0  # m/s^2: A omega^2 = 3.9 on the circle
    np.testing.assert_allclose(A_d[1:-1][t[1:-1] > 2.5 * H], ddX[t[1:-1] > 2.5 * H], atol=0.02)


def test_the_reference_joins_each_new_cycle_without_a_step():
    """At a wrap the new cycle's memory starts where the last cycle's ended only once the
    learning has converged; wrap_fade joins them (and the path at the start) smoothly, and
    the learning converges as fast."""

    def run(fade):
        params = PathLearnerParams(desired_force=0.0, wrap_fade=fade)
        out, learner, context, _ = _quasi_static(params, 6)
        return out["tangential_offset"][:, 0], _cycle_rms(out, 6), out["time"]

    raw, rms_raw, t = run(0.0)
    faded, rms_faded, _ = run(0.1)
    # eq. 24 alone: the first wrap steps by phi (f_ht(0) - f_hdt), phi 2 N = 8 mm
    step = np.abs(np.diff(raw))
    assert step.max() > 5e-3 and abs(t[1:][np.argmax(step)] - 1.0) < 1.5 * H
    # faded: no step larger than the memory's own slope (0.06 mm per sample, measured)
    assert np.abs(np.diff(faded)).max() < 2e-4
    # the fade costs nothing in convergence (measured RMS 2.5 -> 4e-4 N in 5 cycles)
    assert rms_faded[-1] < 5e-3 and np.all(np.diff(rms_faded) < 0)
    assert rms_faded[-1] < 3 * rms_raw[-1] + 1e-3


def test_arm_model_on_the_hman_plant_converges_with_the_physical_sign_and_the_printed_one_stops():
    """The arm model itself (HumanPathForce on the H-MAN plant under its PD, K_p = 300 N/m,
    K_d = 100 N s/m, tracking the learner's desired_state)."""

    def run(sign_as_printed, cycles=4):
        b = DiagramBuilder()
        plant, model = AddHman(b)
        params = PathLearnerParams(desired_force=-2.0, sign_as_printed=sign_as_printed)
        learner = b.AddSystem(PathTrajectoryLearner(params, path=CirclePath(cycles=cycles + 1)))
        human, _ = AddHmanUser(b, plant, model, USER, disturbance=None)
        b.Connect(learner.GetOutputPort("desired_state"), plant.get_desired_state_input_port(model))
        b.Connect(human.GetOutputPort("force"), learner.GetInputPort("force"))
        logs = {}
        _log(b, learner.GetOutputPort("cycle_force_error_rms"), "cycle_force_error_rms", logs)
        out, learner, context, _ = _finish(b, logs, learner, cycles)
        return _cycle_rms(out, cycles), learner, context

    rms, learner, context = run(False)
    # measured: 2.54, 0.81, 0.21 N (factors 0.32, 0.26; quasi-static 0.2)
    assert np.all(rms[1:] / rms[:-1] < 0.4) and rms[-1] < 0.3
    assert learner.IsLearning(context)
    rms, learner, context = run(True)
    # measured: 2.54, 4.20, 7.10 N (x1.66, x1.69; quasi-static 1 + phi K_h = 1.8): stopped
    assert np.all(rms[1:3] / rms[:2] > 1.5)
    assert not learner.IsLearning(context) and learner.GetStopCount(context) == 1
    assert "cycle 3" in learner.GetStopMessage(context)


@pytest.mark.parametrize(
    "params, factor",
    [
        (PathLearnerParams(sign_as_printed=True, max_offset=0.2, wrap_fade=0.0), 1.8),  # as printed
        (PathLearnerParams(phi=0.015, max_offset=0.2, wrap_fade=0.0), -2.0),  # phi K_h = 3 > 2
    ],
)
def test_divergence_is_detected_stopped_and_the_least_error_memory_restored(params, factor, caplog):
    cycles = 6
    with caplog.at_level("WARNING"):
        out, learner, context, sim = _quasi_static(params, cycles)
    assert params.cycle_factor(200.0) == pytest.approx(factor)
    rms = _cycle_rms(out, cycles)
    # measured: x1.80 (x2.0) per cycle until the stop, then the first cycle's error again
    assert rms[1] / rms[0] == pytest.approx(abs(factor), rel=0.01)
    assert not learner.IsLearning(context) and learner.GetStopCount(context) == 1
    message = learner.GetStopMessage(context)
    assert (
        "learning stopped at the end of cycle 3" in message
        and "Lower phi or check the force's sign" in message
    )
    assert message in caplog.text
    learning = out["learning"][:, 0]
    assert np.all(learning[out["time"] < 3.0] == 1.0) and np.all(learning[out["time"] > 3.0 + 2 * H] == 0.0)
    offset, t = out["tangential_offset"][:, 0], out["time"]
    assert np.abs(offset).max() <= params.max_offset
    # The restoring cycle blends from the memory as it stopped (|offset| up to 9 cm) to the
    # first cycle's (0) with no jump (steps of 0.6 mm: the memory's own slope), unlike the
    # updates at each wrap while it diverged (measured 2.6 cm at t = 2 s for eq. 24 as printed).
    restoring = (t > 3.0 - H / 2) & (t < 4.0 + H / 2)
    assert np.abs(offset[restoring]).max() > 0.02
    assert np.abs(np.diff(offset[restoring])).max() < 1e-3  # m per step
    wrap = np.flatnonzero(np.abs(t - 2.0) < H / 2)[0]
    assert abs(offset[wrap] - offset[wrap - 1]) > 0.01
    np.testing.assert_allclose(rms[4], rms[0], rtol=1e-3)  # cycle 5 follows cycle 1's memory
    assert not learner.IsRestoring(context)
    np.testing.assert_array_equal(learner.GetMemory(context), np.zeros(N))  # cycle 1 had none
    learner.ResumeLearning(context)
    assert learner.IsLearning(context) and learner.GetStopMessage(context) == ""


def test_the_memory_restored_is_the_least_error_one_even_when_it_came_later(caplog):
    """On divergence, "restore" returns to the memory that gave the least RMS error so far,
    recorded cycle by cycle (not the first cycle's): an open-loop tangential force of RMS 1.0,
    0.6, 1.0, 2.0 N in cycles 1-4 (eq. 24, wrap_fade = 0, learning each sample by
    phi (f_ht - f_hdt)) has its least error in cycle 2, then grows by more than 1.2 twice:
    the learning stops at the end of cycle 4, and the memory restored and kept is cycle 2's,
    the one cycle 1 left (phi 1.0 N everywhere), not the first cycle's (zeros) or the last's."""
    levels = (1.0, 0.6, 1.0, 2.0, 5.0)  # N, cycles 1-5 (and 5.0 N after)

    def force(t):
        return levels[min(int(round(t / H)) // N, len(levels) - 1)]

    b = DiagramBuilder()
    learner = b.AddSystem(PathTrajectoryLearner(PathLearnerParams(wrap_fade=0.0)))
    source = b.AddSystem(TimedForce(force))
    b.Connect(source.get_output_port(), learner.GetInputPort("tangential_force"))
    logs = {}
    _log(b, learner.GetOutputPort("learning"), "learning", logs)
    with caplog.at_level("WARNING"):
        out, learner, context, _ = _finish(b, logs, learner, 5)
    assert not learner.IsLearning(context) and learner.GetStopCount(context) == 1
    message = learner.GetStopMessage(context)
    assert "learning stopped at the end of cycle 4" in message
    assert "memory of least error (RMS 0.6 N)" in message and message in caplog.text
    assert not learner.IsRestoring(context)  # the restoring cycle (cycle 5) is over
    np.testing.assert_allclose(learner.GetMemory(context), np.full(N, 0.004 * 1.0), rtol=1e-12)


def test_resume_waits_for_the_restoring_cycle():
    out, learner, context, sim = _quasi_static(PathLearnerParams(sign_as_printed=True), 3)
    assert learner.IsRestoring(context) and not learner.IsLearning(context)
    with pytest.raises(RuntimeError, match="wait for its end"):
        learner.ResumeLearning(context)
    sim.AdvanceTo(4.0 + H)
    assert not learner.IsRestoring(context)
    learner.ResumeLearning(context)
    assert learner.IsLearning(context) and learner.GetStopCount(context) == 1


def test_freeze_keeps_the_memory_as_it_stopped():
    params = PathLearnerParams(sign_as_printed=True, on_divergence="freeze", max_offset=0.2, wrap_fade=0.0)
    out, learner, context, _ = _quasi_static(params, 5)
    assert not learner.IsLearning(context) and not learner.IsRestoring(context)
    offset = out["tangential_offset"][:, 0]
    np.testing.assert_array_equal(offset[3 * N + 1 : 4 * N + 1], offset[4 * N + 1 : 5 * N + 1])  # replayed
    assert "replays the memory as it stopped" in learner.GetStopMessage(context)


def test_max_offset_clips_and_counts():
    params = PathLearnerParams(desired_force=PAPER_003_DESIRED_FORCES["resistive"], max_offset=0.01)
    out, learner, context, _ = _quasi_static(params, 4)  # the fixed point needs about -2.5 cm
    assert learner.GetClipCount(context) > 0
    assert np.abs(out["tangential_offset"]).max() == pytest.approx(0.01)
    assert np.abs(learner.GetMemory(context)).max() <= 0.01
    assert learner.IsLearning(context)  # a clipped error stays bounded: no divergence


def test_nan_force_holds_the_memory_and_is_counted():
    def force(t):
        return math.nan if 1.2 <= t < 1.3 - H / 2 else 1.0

    b = DiagramBuilder()
    learner = b.AddSystem(PathTrajectoryLearner(PathLearnerParams(wrap_fade=0.0)))
    source = b.AddSystem(TimedForce(force))
    b.Connect(source.get_output_port(), learner.GetInputPort("tangential_force"))
    logs = {}
    for name in OUTPUTS:
        _log(b, learner.GetOutputPort(name), name, logs)
    out, learner, context, _ = _finish(b, logs, learner, 2)
    assert learner.GetFaultCount(context) == 100
    memory = learner.GetMemory(context)
    expected = np.full(N, 2 * 0.004)
    expected[200:300] = 0.004  # the NaN samples of cycle 2 left the memory as cycle 1 did
    expected[0] += 0.004  # the sample at t = 2 s (cycle 3's first)
    np.testing.assert_allclose(memory, expected, rtol=1e-12)
    assert np.all(np.isfinite(out["tangential_offset"])) and np.all(
        np.isfinite(out["tangential_offset_rate"])
    )
    assert out["cycle_force_error_rms"][-1, 0] == pytest.approx(1.0)  # over the finite samples
    assert np.isnan(out["force_error"][(out["time"] > 1.21) & (out["time"] < 1.29)]).all()


def test_lowpass_keeps_the_cycle_harmonics_asked_for():
    b = DiagramBuilder()
    learner = b.AddSystem(PathTrajectoryLearner(PathLearnerParams(lowpass_harmonics=2, wrap_fade=0.0)))
    source = b.AddSystem(
        TimedForce(lambda t: 1.0 + math.sin(2 * math.pi * t) + math.sin(2 * math.pi * 7 * t))
    )
    b.Connect(source.get_output_port(), learner.GetInputPort("tangential_force"))
    logs = {}
    _log(b, learner.GetOutputPort("cycle"), "cycle", logs)
    _, learner, context, _ = _finish(b, logs, learner, 1)
    expected = 0.004 * (1 + np.sin(2 * np.pi * np.arange(N) / N))  # harmonics 0 and 1; not 7
    expected[0] += 0.004  # the sample at t = 1 s, after the filter
    np.testing.assert_allclose(learner.GetMemory(context), expected, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(period=1.0005), "period must be a whole number of time_step"),
        (dict(period=0.002), "period must hold between 4"),
        (dict(phi=0.0), "phi"),
        (dict(phi=-0.004), "phi"),
        (dict(phi=float("nan")), "phi"),
        (dict(period=0.0), "period"),
        (dict(time_step=0.0), "time_step"),
        (dict(desired_force=float("inf")), "desired_force"),
        (dict(max_offset=0.0), "max_offset"),
        (dict(divergence_factor=1.0), "divergence_factor"),
        (dict(divergence_cycles=0), "divergence_cycles"),
        (dict(divergence_min_force=-1.0), "divergence_min_force"),
        (dict(on_divergence="ignore"), "on_divergence"),
        (dict(lowpass_harmonics=501), "lowpass_harmonics"),
        (dict(sign_as_printed="yes"), "sign_as_printed"),
        (dict(path_tolerance=0.0), "path_tolerance"),
    ],
)
def test_bad_params_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        PathLearnerParams(**kwargs)


def test_a_period_that_does_not_match_the_path_is_refused():
    with pytest.raises(
        ValueError, match=r"period = 0.9 s does not match the path.*returns to its start after 1 s"
    ):
        PathTrajectoryLearner(PathLearnerParams(period=0.9), path=CirclePath(cycles=3))
    with pytest.raises(ValueError, match="longer than the path"):
        PathTrajectoryLearner(PathLearnerParams(period=2.0), path=CirclePath(cycles=1))
    PathTrajectoryLearner(PathLearnerParams(period=2.0), path=CirclePath(cycles=4))  # two laps a cycle
    with pytest.raises(ValueError, match="params must be a PathLearnerParams"):
        PathTrajectoryLearner(dict(phi=0.004))
    with pytest.raises(ValueError, match="path must be a PathFrame or a pydrake Trajectory"):
        PathTrajectoryLearner(PathLearnerParams(), path=np.zeros((2, 10)))
    learner = PathTrajectoryLearner()
    with pytest.raises(ValueError, match="within max_offset"):
        learner.SetMemory(learner.CreateDefaultContext(), np.full(N, 0.06))


def test_missing_or_ambiguous_force_inputs_stop_the_run():
    learner = PathTrajectoryLearner()
    context = learner.CreateDefaultContext()
    with pytest.raises(RuntimeError, match="no force input"):
        learner.EvalUniquePeriodicDiscreteUpdate(context)
    learner.GetInputPort("force").FixValue(context, BasicVector([1.0, 0.0]))
    with pytest.raises(RuntimeError, match="neither rotation nor a path"):
        learner.EvalUniquePeriodicDiscreteUpdate(context)
    learner.GetInputPort("tangential_force").FixValue(context, [1.0])
    with pytest.raises(RuntimeError, match="both tangential_force and force"):
        learner.EvalUniquePeriodicDiscreteUpdate(context)
    learner = PathTrajectoryLearner()
    context = learner.CreateDefaultContext()
    learner.GetInputPort("force").FixValue(context, [1.0, 0.0])
    learner.GetInputPort("rotation").FixValue(context, [math.nan, 0.0, 0.0, 1.0])
    update = learner.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(update)
    assert learner.GetFaultCount(context) == 1 and np.all(learner.GetMemory(context) == 0.0)
