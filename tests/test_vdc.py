"""VirtualDecompositionController (paper 002, eqs. 1-20) on the ETS-MARSE."""

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from rehab_drake.diagrams.stations import DefaultPlantConfig
from rehab_drake.models import AddRobot
from rehab_drake.systems.vdc import (
    StandardParameters,
    TrueParameters,
    VdcParams,
    VirtualDecompositionController,
)

N = 7
# A smooth trajectory inside the ETS-MARSE's joint limits (docs/ets_marse.md).
Q0 = np.array([0.5, 0.8, 0.0, 1.2, 0.0, 0.0, 0.0])
AMP = np.array([0.3, 0.3, 0.3, 0.3, 0.3, 0.15, 0.3])
OMEGA = 2 * np.pi * np.array([0.5, 0.4, 0.6, 0.5, 0.7, 0.6, 0.5])
PHASE = 0.7 * np.arange(N)


def _AddPlant(builder):
    """The ETS-MARSE alone on the station's plant config (1 ms, SAP), finalized."""
    plant, _ = AddMultibodyPlant(DefaultPlantConfig("ets_marse"), builder)
    robot = AddRobot(plant, "ets_marse")
    plant.Finalize()
    return plant, robot


@pytest.fixture(scope="module")
def model():
    plant, robot = _AddPlant(DiagramBuilder())
    return plant, robot, VirtualDecompositionController(plant, robot)


def _RandomState(plant, robot, rng):
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    q = rng.uniform(lo, hi)
    return q, rng.uniform(-1.5, 1.5, N), rng.uniform(-3.0, 3.0, N)


def _InverseDynamics(plant, context, q, v, vdot):
    """CalcInverseDynamics with the plant's force elements (gravity and joint damping)."""
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, vdot, forces)


def _Step(system, context):
    """One forced update of ``system``'s discrete state in ``context``."""
    state = system.AllocateDiscreteVariables()
    system.CalcForcedDiscreteVariableUpdate(context, state)
    context.SetDiscreteState(state)


def test_chain_read_from_plant(model):
    plant, robot, vdc = model
    chain = vdc.chain
    assert chain.joint_names == tuple(f"joint_{i}" for i in range(1, 8))
    assert chain.link_names == tuple(f"link_{i}" for i in range(1, 8))
    theta, theta_a = vdc.NominalParameters()
    masses = {n: plant.GetBodyByName(n, robot).default_mass() for n in ("link_7", "ft_sensor", "handle")}
    assert theta[6, 0] == pytest.approx(sum(masses.values()))  # the tip's welded bodies lumped in
    for i in range(N):
        actuator = plant.get_joint_actuator(chain.actuator_index[i])
        assert theta_a[i, 0] == pytest.approx(actuator.default_reflected_inertia())
        assert chain.effort_limit[i] == actuator.effort_limit()
    assert theta_a[:, 2] == pytest.approx([0.5, 0.5, 0.05, 0.3, 0.05, 0.05, 0.05])


def test_true_parameters_reproduce_inverse_dynamics(model):
    """Zero tracking error (q_d = q, qdot_d = qdot, so V_r = V and the K_s, k_a terms vanish
    for any gains), the plant's parameters with its joint damping as k_v (Coulomb and offset
    zero): eq. 20 is the inverse dynamics, gravity included."""
    plant, robot, vdc = model
    context = plant.CreateDefaultContext()
    theta, theta_a = TrueParameters(plant, context, robot)
    rng = np.random.default_rng(2)
    for _ in range(8):
        q, v, vdot = _RandomState(plant, robot, rng)
        tau_id = _InverseDynamics(plant, context, q, v, vdot)
        x = np.r_[q, v]
        tau, _, _ = vdc.ComputeTorque(x, x, vdot, theta, theta_a)
        assert np.max(np.abs(tau - tau_id)) <= 1e-8 * np.max(np.abs(tau_id))
    # Through the system's own update (in the effort limits: no clipping).
    q, v, vdot = Q0, 0.3 * np.ones(N), 0.5 * np.ones(N)
    context_c = vdc.CreateDefaultContext()
    vdc.GetInputPort("state").FixValue(context_c, np.r_[q, v])
    vdc.GetInputPort("desired_state").FixValue(context_c, np.r_[q, v])
    vdc.GetInputPort("desired_acceleration").FixValue(context_c, vdot)
    _Step(vdc, context_c)
    tau_id = _InverseDynamics(plant, context, q, v, vdot)
    tau = vdc.GetOutputPort("torque").Eval(context_c)
    assert np.max(np.abs(tau - tau_id)) <= 1e-8 * np.max(np.abs(tau_id))
    assert vdc.GetSaturationCount(context_c) == 0
    assert vdc.GetOutputPort("fault").Eval(context_c)[0] == 0.0


