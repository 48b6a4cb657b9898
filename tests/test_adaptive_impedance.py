"""AdaptiveImpedanceController: paper 003's adaptive impedance control (eqs. 13-20) and the
Lyapunov function of its appendix (eqs. 19, 26-30)."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.systems.adaptive_impedance import (
    AdaptiveImpedanceController,
    AdaptiveImpedanceParams,
    lyapunov_function,
)
from rehab_drake.systems.path_frame import CirclePath, PathFrame

# The H-MAN of docs/hman.md: M_d = 2 kg I, B_d = 5 N s/m I.
MASS, DAMPING = 2.0, 5.0
S = np.array([[0.0, 1.0], [-1.0, 0.0]])  # R_dot = w S R for PathFrame's R and turning rate w
INPUTS = ("task_error", "task_error_rate", "rotation", "feedforward")
FAST = dict(k_rate_max=1e6, d_rate_max=1e6)  # rate limits out of the way of fast adaptation


def _rotation(angle):
    """PathFrame's R = [m^T; n^T] for the tangent m at ``angle``, n its left normal."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, s], [-s, c]])


def _context(controller, e, e_dot, R, u1):
    context = controller.CreateDefaultContext()
    for name, value in zip(INPUTS, (e, e_dot, np.ravel(R), u1), strict=True):
        controller.GetInputPort(name).FixValue(context, np.asarray(value, dtype=float))
    return context


def _step(controller, context):
    """One periodic update, applied to the context."""
    context.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(context))


def _output(controller, context, name):
    return controller.GetOutputPort(name).Eval(context).copy()


# -- the law at one step ----------------------------------------------------------------------
def test_ports_and_no_feedthrough():
    controller = AdaptiveImpedanceController()
    sizes = {controller.get_input_port(i).get_name(): controller.get_input_port(i).size() for i in range(4)}
    assert sizes == {"task_error": 2, "task_error_rate": 2, "rotation": 4, "feedforward": 2}
    outputs = {
        controller.get_output_port(i).get_name(): controller.get_output_port(i).size() for i in range(3)
    }
    assert outputs == {"force": 2, "stiffness": 4, "damping": 4}
    assert not controller.HasAnyDirectFeedthrough()
    context = controller.CreateDefaultContext()
    assert np.all(_output(controller, context, "force") == 0.0)
    assert np.all(controller.GetStiffness(context) == 0.0) and np.all(controller.GetDamping(context) == 0.0)
    p = controller.params
    assert (p.kp, p.kd, p.theta_k, p.theta_d, p.time_step) == (
        (300.0, 300.0),
        (100.0, 100.0),
        1000.0,
        1000.0,
        1e-3,
    )


