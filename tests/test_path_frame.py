"""PathFrame: paper 003's path frame (eqs. 5-9) and the circle of eq. 25 as a trajectory."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, TrajectorySource, VectorLogSink
from pydrake.trajectories import FunctionHandleTrajectory, PiecewisePolynomial

from rehab_drake.systems.path_frame import CirclePath, PathFrame, PathFrameParams

A, OMEGA = 0.1, 2 * math.pi
OUTPUTS = (
    "desired_position",
    "desired_velocity",
    "rotation",
    "task_error",
    "task_error_rate",
    "contouring_error",
)


def _circle(t):
    return np.vstack([A * (1 - np.cos(OMEGA * t)), A * np.sin(OMEGA * t)])


def _spline(f, t_end, n=2001):
    """A C2 spline through f(t) (2, N) with end slopes by central differences."""
    t = np.linspace(0.0, t_end, n)
    h = 1e-6
    ends = [(f(np.array([s + h])) - f(np.array([s - h]))) / (2 * h) for s in (t[0], t[-1])]
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(t, f(t), ends[0], ends[1])


def _figure_eight(t):  # lemniscate of Gerono: inflections at the crossing, 4 s a loop pair
    s = 2 * math.pi * t / 4.0
    return np.vstack([0.1 * np.sin(s), 0.05 * np.sin(2 * s)])


def _ellipse(t):
    s = 2 * math.pi * t / 2.0
    return np.vstack([0.15 * np.cos(s), 0.05 * np.sin(s)])


def _eval(frame, t, position=(0.0, 0.0), velocity=(0.0, 0.0), path_time=None, path_rate=None):
    context = frame.CreateDefaultContext()
    context.SetTime(t)
    frame.GetInputPort("position").FixValue(context, np.asarray(position, float))
    frame.GetInputPort("velocity").FixValue(context, np.asarray(velocity, float))
    if path_time is not None:
        frame.GetInputPort("path_time").FixValue(context, [path_time])
    if path_rate is not None:
        frame.GetInputPort("path_rate").FixValue(context, [path_rate])
    return {name: frame.GetOutputPort(name).Eval(context).copy() for name in OUTPUTS}


def test_circle_path_represents_eq_25():
    path = CirclePath()
    assert (path.start_time(), path.end_time(), path.rows()) == (0.0, 20.0, 2)
    t = np.linspace(0.0, 20.0, 200_011)
    assert np.abs(path.vector_values(t) - _circle(t)).max() < 1e-9  # measured 2.5e-10 m
    v = A * OMEGA * np.vstack([np.sin(OMEGA * t), np.cos(OMEGA * t)])
    assert np.abs(path.MakeDerivative(1).vector_values(t) - v).max() < 1e-6  # measured 1.6e-7 m/s
    a = A * OMEGA**2 * np.vstack([np.cos(OMEGA * t), -np.sin(OMEGA * t)])
    assert np.abs(path.MakeDerivative(2).vector_values(t) - a).max() < 1e-3  # measured 3.3e-4 m/s^2
    with pytest.raises(ValueError, match="cycles"):
        CirclePath(cycles=0)
    with pytest.raises(ValueError, match="A must be"):
        CirclePath(A=-0.1)


def test_frame_on_the_circle_is_a_rotation_and_n_points_out_of_the_clockwise_circle():
    frame = PathFrame(CirclePath(cycles=2))
    for t in np.linspace(0.0, 2.0, 37):
        R = _eval(frame, t)["rotation"].reshape(2, 2)
        np.testing.assert_allclose(R @ R.T, np.eye(2), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
        m, n = R
        X_od, V, _, w = frame.CalcFrame(t)
        np.testing.assert_allclose(m, V / np.linalg.norm(V), atol=1e-12)
        assert w == pytest.approx(-OMEGA, rel=1e-3)  # clockwise
        # eq. 5's n = m_dot / |m_dot| (by central differences) is the right normal here
        h = 1e-4
        dm = (frame.CalcFrame(t + h)[2][0] - frame.CalcFrame(t - h)[2][0]) / (2 * h)
        if 0 < t < 2:
            np.testing.assert_allclose(n, -dm / np.linalg.norm(dm), atol=1e-6)
        np.testing.assert_allclose(n, (X_od - [A, 0.0]) / A, atol=1e-6)  # outward (spline: 2.5e-7)


def test_a_counter_clockwise_circle_has_n_equal_to_eq_5():
    frame = PathFrame(_spline(lambda t: _circle(-t), 1.0))  # starts along -y
    X_od, _, R, w = frame.CalcFrame(0.3)
    assert w == pytest.approx(OMEGA, rel=1e-3)
    h = 1e-4
    dm = (frame.CalcFrame(0.3 + h)[2][0] - frame.CalcFrame(0.3 - h)[2][0]) / (2 * h)
    np.testing.assert_allclose(R[1], dm / np.linalg.norm(dm), atol=1e-6)


@pytest.mark.parametrize("shape", ["circle", "ellipse", "figure_eight"])
def test_known_displacements_along_m_and_n_are_e_t_and_e_n(shape):
    path = {
        "circle": CirclePath(cycles=2),
        "ellipse": _spline(_ellipse, 2.0),
        "figure_eight": _spline(_figure_eight, 4.0),
    }[shape]
    frame = PathFrame(path)
    rng = np.random.default_rng(3)
    for t in np.linspace(0.0, path.end_time(), 23):
        X_od, _, R, _ = frame.CalcFrame(t)
        np.testing.assert_allclose(R @ R.T, np.eye(2), atol=1e-12)
        d_t, d_n = rng.uniform(-0.02, 0.02, 2)
        out = _eval(frame, t, position=X_od + d_t * R[0] + d_n * R[1])
        np.testing.assert_allclose(out["desired_position"], X_od, atol=1e-15)
        np.testing.assert_allclose(out["task_error"], [d_t, d_n], atol=1e-12)
        assert out["contouring_error"][0] == pytest.approx(d_n, abs=1e-12)


def test_figure_eight_normal_is_continuous_through_the_inflection():
    frame = PathFrame(_spline(_figure_eight, 4.0))
    t = np.linspace(0.0, 4.0, 4001)
    n = np.array([frame.CalcFrame(s)[2][1] for s in t])
    w = np.array([frame.CalcFrame(s)[3] for s in t])
    assert w.min() < -1.0 and w.max() > 1.0  # turns both ways: eq. 5's n would flip
    assert np.min(np.sum(n[1:] * n[:-1], axis=1)) > 0.99


def test_contouring_error_approximates_the_distance_to_the_circle():
    frame = PathFrame(CirclePath(cycles=1))
    rng = np.random.default_rng(0)
    for t in rng.uniform(0.0, 1.0, 20):
        X_od, _, R, _ = frame.CalcFrame(t)
        e = rng.uniform(-0.005, 0.005, 2)
        X = X_od + R.T @ e
        distance = np.linalg.norm(X - [A, 0.0]) - A  # eq. 4, signed: > 0 outside
        e_c = _eval(frame, t, position=X)["contouring_error"][0]
        assert abs(distance - e_c) <= e[0] ** 2 / A + 1e-9


def _simulate(path, actual, path_time=None, step=1e-3, duration=1.5):
    """PathFrame fed with X, X_dot of ``actual`` (and path_time, path_rate of ``path_time``)."""
    builder = DiagramBuilder()
    frame = builder.AddSystem(PathFrame(path))
    source = builder.AddSystem(TrajectorySource(actual, output_derivative_order=1))
    demux = builder.AddSystem(Demultiplexer([2, 2]))
    builder.Connect(source.get_output_port(), demux.get_input_port())
    builder.Connect(demux.get_output_port(0), frame.GetInputPort("position"))
    builder.Connect(demux.get_output_port(1), frame.GetInputPort("velocity"))
    if path_time is not None:
        timing = builder.AddSystem(TrajectorySource(path_time, output_derivative_order=1))
        demux_t = builder.AddSystem(Demultiplexer([1, 1]))
        builder.Connect(timing.get_output_port(), demux_t.get_input_port())
        builder.Connect(demux_t.get_output_port(0), frame.GetInputPort("path_time"))
        builder.Connect(demux_t.get_output_port(1), frame.GetInputPort("path_rate"))
    logs = {}
    for name in ("task_error", "task_error_rate"):
        logs[name] = builder.AddSystem(VectorLogSink(2, step))
        builder.Connect(frame.GetOutputPort(name), logs[name].get_input_port())
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    root = simulator.get_context()
    return {k: v.FindLog(root).data().T for k, v in logs.items()}, logs["task_error"].FindLog(
        root
    ).sample_times()


def _wobble(base):
    return lambda t: base(t) + np.vstack([0.01 * np.sin(3 * t), 0.008 * np.cos(5 * t) - 0.004])


@pytest.mark.parametrize(
    "shape, timed",
    [("circle", False), ("figure_eight", False), ("circle", True), ("figure_eight", True)],
)
def test_task_error_rate_matches_finite_differences_in_simulation(shape, timed):
    base, path = {
        "circle": (_circle, CirclePath(cycles=2)),
        "figure_eight": (_figure_eight, _spline(_figure_eight, 4.0)),
    }[shape]
    actual = _spline(_wobble(base), 2.0, 4001)
    # a learner's timing: tau = 0.1 + 0.8 t + 0.05 sin(4 t), so dtau/dt varies
    timing = _spline(lambda t: np.vstack([0.1 + 0.8 * t + 0.05 * np.sin(4 * t)]), 2.0) if timed else None
    logs, t = _simulate(path, actual, timing)
    e, de = logs["task_error"], logs["task_error_rate"]
    h = t[1] - t[0]
    fd = (e[2:] - e[:-2]) / (2 * h)
    scale = np.abs(de).max()
    assert scale > 0.05
    # central differences at h = 1 ms: O(h^2 e''' / 6), measured 0.6-21 um/s
    np.testing.assert_allclose(de[1:-1], fd, atol=1e-4)
    # without the frame's rotation term (R de_o only) the rate misses w dtau/dt [e_n, -e_t]
    frame = PathFrame(path)
    R_de_o = []
    for s in t[1:-1:50]:
        tau, rate = (s, 1.0) if timing is None else (timing.value(s)[0, 0], timing.EvalDerivative(s, 1)[0, 0])
        _, V, R, _ = frame.CalcFrame(tau)
        R_de_o.append(R @ (actual.EvalDerivative(s, 1)[:, 0] - V * rate))
    assert np.abs(np.array(R_de_o) - fd[::50]).max() > 3e-2  # measured 0.07-0.5 m/s


def test_path_time_input_evaluates_the_path_there():
    frame = PathFrame(CirclePath(cycles=2))
    at_time = _eval(frame, 0.3, position=(0.05, 0.02), velocity=(0.1, 0.0))
    shifted = _eval(frame, 1.7, position=(0.05, 0.02), velocity=(0.1, 0.0), path_time=0.3)
    for name in OUTPUTS:
        np.testing.assert_allclose(shifted[name], at_time[name], atol=1e-15)
    slow = _eval(frame, 1.7, path_time=0.3, path_rate=0.5)
    np.testing.assert_allclose(slow["desired_velocity"], 0.5 * at_time["desired_velocity"], atol=1e-15)


def test_path_rate_without_path_time_is_an_error():
    frame = PathFrame(CirclePath(cycles=1))
    context = frame.CreateDefaultContext()
    frame.GetInputPort("path_rate").FixValue(context, [1.0])
    with pytest.raises(RuntimeError, match="path_time is not"):
        frame.GetOutputPort("desired_velocity").Eval(context)


def test_outside_the_span_the_path_holds_its_ends():
    path = CirclePath(cycles=1)
    frame = PathFrame(path)
    end = _eval(frame, 1.0)
    for t in (1.0 + 1e-9, 3.0):
        out = _eval(frame, t, velocity=(0.2, -0.1))
        np.testing.assert_allclose(out["desired_position"], path.value(1.0)[:, 0], atol=1e-15)
        np.testing.assert_allclose(out["desired_velocity"], [0.0, 0.0])
        np.testing.assert_allclose(out["rotation"], end["rotation"])
        np.testing.assert_allclose(out["task_error_rate"], out["rotation"].reshape(2, 2) @ [0.2, -0.1])
    before = _eval(frame, 5.0, path_time=-0.5)
    np.testing.assert_allclose(before["desired_position"], [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(before["desired_velocity"], [0.0, 0.0])
    np.testing.assert_allclose(before["rotation"], [0.0, 1.0, -1.0, 0.0], atol=1e-9)


def test_feedthrough_is_exactly_what_each_output_reads():
    frame = PathFrame(CirclePath(cycles=1))
    inputs = [frame.GetInputPort(n).get_index() for n in ("position", "velocity", "path_time", "path_rate")]
    expected = {
        "desired_position": [False, False, True, False],
        "desired_velocity": [False, False, True, True],
        "rotation": [False, False, True, False],
        "task_error": [True, False, True, False],
        "task_error_rate": [True, True, True, True],
        "contouring_error": [True, False, True, False],
    }
    for name, row in expected.items():
        out = frame.GetOutputPort(name).get_index()
        assert [frame.HasDirectFeedthrough(i, out) for i in inputs] == row, name
    assert frame.num_continuous_states() == 0 and frame.num_discrete_state_groups() == 0


def test_non_finite_measurements_stop_with_the_port_named():
    frame = PathFrame(CirclePath(cycles=1))
    context = frame.CreateDefaultContext()
    frame.GetInputPort("position").FixValue(context, [math.nan, 0.0])
    frame.GetInputPort("velocity").FixValue(context, [0.0, 0.0])
    assert np.all(np.isfinite(frame.GetOutputPort("desired_position").Eval(context)))
    for name in ("task_error", "contouring_error", "task_error_rate"):
        with pytest.raises(RuntimeError, match="position input must be finite"):
            frame.GetOutputPort(name).Eval(context)
    frame.GetInputPort("position").FixValue(context, [0.0, 0.0])
    frame.GetInputPort("velocity").FixValue(context, [0.0, math.inf])
    frame.GetOutputPort("task_error").Eval(context)
    with pytest.raises(RuntimeError, match="velocity input must be finite"):
        frame.GetOutputPort("task_error_rate").Eval(context)
    frame.GetInputPort("path_time").FixValue(context, [math.nan])
    with pytest.raises(RuntimeError, match="path_time input must be finite"):
        frame.GetOutputPort("desired_position").Eval(context)


def test_a_path_that_stops_is_refused_naming_the_time():
    stop = PiecewisePolynomial.CubicHermite(
        [0.0, 1.0, 2.0], [[0.0, 0.1, 0.2], [0.0, 0.0, 0.0]], [[0.15, 0.0, 0.15], [0.0] * 3]
    )
    with pytest.raises(
        ValueError, match=r"below min_speed = 0.001 m/s at t = 0\.99.* \(lowest 0 m/s at t = 1 s\)"
    ):
        PathFrame(stop)
    with pytest.raises(ValueError, match="min_speed must be in"):
        PathFrameParams(min_speed=0.0)


def test_paths_that_are_not_planar_trajectories_are_refused():
    with pytest.raises(ValueError, match="Trajectory"):
        PathFrame(np.zeros((2, 10)))
    with pytest.raises(ValueError, match="2 rows"):
        PathFrame(PiecewisePolynomial(np.zeros((4, 1))))
    endless = FunctionHandleTrajectory(lambda t: np.array([t, 0.0]), 2)
    with pytest.raises(ValueError, match="finite time interval"):
        PathFrame(endless)
    plain = FunctionHandleTrajectory(lambda t: np.array([t, 0.0]), 2, 1, 0.0, 1.0)
    with pytest.raises(ValueError, match="derivatives"):
        PathFrame(plain)
    rising = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], [[0.0, 1.0], [0.0, 0.0], [0.0, 0.1]])
    with pytest.raises(ValueError, match="z constant"):
        PathFrame(rising)


def test_a_3_row_path_with_constant_z_and_an_analytic_function_handle_path_work():
    t = np.linspace(0.0, 1.0, 201)
    xyz = np.vstack([_circle(t), np.full_like(t, 0.8)])
    v = A * OMEGA * np.vstack([np.sin(OMEGA * t), np.cos(OMEGA * t), 0 * t])
    frame3 = PathFrame(PiecewisePolynomial.CubicHermite(t, xyz, v))
    exact = FunctionHandleTrajectory(lambda s: _circle(np.array([s]))[:, 0], 2, 1, 0.0, 1.0)
    exact.set_derivative(
        lambda s, k: (
            A
            * OMEGA**k
            * np.array([-math.cos(OMEGA * s + k * math.pi / 2), math.sin(OMEGA * s + k * math.pi / 2)])
        )
    )
    frame = PathFrame(exact)
    for s in (0.1, 0.45, 0.9):
        ref = _eval(PathFrame(CirclePath(cycles=1)), s, position=(0.03, 0.04), velocity=(0.1, 0.2))
        for f in (frame3, frame):
            out = _eval(f, s, position=(0.03, 0.04), velocity=(0.1, 0.2))
            for name in OUTPUTS:
                np.testing.assert_allclose(out[name], ref[name], atol=2e-4, err_msg=name)