def test_adaptation_signal_is_the_regressor_transpose(model):
    """Eqs. 11 and 17 against eqs. 9, 13, 19, 20, through the virtual power: with
    V_r - V = J* (qdot_r - qdot), sum_i s_i . d theta_i + s_a . d theta_a =
    (qdot_r - qdot) . d tau for any parameter change (tau is affine in the parameters)."""
    plant, robot, vdc = model
    theta, theta_a = vdc.NominalParameters()
    rng = np.random.default_rng(5)
    lam = vdc.params.lambda_gain
    for _ in range(4):
        q, v, qdd_d = _RandomState(plant, robot, rng)
        q_d, v_d = q + rng.uniform(-0.1, 0.1, N), v + rng.uniform(-0.3, 0.3, N)
        x, x_d = np.r_[q, v], np.r_[q_d, v_d]
        tau0, s, s_a = vdc.ComputeTorque(x, x_d, qdd_d, theta, theta_a)
        d, d_a = 0.01 * rng.normal(size=theta.shape), 0.01 * rng.normal(size=theta_a.shape)
        tau1, _, _ = vdc.ComputeTorque(x, x_d, qdd_d, theta + d, theta_a + d_a)
        power = (v_d + lam * (q_d - q) - v) @ (tau1 - tau0)
        assert np.sum(s * d) + np.sum(s_a * d_a) == pytest.approx(power, rel=1e-9, abs=1e-12)


def test_joint_regressor_is_taken_at_the_required_velocity(model):
    """Eqs. 14-15 and 17: Y_ai = [qddot_ir, tanh(qdot_ir / eps), qdot_ir, 1] at the required
    velocity qdot_r = qdot_d + lambda (q_d - q) (eq. 7) and acceleration qddot_r = qddot_d +
    lambda (qdot_d - qdot), not at the measured qdot: the torque's change per unit k_c, k_v
    (and J_m, c) of each joint is that entry of Y_ai, and s_a = Y_ai (qdot_r - qdot). The
    velocities are within a few eps of 0 and qdot_r differs from qdot, so the smooth sign and
    the viscous term differ between the two."""
    plant, robot, vdc = model
    theta, theta_a = vdc.NominalParameters()
    lam, eps = vdc.params.lambda_gain, vdc.params.coulomb_velocity
    rng = np.random.default_rng(11)
    q = Q0 + rng.uniform(-0.1, 0.1, N)
    v = np.where(np.arange(N) % 2 == 0, 0.012, -0.015) + rng.uniform(-0.002, 0.002, N)
    q_d = q + rng.uniform(-0.001, 0.001, N)
    v_d = -v + rng.uniform(-0.003, 0.003, N)  # qdot_r of the other sign than qdot
    qdd_d = rng.uniform(-1.0, 1.0, N)
    x, x_d = np.r_[q, v], np.r_[q_d, v_d]
    vr = v_d + lam * (q_d - q)  # eq. 7
    ar = qdd_d + lam * (v_d - v)
    expected = np.column_stack([ar, np.tanh(vr / eps), vr, np.ones(N)])
    assert np.abs(np.tanh(vr / eps) - np.tanh(v / eps)).min() > 0.5  # qdot would differ
    assert np.abs(vr - v).min() > 0.01
    tau0, _, s_a = vdc.ComputeTorque(x, x_d, qdd_d, theta, theta_a)
    np.testing.assert_allclose(s_a, expected * (vr - v)[:, None], rtol=1e-12, atol=1e-15)  # eq. 17
    for k in range(4):  # [J_m, k_c, k_v, c]: tau is affine in theta_a, joint by joint
        d_a = np.zeros_like(theta_a)
        d_a[:, k] = 1.0
        tau1, _, _ = vdc.ComputeTorque(x, x_d, qdd_d, theta, theta_a + d_a)
        np.testing.assert_allclose(tau1 - tau0, expected[:, k], rtol=0, atol=1e-9, err_msg=str(k))