def test_force_law_with_the_gains_of_this_step():
    """u = u1 + R^T (-(K_p + K) e - (K_d + D) e_dot) with the gains just updated, eqs. 13-16."""
    rng = np.random.default_rng(3)
    p = AdaptiveImpedanceParams(kp=(300.0, 250.0), kd=(100.0, 80.0))
    controller = AdaptiveImpedanceController(p)
    Kp, Kd = np.diag(p.kp), np.diag(p.kd)
    for _ in range(20):
        e, e_dot, u1 = rng.uniform(-0.03, 0.03, 2), rng.uniform(-0.2, 0.2, 2), rng.uniform(-10, 10, 2)
        R = _rotation(rng.uniform(-math.pi, math.pi))
        K, D = rng.uniform(-500, 500, (2, 2)), rng.uniform(-50, 50, (2, 2))
        context = _context(controller, e, e_dot, R, u1)
        controller.SetGains(context, K, D)
        _step(controller, context)
        K1 = K + p.time_step * p.theta_k * np.outer(e_dot, e)
        D1 = D + p.time_step * p.theta_d * np.outer(e_dot, e_dot)
        expected = u1 + R.T @ (-(Kp + K1) @ e - (Kd + D1) @ e_dot)
        np.testing.assert_allclose(_output(controller, context, "force"), expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(_output(controller, context, "stiffness"), K1.ravel(), rtol=1e-14)
        np.testing.assert_allclose(_output(controller, context, "damping"), D1.ravel(), rtol=1e-14)
        # At rest on the path (e_dot = 0) the gains stay and u is the fixed impedance's.
        context = _context(controller, e, np.zeros(2), R, u1)
        controller.SetGains(context, K, D)
        _step(controller, context)
        np.testing.assert_allclose(_output(controller, context, "force"), u1 - R.T @ (Kp + K) @ e, atol=1e-12)
        assert np.all(controller.GetStiffness(context) == K) and np.all(controller.GetDamping(context) == D)
    assert controller.GetLimitCount(context) == 0 and controller.GetFaultCount(context) == 0


def test_adaptation_is_edot_e_transposed_for_K_and_edot_edot_transposed_for_D():
    """K_dot = theta_k e_dot e^T, D_dot = theta_d e_dot e_dot^T (the law for which eqs. 28-30
    hold; eq. 20 prints e_dot e_dot^T for K): not e e_dot^T, not e_dot e_dot^T."""
    p = AdaptiveImpedanceParams(theta_k=2000.0, theta_d=500.0)
    controller = AdaptiveImpedanceController(p)
    e, e_dot = np.array([0.02, -0.01]), np.array([0.05, 0.08])
    context = _context(controller, e, e_dot, _rotation(0.7), np.zeros(2))
    h = p.time_step
    for k in range(1, 6):
        _step(controller, context)
        np.testing.assert_allclose(
            controller.GetStiffness(context), k * h * p.theta_k * np.outer(e_dot, e), rtol=1e-12
        )
        np.testing.assert_allclose(
            controller.GetDamping(context), k * h * p.theta_d * np.outer(e_dot, e_dot), rtol=1e-12
        )
    K = controller.GetStiffness(context)
    assert K[0, 1] == pytest.approx(5 * h * p.theta_k * e_dot[0] * e[1])  # row e_dot, column e
    assert abs(K[0, 1] - K[1, 0]) > 1e-3  # e_dot e^T is not symmetric here
    assert controller.GetLimitCount(context) == 0


# -- the Lyapunov function along closed-loop runs ---------------------------------------------
class _DisturbedPointMass(LeafSystem):
    """Eq. 10 for a planar point mass, M_d Xdd + B_d Xd = u + f_h + f_d, with the unknown
    disturbance of eq. 12, f_d = K_d1 (X - X_d) + K_d2 (Xd - Xd_d), and a human spring
    f_h = -K_h (X - X_d) toward the path. Outputs the state and the feed-forward
    u1 = M_d Xdd_d + B_d Xd_d - f_h of eq. 14 (from the measured human force): the
    controller samples it and holds it over its step, as a robot would."""

    def __init__(self, path, K_d1, K_d2, K_h):
        super().__init__()
        self._path = path.Clone()
        self._d1, self._d2 = path.MakeDerivative(1), path.MakeDerivative(2)
        self._K_d1, self._K_d2, self._K_h = (np.asarray(a, dtype=float) for a in (K_d1, K_d2, K_h))
        self._u = self.DeclareVectorInputPort("force", 2)
        self.DeclareContinuousState(4)
        state = {self.xc_ticket()}
        self.DeclareVectorOutputPort("position", 2, lambda c, o: o.SetFromVector(self._x(c)[:2]), {*state})
        self.DeclareVectorOutputPort("velocity", 2, lambda c, o: o.SetFromVector(self._x(c)[2:]), {*state})
        self.DeclareVectorOutputPort(
            "feedforward",
            2,
            self._CalcFeedforward,
            prerequisites_of_calc={self.xc_ticket(), self.time_ticket()},
        )

    @staticmethod
    def _x(context):
        return context.get_continuous_state_vector().CopyToVector()

    def _path_at(self, t):
        return self._path.value(t)[:, 0], self._d1.value(t)[:, 0], self._d2.value(t)[:, 0]

    def _CalcFeedforward(self, context, output):
        x, (x_d, v_d, a_d) = self._x(context), self._path_at(context.get_time())
        f_h = -self._K_h @ (x[:2] - x_d)
        output.SetFromVector(MASS * a_d + DAMPING * v_d - f_h)

    def DoCalcTimeDerivatives(self, context, derivatives):
        x, (x_d, v_d, _) = self._x(context), self._path_at(context.get_time())
        f_h = -self._K_h @ (x[:2] - x_d)
        f_d = self._K_d1 @ (x[:2] - x_d) + self._K_d2 @ (x[2:] - v_d)
        a = (self._u.Eval(context) + f_h + f_d - DAMPING * x[2:]) / MASS
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([x[2:], a]))


