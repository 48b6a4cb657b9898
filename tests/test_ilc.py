"""IlcOffsetMemory: paper 001's admittance feedback and offset learning (eqs. 14, 17-19)."""

import dataclasses as dc

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.learning import fit_dmp
from rehab_drake.systems import IlcOffsetMemory, IlcOffsetParams, PhaseStoppingDmp, PhaseStoppingDmpParams

TS = 0.01
DURATION = 4.0  # s, one repetition
STIFFNESS = 500.0  # N/m: the heave stiffness of the foot model (knee support), measured
AMPLITUDE = 0.05  # m: a 25 N peak against STIFFNESS


def _bump_dmp():
    t = np.arange(0.0, DURATION + TS / 2, TS)
    return fit_dmp((AMPLITUDE * np.sin(np.pi * t / DURATION) ** 2)[:, None], TS, n_basis=40)


def _run(params, repetitions=8, alpha_px=0.0, nu=None):
    """A DMP's bump against an ideal robot and a spring, F = k q_c (one step behind): the
    error e = F_d - F = -k q_c of eq. 14 with F_d = 0 and G = 1 in eq. 20."""
    b = DiagramBuilder()
    dmp = b.AddSystem(
        PhaseStoppingDmp(_bump_dmp(), PhaseStoppingDmpParams(alpha_px=alpha_px, repetitions=repetitions))
    )
    ilc = b.AddSystem(IlcOffsetMemory(params))
    spring = b.AddSystem(MatrixGain(np.array([[-STIFFNESS]])))
    b.Connect(dmp.GetOutputPort("phase"), ilc.GetInputPort("phase"))
    b.Connect(dmp.GetOutputPort("position"), ilc.GetInputPort("reference_position"))
    b.Connect(ilc.GetOutputPort("commanded_position"), spring.get_input_port())
    b.Connect(spring.get_output_port(), ilc.GetInputPort("force_error"))
    b.Connect(ilc.GetOutputPort("error_norm"), dmp.GetInputPort("error_norm"))
    if nu is not None:
        source = b.AddSystem(nu)
        b.Connect(source.get_output_port(), ilc.GetInputPort("relative_velocity"))
    logs = {}
    for name, port in (
        ("phase", dmp.GetOutputPort("phase")),
        ("q_c", ilc.GetOutputPort("commanded_position")),
        ("q_dmp", dmp.GetOutputPort("position")),
        ("offset", ilc.GetOutputPort("offset")),
        ("rep", ilc.GetOutputPort("repetition")),
        ("eps", ilc.GetOutputPort("error_norm")),
    ):
        logs[name] = b.AddSystem(VectorLogSink(port.size(), TS))
        b.Connect(port, logs[name].get_input_port())
    diagram = b.Build()
    sim = Simulator(diagram)
    root = sim.get_mutable_context()
    dmp_context = dmp.GetMyContextFromRoot(root)
    while not dmp.IsFinished(dmp_context) and root.get_time() < 60 * repetitions:
        sim.AdvanceTo(root.get_time() + DURATION)
    sim.AdvanceTo(root.get_time() + 2 * TS)  # the last boundary reaches the memory
    out = {k: v.FindLog(root).data().T for k, v in logs.items()}
    out["time"] = logs["phase"].FindLog(root).sample_times()
    return out, ilc, ilc.GetMyContextFromRoot(root)


def _peaks(out, stiffness=STIFFNESS):
    reps = out["rep"][:, 0]
    return np.array([stiffness * out["q_c"][reps == r, 0].max() for r in range(int(reps.max()) + 1)])