class _Sinusoids(LeafSystem):
    """q_d, qdot_d (desired_state) and qddot_d (desired_acceleration) of Q0 + AMP sin(w t + phi)."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("desired_state", 2 * N, self._State)
        self.DeclareVectorOutputPort("desired_acceleration", N, self._Acceleration)

    def _State(self, context, output):
        arg = OMEGA * context.get_time() + PHASE
        output.SetFromVector(np.r_[Q0 + AMP * np.sin(arg), AMP * OMEGA * np.cos(arg)])

    def _Acceleration(self, context, output):
        output.SetFromVector(-AMP * OMEGA**2 * np.sin(OMEGA * context.get_time() + PHASE))


def _Track(params, theta0, theta_a0, duration):
    """The ETS-MARSE under VDC on the sinusoids. The SDF's joints carry
    drake:controller_gains, so their actuators are PD-controlled and, with the plant's
    desired-state port unconnected, ignore the actuation port: the torque goes into the
    applied generalized force port (the plant's one instance). Returns (controller, its
    context, max |q - q_d| per 10 ms, samples with an estimate out of its bounds or a body
    not physically valid)."""
    builder = DiagramBuilder()
    plant, robot = _AddPlant(builder)
    vdc = builder.AddSystem(
        VirtualDecompositionController(
            plant, robot, params, initial_parameters=theta0, initial_joint_parameters=theta_a0
        )
    )
    source = builder.AddSystem(_Sinusoids())
    builder.Connect(plant.get_state_output_port(robot), vdc.GetInputPort("state"))
    builder.Connect(source.GetOutputPort("desired_state"), vdc.GetInputPort("desired_state"))
    builder.Connect(source.GetOutputPort("desired_acceleration"), vdc.GetInputPort("desired_acceleration"))
    builder.Connect(vdc.GetOutputPort("torque"), plant.get_applied_generalized_force_input_port())
    simulator = Simulator(builder.Build())
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(root)
    plant.SetPositions(plant_context, robot, Q0 + AMP * np.sin(PHASE))
    context = vdc.GetMyContextFromRoot(root)
    lower, upper, joint_lower, joint_upper = vdc.Bounds()
    errors, violations = [], 0
    for t in np.arange(1, round(duration / 0.01) + 1) * 0.01:
        simulator.AdvanceTo(t)
        q = plant.GetPositions(plant_context, robot)
        errors.append(np.max(np.abs(q - Q0 - AMP * np.sin(OMEGA * t + PHASE))))
        # Every 10 ms: every estimate in its bounds, every body physically valid.
        theta, theta_a = vdc.GetParameterArrays(context)
        inside = np.all((lower <= theta) & (theta <= upper))
        inside &= np.all((joint_lower <= theta_a) & (theta_a <= joint_upper))
        valid = all(M.IsPhysicallyValid() for M in vdc.EstimatedSpatialInertias(context))
        violations += not (inside and valid)
    return vdc, context, np.array(errors), violations


def test_plant_pd_is_not_in_the_loop():
    """With zero applied force and the desired-state port unconnected the robot sags under
    gravity: nothing but the controller's torque holds it in _Track."""
    builder = DiagramBuilder()
    plant, robot = _AddPlant(builder)
    simulator = Simulator(builder.Build())
    plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(plant_context, robot, Q0)
    simulator.AdvanceTo(0.2)
    assert np.max(np.abs(plant.GetPositions(plant_context, robot) - Q0)) > 0.01