def _closed_loop(path, K_d1, K_d2, params, duration, e0, e_dot0, K_h=0.0):
    """Runs plant -> PathFrame -> controller -> plant from a task-frame error e0, e_dot0;
    returns e, e_dot, K, D (row-major) at every control instant t_k before its update (so
    with the gains K_k that acted over the step before), and the controller's counts."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(_DisturbedPointMass(path, K_d1, K_d2, K_h * np.eye(2)))
    frame = builder.AddSystem(PathFrame(path))
    controller = builder.AddSystem(AdaptiveImpedanceController(params))
    builder.Connect(plant.GetOutputPort("position"), frame.GetInputPort("position"))
    builder.Connect(plant.GetOutputPort("velocity"), frame.GetInputPort("velocity"))
    for name in INPUTS[:3]:
        builder.Connect(frame.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(plant.GetOutputPort("feedforward"), controller.GetInputPort("feedforward"))
    builder.Connect(controller.GetOutputPort("force"), plant.GetInputPort("force"))
    simulator = Simulator(builder.Build())
    root = simulator.get_mutable_context()
    plant_context, frame_context = plant.GetMyContextFromRoot(root), frame.GetMyContextFromRoot(root)
    controller_context = controller.GetMyContextFromRoot(root)
    _, v_d0, R0, w = frame.CalcFrame(0.0)
    x_d0 = path.value(0.0)[:, 0]
    # e_dot = R e_o_dot + w S e, so e_o_dot = R^T (e_dot - w S e).
    e0, e_dot0 = np.asarray(e0, float), np.asarray(e_dot0, float)
    plant_context.SetContinuousState(np.concatenate([x_d0 + R0.T @ e0, v_d0 + R0.T @ (e_dot0 - w * S @ e0)]))
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    simulator.Initialize()
    h = params.time_step
    n = int(round(duration / h))
    out = {key: np.empty((n + 1, size)) for key, size in (("e", 2), ("e_dot", 2), ("K", 4), ("D", 4))}
    for k in range(n + 1):
        if k:
            simulator.AdvanceTo(k * h)
        out["e"][k] = frame.GetOutputPort("task_error").Eval(frame_context)
        out["e_dot"][k] = frame.GetOutputPort("task_error_rate").Eval(frame_context)
        out["K"][k] = controller.GetStiffness(controller_context).ravel()
        out["D"][k] = controller.GetDamping(controller_context).ravel()
    out["limits"] = controller.GetLimitCount(controller_context)
    out["faults"] = controller.GetFaultCount(controller_context)
    return out


def _lyapunov(run, K_d1, K_d2, params):
    return np.array(
        [
            lyapunov_function(e, e_dot, K, D, K_d1, K_d2, MASS, params.kp, params.theta_k, params.theta_d)
            for e, e_dot, K, D in zip(run["e"], run["e_dot"], run["K"], run["D"], strict=True)
        ]
    )


def _dissipation_residual(run, J, params, damping):
    """eps_k = J_{k+1} - J_k + (h/2) (d_k + d_{k+1}), d = e_dot^T (K_d + B) e_dot: the
    discrete J_dot = -e_dot^T (K_d + B_d) e_dot (eq. 30 with B_d), zero but for sampling."""
    C = np.diag(params.kd) + damping * np.eye(2)
    d = np.einsum("ki,ij,kj->k", run["e_dot"], C, run["e_dot"])
    return np.diff(J) + 0.5 * params.time_step * (d[:-1] + d[1:])


_LINE_ANGLE = 0.5
_LINE = PiecewisePolynomial.FirstOrderHold(
    [0.0, 10.0],
    np.column_stack([np.zeros(2), 1.0 * np.array([math.cos(_LINE_ANGLE), math.sin(_LINE_ANGLE)])]),
)  # 0.1 m/s along 0.5 rad
_K_D1_W = np.array([[200.0, 50.0], [-30.0, 150.0]])  # eq. 12, world frame, non-symmetric
_K_D2_W = np.array([[10.0, 2.0], [0.0, 8.0]])
_CIRCLE_K1, _CIRCLE_K2 = 100.0, 10.0  # isotropic on the circle (N/m, N s/m)
_E0, _E_DOT0 = np.array([0.02, -0.01]), np.array([0.05, 0.1])


def _case(path_name):
    """(path, K_d1 and K_d2 in the world, in the task frame (the matrices J must use))."""
    if path_name == "line":
        R = _rotation(_LINE_ANGLE)
        return _LINE, _K_D1_W, _K_D2_W, R @ _K_D1_W @ R.T, R @ _K_D2_W @ R.T
    # Eq. 25's circle turns at w = -omega: the frame's centrifugal, skew and gyroscopic
    # terms join the disturbance and are constant in the task frame (see the class).
    w, k1, k2 = -2 * math.pi, _CIRCLE_K1, _CIRCLE_K2
    K_d1 = (k1 + MASS * w**2) * np.eye(2) + (DAMPING - k2) * w * S
    K_d2 = k2 * np.eye(2) + 2 * MASS * w * S
    return CirclePath(cycles=4), k1 * np.eye(2), k2 * np.eye(2), K_d1, K_d2


# Measured with these runs (3 s, from |e0| = 2.2 cm; the line with a 150 N/m human spring
# cancelled by u1): sum|eps| over the decrease J_0 - J_N at 1 kHz / 2 kHz,
#   line,   theta 1e5: 1.14 % / 0.58 %   (K_d only, eq. 30 as printed: 5.6 % / 5.2 %)
#   circle, theta 1e5: 1.55 % / 0.80 %   (J with the world's K_d1, K_d2: 31 % / 30 %)
#   line,   theta 1e3: 0.93 % / 0.47 %;  circle, theta 1e3: 1.24 % / 0.64 %
# the largest per-step |eps| 4.2e-5 / 1.1e-5 (line), 4.8e-5 / 1.3e-5 (circle) at theta 1e5;
# J fell at every step of every run (its largest step -3.0e-7 on the line, -2.5e-7 on the
# circle, at theta 1e5 and 1 kHz). |e| after 3 s: 2.2 mm / 1.6 mm (theta 1e5), 0.7 mm (1e3).
_ALLOWANCE = {"line": 0.02, "circle": 0.025}  # sum|eps| / (J_0 - J_N) at 1 kHz


@pytest.mark.parametrize("theta", [1e5, 1e3], ids=["fast", "paper"])
@pytest.mark.parametrize("path_name", ["line", "circle"])
def test_lyapunov_function_does_not_increase_under_a_constant_disturbance(path_name, theta):
    """Along closed-loop runs under eq. 12's constant disturbance J = J_c + J_e (eqs. 19, 27,
    with J_c halved) never increases, and J_{k+1} - J_k = -(h/2)(d_k + d_{k+1}) + eps_k with
    d = e_dot^T (K_d + B_d) e_dot, eq. 30 with the robot's damping: the allowance eps is the
    sampling error, sum|eps| <= 2 % (line) or 2.5 % (circle) of the decrease at 1 kHz, halving
    at 2 kHz (per step it falls as h^2). theta = 1e5 makes J_c move (K and D of tens of N/m
    within the run); theta = 1e3 is the paper's."""
    path, K_d1_w, K_d2_w, K_d1, K_d2 = _case(path_name)
    total, per_step = {}, {}
    for h in (1e-3, 5e-4):
        params = AdaptiveImpedanceParams(theta_k=theta, theta_d=theta, time_step=h, **FAST)
        run = _closed_loop(
            path, K_d1_w, K_d2_w, params, 3.0, _E0, _E_DOT0, K_h=150.0 if path_name == "line" else 0.0
        )
        assert run["limits"] == 0 and run["faults"] == 0
        J = _lyapunov(run, K_d1, K_d2, params)
        dJ = np.diff(J)
        assert dJ.max() < 0.0, f"J rose by {dJ.max():.3g} at step {dJ.argmax()}"
        eps = _dissipation_residual(run, J, params, DAMPING)
        total[h], per_step[h] = np.abs(eps).sum() / (J[0] - J[-1]), np.abs(eps).max()
        # Eq. 30 as printed (-e_dot^T K_d e_dot, no B_d) leaves a residual that sampling
        # does not explain: it stays at B_d's share of the dissipation however small h.
        eps_kd = _dissipation_residual(run, J, params, 0.0)
        assert np.abs(eps_kd).sum() / (J[0] - J[-1]) > 0.04
        assert np.linalg.norm(run["e"][-1]) < 0.12 * np.linalg.norm(_E0)  # the tracking converges
        if theta == 1e5:
            assert np.abs(run["K"][-1]).max() > 5.0 and np.abs(run["D"][-1]).max() > 5.0  # J_c moved
        if path_name == "circle" and h == 1e-3:
            # J with the world's matrices (the paper's reading) misses the frame's terms:
            # its residual is tens of per cent and does not shrink with h.
            J_world = _lyapunov(run, K_d1_w, K_d2_w, params)
            eps_world = _dissipation_residual(run, J_world, params, DAMPING)
            assert np.abs(eps_world).sum() / (J_world[0] - J_world[-1]) > 0.15
    assert total[1e-3] < _ALLOWANCE[path_name]
    assert total[1e-3] / total[5e-4] > 1.8  # O(h) over the run
    assert per_step[1e-3] / per_step[5e-4] > 3.5  # O(h^2) per step