def test_force_falls_by_eq_25_each_repetition_until_under_the_threshold():
    gain = 1e-4  # K_s K = 0.05
    params = IlcOffsetParams(gain=(gain,), threshold=(13.0,), max_correction=(0.05,))
    out, ilc, context = _run(params, repetitions=20)
    peaks = _peaks(out)
    assert peaks.size == 20
    # eq. 25 with G = 1: E_l / E_{l-1} = 1 / (1 + K_s K), measured while above the threshold
    above = np.flatnonzero(peaks > 13.0)
    ratios = peaks[above[1:]] / peaks[above[1:] - 1]
    np.testing.assert_allclose(ratios, 1.0 / (1.0 + STIFFNESS * gain), rtol=0.01)
    # the first repetition passes the threshold; once a whole repetition is under, it stays
    first_under = int(np.flatnonzero(peaks <= 13.0)[0])
    assert 1 <= first_under < 20 and np.all(peaks[first_under:] <= 13.0)
    np.testing.assert_allclose(peaks[first_under:], peaks[first_under], rtol=1e-6)  # kept
    # the offset grows downward while adapting; the trajectory keeps its shape (scaled)
    reps = out["rep"][:, 0]
    last = reps == reps.max()
    q_c, phase = out["q_c"][last, 0], out["phase"][last, 0]
    reference = AMPLITUDE * np.sin(np.pi * np.clip(np.log(phase) / -2.0, 0, 1)) ** 2
    scale = q_c.max() / reference.max()
    assert np.max(np.abs(q_c - scale * reference)) < 0.02 * q_c.max()
    assert ilc.GetFaultCount(context) == 0 and ilc.GetClipCount(context) == 0


def test_phase_stops_by_the_excess_and_the_offset_is_duration_free():
    params = IlcOffsetParams(gain=(1e-4,), threshold=(13.0,), max_correction=(0.05,))
    plain, ilc, c1 = _run(params, repetitions=3, alpha_px=0.0)
    slowed, _, c2 = _run(params, repetitions=3, alpha_px=1.0)
    dur = [np.ptp(o["time"][o["rep"][:, 0] == 0]) for o in (plain, slowed)]
    assert dur[1] > dur[0] + 1.0  # the phase stopping made the first repetition longer
    # epsilon is the excess over the threshold, zero below it
    force = STIFFNESS * plain["q_c"][:, 0]
    np.testing.assert_allclose(plain["eps"][1:, 0], np.maximum(force[:-1] - 13.0, 0.0), atol=1e-9)
    # the learned offsets agree over the phase however long the repetition took
    w1, w2 = ilc.GetWeights(c1), ilc.GetWeights(c2)
    x = np.exp(-2.0 * np.linspace(0, 1, 200))
    d = np.abs(ilc.EvalOffset(w1, x) - ilc.EvalOffset(w2, x)).max()
    assert d < 0.03 * np.abs(ilc.EvalOffset(w1, x)).max(), d


def test_range_restoring_removes_the_offset_step_by_step():
    params = IlcOffsetParams(
        gain=(1e-4,), threshold=(23.0,), max_correction=(0.05,), hold_repetitions=2, restore_steps=2
    )
    out, ilc, context = _run(params, repetitions=8)
    peaks = _peaks(out)
    # rep 0 passes 23 N (25 N / 1.05 = 23.8 N) and learns; reps 1-2 hold it under 23 N;
    # then half of it is removed, rep 3 passes 23 N again and the memory learns again
    offsets = [np.abs(out["offset"][out["rep"][:, 0] == r, 0]).max() for r in range(8)]
    assert peaks[0] > 23.0 and np.all(peaks[1:3] <= 23.0)
    assert offsets[0] == 0.0 and offsets[1] > 0.0
    np.testing.assert_allclose(offsets[1:3], offsets[1], rtol=1e-9)
    np.testing.assert_allclose(offsets[3], 0.5 * offsets[1], rtol=1e-9)
    assert peaks[3] > 23.0 and offsets[4] > offsets[3]


def test_nan_force_holds_the_command_and_counts():
    params = IlcOffsetParams(gain=(1e-4,), threshold=(13.0,), max_correction=(0.05,))
    b = DiagramBuilder()
    ilc = b.AddSystem(IlcOffsetMemory(params))
    force = PiecewisePolynomial.ZeroOrderHold([0.0, 0.045, 1.0], np.array([[-5.0, np.nan, np.nan]]))
    for port, source in (
        ("phase", ConstantVectorSource([0.9])),
        ("reference_position", ConstantVectorSource([0.02])),
        ("force_error", TrajectorySource(force)),
    ):
        b.Connect(b.AddSystem(source).get_output_port(), ilc.GetInputPort(port))
    sim = Simulator(b.Build())
    context = ilc.GetMyContextFromRoot(sim.get_context())
    sim.AdvanceTo(0.035)
    good = ilc.GetOutputPort("commanded_position").Eval(context).copy()
    np.testing.assert_allclose(good, [0.02 - 5e-4])  # eq. 14: q_DMP + K e_q
    sim.AdvanceTo(0.085)  # five samples with a NaN force
    np.testing.assert_array_equal(ilc.GetOutputPort("commanded_position").Eval(context), good)
    assert ilc.GetOutputPort("error_norm").Eval(context)[0] == np.inf  # holds the DMP
    assert ilc.GetFaultCount(context) == 4