def test_tracking_with_parameters_50_percent_off(model):
    plant, robot, nominal_vdc = model
    theta, theta_a = nominal_vdc.NominalParameters()
    factor = np.where(np.arange(N) % 2 == 0, 1.5, 0.5)[:, None]  # every body 50 % off
    theta0, theta_a0 = theta * factor, theta_a * np.array([0.5, 1.0, 0.5, 1.0])
    params = VdcParams()
    vdc, context, errors, violations = _Track(params, theta0, theta_a0, 3.0)
    frozen = VdcParams(rho=1e-9, rho_a=1e-9)
    _, _, errors_fixed, _ = _Track(frozen, theta0, theta_a0, 3.0)
    # Converges: the last second's error is a fraction of the first's and of the error
    # with the same wrong parameters held fixed.
    first, last, last_fixed = errors[:100].max(), errors[-100:].max(), errors_fixed[-100:].max()
    assert last < 0.005 and last < first / 10 and last < last_fixed / 3, (first, last, last_fixed)
    assert vdc.GetFaultCount(context) == 0
    assert violations == 0  # at every 10 ms sample
    estimate, estimate_a = vdc.GetParameterArrays(context)
    lower, upper, joint_lower, joint_upper = vdc.Bounds()
    assert np.all((lower <= estimate) & (estimate <= upper))
    assert np.all((joint_lower <= estimate_a) & (estimate_a <= joint_upper))
    assert np.any(np.abs(estimate - theta0) > 1e-6)  # it did adapt
    inertias = vdc.EstimatedSpatialInertias(context)
    assert all(M.IsPhysicallyValid() for M in inertias)
    estimates = vdc.GetParameterEstimates(context)
    assert np.array_equal(estimates["link_3"], estimate[2])
    assert np.array_equal(estimates["joints"]["joint_4"], estimate_a[3])
    # WriteParametersToPlant round-trips: the plant's parameters become the estimates (in
    # the 10 combinations a rigid body has), and its inverse dynamics is eq. 20's law.
    plant_context = plant.CreateDefaultContext()
    vdc.WriteParametersToPlant(plant, plant_context, context)
    written, _ = TrueParameters(plant, plant_context, robot)
    np.testing.assert_allclose(
        StandardParameters(written), StandardParameters(estimate), rtol=1e-12, atol=1e-15
    )
    q, v, vdot = Q0 + 0.1, 0.2 * np.ones(N), np.ones(N)
    x = np.r_[q, v]
    tau, _, _ = vdc.ComputeTorque(x, x, vdot, estimate, theta_a)
    tau_id = _InverseDynamics(plant, plant_context, q, v, vdot)
    assert np.max(np.abs(tau - tau_id)) <= 1e-8 * np.max(np.abs(tau_id))


@pytest.mark.parametrize(
    "field, value",
    [
        ("lambda_gain", 0.0),
        ("k_s", (30.0, 30.0, -1.0, 0.5, 0.5, 0.5)),
        ("k_a", 0.0),
        ("rho", -1.0),
        ("rho_a", (1.0, 0.0, 1.0, 1.0)),
        ("coulomb_velocity", 0.0),
        ("time_step", 0.0),
        ("bound_fraction", -0.5),
        ("lambda_gain", float("nan")),
    ],
)
def test_bad_params_refused(field, value):
    with pytest.raises(ValueError, match=field):
        VdcParams(**{field: value})


def test_bad_gain_shape_and_bounds_refused(model):
    plant, robot, vdc = model
    theta, theta_a = vdc.NominalParameters()
    with pytest.raises(ValueError, match="k_s"):
        VirtualDecompositionController(plant, robot, VdcParams(k_s=(1.0, 2.0)))
    lower, upper, joint_lower, joint_upper = vdc.Bounds()
    bad = lower.copy()
    bad[2, 0] = upper[2, 0] + 1.0
    with pytest.raises(ValueError, match=r"lower\[2\]\[0\] \(link_3, m\).*must be <= upper"):
        VirtualDecompositionController(plant, robot, lower=bad)
    bad_a = joint_upper.copy()
    bad_a[0, 2] = joint_lower[0, 2] - 1.0
    with pytest.raises(ValueError, match="joint_lower"):
        VirtualDecompositionController(plant, robot, joint_upper=bad_a)
    with pytest.raises(ValueError, match="initial_parameters"):
        VirtualDecompositionController(plant, robot, initial_parameters=theta * 3.0)
    invalid = theta.copy()
    invalid[1, 10:13] = [1e-3, 1e-3, 5e-3]  # Izz > Ixx + Iyy
    with pytest.raises(ValueError, match=r"initial_parameters\[1\] \(link_2\) is not a physically valid"):
        VirtualDecompositionController(plant, robot, initial_parameters=invalid)
    with pytest.raises(ValueError, match="7x13"):
        VirtualDecompositionController(plant, robot, upper=upper[:3])