def test_on_the_circle_J_needs_the_frames_terms():
    """From 2 cm outside eq. 25's circle, drifting out at 1 cm/s: J with the task-frame
    matrices (the disturbance plus the rotating frame's centrifugal, skew and gyroscopic
    terms) falls at every step; J with the world's K_d1, K_d2 (the paper's reading) rises for
    the first steps, by m w^2 e_dot^T e + (b - k2) w e_dot^T S e over the dissipation
    (measured: 7 steps, up to 4.0e-6 a step)."""
    path, K_d1_w, K_d2_w, K_d1, K_d2 = _case("circle")
    params = AdaptiveImpedanceParams(**FAST)
    run = _closed_loop(path, K_d1_w, K_d2_w, params, 0.3, [0.0, 0.02], [0.0, 0.01])
    assert np.diff(_lyapunov(run, K_d1, K_d2, params)).max() < 0.0
    rise = np.diff(_lyapunov(run, K_d1_w, K_d2_w, params))
    assert rise[0] > 1e-6 and (rise > 0).sum() >= 5


def test_large_theta_stalls_the_error_where_the_adapted_stiffness_cancels_the_robots():
    """K_ii_dot = theta_k e_i e_i_dot, so K_ii = theta_k (e_i^2 - e_i(0)^2) / 2: not an
    integrator. As |e| falls from e0, K_nn falls below zero; where theta_k e0^2 / 2 exceeds
    the margin K_p - K_d1, the net stiffness K_p + K_nn - K_d1 reaches zero at
    e*^2 = e0^2 - 2 (K_p - K_d1) / theta_k and the error stops there. A property of the law,
    not of sampling; with the paper's theta = 1000 it needs e0 > 0.45 m here, outside the
    workspace. Near the stall e_dot, and with it the dissipation, fades while the sampling
    error does not: J rises there, by at most 1e-8 J a step at 1 kHz (measured 6.7e-9,
    the same in an exact zero-order-hold simulation, so not the integrator's), falling as
    h^3 (measured 8x less at 2 kHz)."""
    theta, e0, k1 = 1e6, 0.03, 200.0
    rise = {}
    for h in (1e-3, 5e-4):
        params = AdaptiveImpedanceParams(theta_k=theta, theta_d=theta, time_step=h, **FAST)
        run = _closed_loop(_LINE, k1 * np.eye(2), 10.0 * np.eye(2), params, 1.5, [0.0, e0], [0.0, 0.0])
        e_n, K_nn = run["e"][:, 1], run["K"][:, 3]
        np.testing.assert_allclose(K_nn, theta * (e_n**2 - e0**2) / 2, atol=0.5)  # Euler's drift < 0.5 N/m
        e_star = math.sqrt(e0**2 - 2 * (params.kp[1] - k1) / theta)  # 2.65 cm
        assert e_n[-1] == pytest.approx(e_star, rel=1e-3)
        assert K_nn[-1] == pytest.approx(k1 - params.kp[1], abs=0.1)
        assert np.abs(run["e"][:, 0]).max() < 1e-12 and np.abs(run["K"][:, :3]).max() < 1e-9
        J = _lyapunov(run, k1 * np.eye(2), 10.0 * np.eye(2), params)
        rise[h] = np.max(np.diff(J) / J[:-1])
    assert 0.0 < rise[1e-3] < 1e-8
    assert rise[1e-3] / rise[5e-4] > 6.0