def test_threshold_below_the_resting_force_is_a_clear_error():
    params = IlcOffsetParams(gain=(1e-4,), threshold=(2.0,), max_correction=(0.05,))
    with pytest.raises(RuntimeError, match=r"threshold\[0\] = 2.0 is below the force error at rest"):
        b = DiagramBuilder()
        ilc = b.AddSystem(IlcOffsetMemory(params))
        for port, value in (("phase", [1.0]), ("reference_position", [0.0]), ("force_error", [-3.0])):
            source = b.AddSystem(ConstantVectorSource(value))
            b.Connect(source.get_output_port(), ilc.GetInputPort(port))
        Simulator(b.Build()).AdvanceTo(0.05)


def test_suspended_while_the_exercise_is_held_and_clipped_to_its_bound():
    params = IlcOffsetParams(gain=(1e-4,), threshold=(13.0,), max_correction=(0.05,))
    held, ilc, context = _run(params, repetitions=1, nu=ConstantVectorSource([0.0]))
    # suspended before its first active sample, the memory holds its initial command and
    # learns nothing (the diagram's settle time); once started, see the e-stop experiment
    np.testing.assert_array_equal(held["q_c"], 0.0)
    assert held["rep"].max() == 0 and np.all(ilc.GetWeights(context) == 0.0)
    tight = dc.replace(params, max_correction=(1e-4,))
    out, ilc, context = _run(tight, repetitions=2)
    assert ilc.GetClipCount(context) > 0
    correction = out["q_c"][1:, 0] - out["q_dmp"][:-1, 0]  # the command is one step behind
    assert np.abs(correction).max() <= 1e-4 * (1 + 1e-9) and np.abs(correction).max() > 0.9e-4


def test_correction_is_clipped_to_both_bounds_with_their_signs():
    """Eq. 14's correction phi + K e_q is clipped to [-max_correction, +max_correction]: a force
    error pulling down past the bound commands q_DMP - max_correction (not + max_correction),
    one pushing up q_DMP + max_correction, one inside the bounds passes unchanged; the two
    clipped cases are counted."""
    params = IlcOffsetParams(gain=(1e-2,), threshold=(13.0,), max_correction=(0.05,))
    ilc = IlcOffsetMemory(params)
    sim = Simulator(ilc)
    context = sim.get_mutable_context()
    ilc.GetInputPort("phase").FixValue(context, [0.9])
    ilc.GetInputPort("reference_position").FixValue(context, [0.02])
    commands = []
    for k, e_q in enumerate((-10.0, 10.0, -3.0)):  # K e_q = -0.1, +0.1, -0.03 (under 13 N)
        ilc.GetInputPort("force_error").FixValue(context, [e_q])
        sim.AdvanceTo((k + 1) * TS - TS / 2)  # one update, at t = k TS
        commands.append(ilc.GetOutputPort("commanded_position").Eval(context)[0])
    np.testing.assert_allclose(commands, [0.02 - 0.05, 0.02 + 0.05, 0.02 - 0.03], rtol=0, atol=1e-15)
    assert ilc.GetClipCount(context) == 2 and ilc.GetFaultCount(context) == 0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(gain=(1e-4, 1e-4)), "one entry per degree of freedom"),
        (dict(gain=(-1e-4,), threshold=(1.0,), max_correction=(1.0,)), r"gain\[0\]"),
        (dict(gain=(1e-4,), threshold=(0.0,), max_correction=(1.0,)), r"threshold\[0\]"),
        (dict(gain=(1e-4,), threshold=(1.0,), max_correction=(1.0,), n_basis=1), "n_basis"),
        (
            dict(gain=(1e-4,), threshold=(1.0,), max_correction=(1.0,), hold_repetitions=-1),
            "hold_repetitions",
        ),
        (dict(gain=(1e-4,), threshold=(1.0,), max_correction=(1.0,), restore_steps=0), "restore_steps"),
        (dict(gain=(np.nan,), threshold=(1.0,), max_correction=(1.0,)), r"gain\[0\]"),
    ],
)
def test_bad_params_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        IlcOffsetParams(**kwargs)