def test_wrong_state_size_refused(model):
    _, _, vdc = model
    theta, theta_a = vdc.NominalParameters()
    with pytest.raises(ValueError, match="state"):
        vdc.ComputeTorque(np.zeros(13), np.zeros(14), np.zeros(7), theta, theta_a)
    context = vdc.CreateDefaultContext()
    with pytest.raises(RuntimeError, match="size=14"):
        vdc.GetInputPort("state").FixValue(context, np.zeros(13))


def test_nan_input_holds_last_torque(model):
    _, _, vdc = model
    context = vdc.CreateDefaultContext()
    state = vdc.GetInputPort("state")
    vdc.GetInputPort("desired_state").FixValue(context, np.r_[Q0 + 0.01, np.zeros(N)])
    # Unconnected desired_acceleration: zero.
    state.FixValue(context, np.r_[np.full(N, np.nan), np.zeros(N)])
    _Step(vdc, context)
    assert np.array_equal(vdc.GetOutputPort("torque").Eval(context), np.zeros(N))  # zero at first
    assert vdc.GetFaultCount(context) == 1 and vdc.GetOutputPort("fault").Eval(context)[0] == 1.0
    state.FixValue(context, np.r_[Q0, np.zeros(N)])
    _Step(vdc, context)
    good = vdc.GetOutputPort("torque").Eval(context).copy()
    estimates = vdc.GetOutputPort("parameters").Eval(context).copy()
    assert np.all(np.isfinite(good)) and np.any(good != 0.0)
    assert vdc.GetOutputPort("fault").Eval(context)[0] == 0.0
    state.FixValue(context, np.r_[Q0, np.full(N, np.inf)])
    _Step(vdc, context)
    assert np.array_equal(vdc.GetOutputPort("torque").Eval(context), good)  # held, finite
    assert np.array_equal(vdc.GetOutputPort("parameters").Eval(context), estimates)
    assert vdc.GetFaultCount(context) == 2 and vdc.GetOutputPort("fault").Eval(context)[0] == 1.0


def test_torque_saturation_counted(model):
    plant, robot, vdc = model
    context = vdc.CreateDefaultContext()
    vdc.GetInputPort("state").FixValue(context, np.r_[Q0, np.zeros(N)])
    vdc.GetInputPort("desired_state").FixValue(context, np.r_[Q0 + 1.0, 5.0 * np.ones(N)])
    _Step(vdc, context)
    _Step(vdc, context)
    tau = vdc.GetOutputPort("torque").Eval(context)
    limit = vdc.chain.effort_limit
    assert np.all(np.abs(tau) <= limit) and np.any(np.abs(tau) == limit)
    assert vdc.GetSaturationCount(context) == 2


def test_second_copy_in_one_plant():
    """The chain is found by model instance: a second, prefixed copy of the robot in the same
    plant (its q, v not at the start of the plant's) matches its rows of the inverse
    dynamics."""
    plant, _ = AddMultibodyPlant(DefaultPlantConfig("ets_marse"), DiagramBuilder())
    AddRobot(plant, "ets_marse", prefix="a")
    second = AddRobot(plant, "ets_marse", prefix="b")
    plant.Finalize()
    vdc = VirtualDecompositionController(plant, second)
    context = plant.CreateDefaultContext()
    theta, theta_a = TrueParameters(plant, context, second)
    rng = np.random.default_rng(3)
    q, v, vdot = rng.uniform(-0.3, 0.3, (3, 2 * N))
    q[N:] += Q0
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    tau_id = plant.CalcInverseDynamics(context, vdot, forces)
    x = np.r_[plant.GetPositions(context, second), plant.GetVelocities(context, second)]
    vdot_b = plant.GetVelocitiesFromArray(second, vdot)
    tau, _, _ = vdc.ComputeTorque(x, x, vdot_b, theta, theta_a)
    # The copies are not coupled: the second copy's rows of the inverse dynamics are its own.
    expected = plant.GetVelocitiesFromArray(second, tau_id)
    assert np.max(np.abs(tau - expected)) <= 1e-8 * np.max(np.abs(expected))