# -- safety limits ----------------------------------------------------------------------------
def test_rate_limit_and_ceiling_bound_the_gains_and_are_counted():
    p = AdaptiveImpedanceParams()
    h = p.time_step
    controller = AdaptiveImpedanceController(p)
    e, e_dot = np.array([0.05, -0.04]), np.array([-0.6, 0.5])  # theta_d |e_dot|^2 = 360 > 100 N/m
    context = _context(controller, e, e_dot, _rotation(0.2), np.zeros(2))
    dK = h * p.theta_k * np.outer(e_dot, e)  # 0.03 N/m a step: under the 1 N/m rate limit
    steps = 2500
    K_prev, D_prev = controller.GetStiffness(context), controller.GetDamping(context)
    for k in range(1, steps + 1):
        _step(controller, context)
        K, D = controller.GetStiffness(context), controller.GetDamping(context)
        assert np.abs(K - K_prev).max() <= h * p.k_rate_max + 1e-12
        assert np.abs(D - D_prev).max() <= h * p.d_rate_max + 1e-12
        assert np.abs(K).max() <= p.k_max and np.abs(D).max() <= p.d_max
        K_prev, D_prev = K, D
        if k == 1:
            np.testing.assert_allclose(K, dK)
            np.testing.assert_allclose(D, np.clip(h * p.theta_d * np.outer(e_dot, e_dot), -0.1, 0.1))
    assert controller.GetLimitCount(context) == steps  # every step limited D
    np.testing.assert_allclose(D, p.d_max * np.sign(np.outer(e_dot, e_dot)))  # 2 s at 100 N/m per s
    np.testing.assert_allclose(K, steps * dK)  # K's rate stays under its limit
    # A huge theta: the rate limit, then the ceiling, hold K too.
    fast = AdaptiveImpedanceParams(theta_k=1e9, theta_d=1e9)
    controller = AdaptiveImpedanceController(fast)
    context = _context(controller, e, e_dot, _rotation(0.2), np.zeros(2))
    for _ in range(2100):
        _step(controller, context)
    np.testing.assert_allclose(controller.GetStiffness(context), fast.k_max * np.sign(np.outer(e_dot, e)))
    np.testing.assert_allclose(controller.GetDamping(context), fast.d_max * np.sign(np.outer(e_dot, e_dot)))
    assert controller.GetLimitCount(context) == 2100
    force = _output(controller, context, "force")
    R = _rotation(0.2)
    expected = R.T @ (-(np.diag(fast.kp) + controller.GetStiffness(context)) @ e)
    expected -= R.T @ (np.diag(fast.kd) + controller.GetDamping(context)) @ e_dot
    np.testing.assert_allclose(force, expected)
    # The ceiling alone (rate limits out of the way): one step jumps to it, no further.
    ceiling = AdaptiveImpedanceParams(theta_k=1e9, theta_d=1e9, k_rate_max=1e12, d_rate_max=1e12)
    controller = AdaptiveImpedanceController(ceiling)
    context = _context(controller, e, e_dot, _rotation(0.2), np.zeros(2))
    _step(controller, context)
    np.testing.assert_allclose(controller.GetStiffness(context), ceiling.k_max * np.sign(np.outer(e_dot, e)))
    assert controller.GetLimitCount(context) == 1


def test_set_gains_checks_its_values():
    controller = AdaptiveImpedanceController()
    context = controller.CreateDefaultContext()
    controller.SetGains(context, [[100.0, 1.0], [2.0, 150.0]], [10.0, 0.0, 0.0, 20.0])
    np.testing.assert_array_equal(controller.GetStiffness(context), [[100.0, 1.0], [2.0, 150.0]])
    np.testing.assert_array_equal(_output(controller, context, "damping"), [10.0, 0.0, 0.0, 20.0])
    with pytest.raises(ValueError, match="stiffness entries must be in"):
        controller.SetGains(context, np.full((2, 2), 2500.0), np.zeros(4))
    with pytest.raises(ValueError, match="damping must be a finite"):
        controller.SetGains(context, np.zeros(4), [1.0, math.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="stiffness must be a finite"):
        controller.SetGains(context, np.zeros(3), np.zeros(4))


# -- safe states ------------------------------------------------------------------------------
@pytest.mark.parametrize("port", INPUTS)
def test_non_finite_input_makes_the_robot_passive_and_holds_the_gains(port):
    p = AdaptiveImpedanceParams()
    controller = AdaptiveImpedanceController(p)
    good = {
        "task_error": np.array([0.01, -0.02]),
        "task_error_rate": np.array([0.1, 0.05]),
        "rotation": _rotation(1.0).ravel(),
        "feedforward": np.array([2.0, -1.0]),
    }
    context = _context(controller, *good.values())
    for _ in range(3):
        _step(controller, context)
    K, D = controller.GetStiffness(context), controller.GetDamping(context)
    assert np.abs(_output(controller, context, "force")).max() > 1.0
    for bad in (math.nan, math.inf):
        value = good[port].copy()
        value[0] = bad
        controller.GetInputPort(port).FixValue(context, value)
        _step(controller, context)
        np.testing.assert_array_equal(_output(controller, context, "force"), np.zeros(2))
        np.testing.assert_array_equal(controller.GetStiffness(context), K)
        np.testing.assert_array_equal(controller.GetDamping(context), D)
    assert controller.GetFaultCount(context) == 2
    controller.GetInputPort(port).FixValue(context, good[port])  # the sample recovers
    _step(controller, context)
    e, e_dot, R = good["task_error"], good["task_error_rate"], good["rotation"].reshape(2, 2)
    K1 = K + p.time_step * p.theta_k * np.outer(e_dot, e)
    D1 = D + p.time_step * p.theta_d * np.outer(e_dot, e_dot)
    expected = good["feedforward"] + R.T @ (-(np.diag(p.kp) + K1) @ e - (np.diag(p.kd) + D1) @ e_dot)
    np.testing.assert_allclose(_output(controller, context, "force"), expected, rtol=1e-12)
    assert controller.GetFaultCount(context) == 2


def test_overflowing_force_is_a_fault_and_a_non_rotation_raises():
    controller = AdaptiveImpedanceController()
    context = _context(controller, [0.0, 1e306], [0.0, 1e306], np.eye(2), np.zeros(2))
    _step(controller, context)
    np.testing.assert_array_equal(_output(controller, context, "force"), np.zeros(2))
    assert controller.GetFaultCount(context) == 1
    context = _context(controller, [0.01, 0.0], [0.0, 0.0], [[1.0, 0.1], [0.0, 1.0]], np.zeros(2))
    with pytest.raises(RuntimeError, match="rotation input must be an orthogonal"):
        _step(controller, context)
    # A reflection (the paper's sign of n) is a valid frame.
    context = _context(controller, [0.01, 0.0], [0.0, 0.0], np.diag([1.0, -1.0]), np.zeros(2))
    _step(controller, context)
    np.testing.assert_allclose(_output(controller, context, "force"), [-3.0, 0.0])


# -- parameters and the Lyapunov function -----------------------------------------------------
@pytest.mark.parametrize(
    "field, value, message",
    [
        ("kp", 0.0, r"kp\[0\] must be in \(0, inf\) N/m, got 0.0"),
        ("kp", (300.0, -1.0), r"kp\[1\] must be in \(0"),
        ("kp", (300.0, 300.0, 300.0), "kp must have 2 entries"),
        ("kp", "stiff", "kp must have 2 entries"),
        ("kd", -1.0, r"kd\[0\] must be in \[0, inf\) N s/m, got -1.0"),
        ("theta_k", 0.0, "theta_k must be a finite value > 0 N/m\\^3, got 0.0"),
        ("theta_d", math.nan, "theta_d must be a finite value > 0"),
        ("k_max", -5.0, "k_max must be a finite value > 0 N/m, got -5.0"),
        ("d_max", math.inf, "d_max must be a finite value > 0"),
        ("k_rate_max", 0.0, "k_rate_max must be a finite value > 0"),
        ("d_rate_max", "fast", "d_rate_max must be a number"),
        ("time_step", 0.5, r"time_step must be in \(0, 0.1\] s, got 0.5"),
    ],
)
def test_bad_params_name_the_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        AdaptiveImpedanceParams(**{field: value})


def test_params_accept_scalars_and_diagonals():
    p = AdaptiveImpedanceParams(kp=250, kd=(90.0, 110.0))
    assert p.kp == (250.0, 250.0) and p.kd == (90.0, 110.0)
    np.testing.assert_array_equal(p.Kd, np.diag([90.0, 110.0]))
    with pytest.raises(ValueError, match="params must be an AdaptiveImpedanceParams"):
        AdaptiveImpedanceController({"kp": 300.0})


def test_lyapunov_function_values():
    K_d1, K_d2 = np.array([[200.0, 10.0], [0.0, 150.0]]), 10.0
    # At the disturbance's own gains and at rest on the path, J = 0.
    assert lyapunov_function([0, 0], [0, 0], K_d1, 10.0 * np.eye(2), K_d1, K_d2, 2.0, 300.0, 1e3, 1e3) == 0.0
    e, e_dot = np.array([0.01, -0.02]), np.array([0.1, 0.3])
    K, D = np.array([[50.0, 0.0], [5.0, 20.0]]), np.zeros(4)
    J = lyapunov_function(e, e_dot, K.ravel(), D, K_d1, K_d2, [2.0, 3.0], (300.0, 200.0), 1e3, 2e3)
    J_c = np.sum((K_d1 - K) ** 2) / 2e3 + 2 * 10.0**2 / 4e3
    J_e = 0.5 * (2.0 * 0.1**2 + 3.0 * 0.3**2) + 0.5 * (300.0 * 0.01**2 + 200.0 * 0.02**2)
    assert J == pytest.approx(J_c + J_e, rel=1e-14)
    with pytest.raises(ValueError, match="K_d1 must be"):
        lyapunov_function(e, e_dot, K, D, np.zeros(3), K_d2, 2.0, 300.0, 1e3, 1e3)
    with pytest.raises(ValueError, match="theta_k must be"):
        lyapunov_function(e, e_dot, K, D, K_d1, K_d2, 2.0, 300.0, 0.0, 1e3)
