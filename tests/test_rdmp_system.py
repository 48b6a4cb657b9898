"""ReversibleDmp: paper 000, eqs. 1-4 and 7-10, as a discrete Drake system."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from rehab_drake.common.config import LoadConfig
from rehab_drake.learning import fit_rdmp
from rehab_drake.models.lower_limb_pr4.exercises import KneeExtensionPath
from rehab_drake.models.lower_limb_pr4.kinematics import LowerLimbPr4Kinematics
from rehab_drake.systems import RdmpParams, ReversibleDmp

TS = 0.01


@pytest.fixture(scope="module")
def knee():
    t, pose = KneeExtensionPath()
    q = LowerLimbPr4Kinematics().inverse(pose)
    return t, q, fit_rdmp(q, TS)


_SIMULATORS = {}


def _context(dmp):
    """A context of ``dmp`` that ``_step`` advances with its own Simulator."""
    sim = Simulator(dmp)
    ctx = sim.get_mutable_context()
    _SIMULATORS[id(ctx)] = [sim, 0]
    return ctx


def _step(dmp, context, nu):
    """One periodic update of ``dmp`` with relative velocity ``nu`` (the one at t = k T_s)."""
    entry = _SIMULATORS[id(context)]
    dmp.get_input_port().FixValue(context, [nu])
    entry[1] += 1
    entry[0].AdvanceTo(entry[1] * TS)


def _phase(dmp, context):
    return dmp.GetOutputPort("phase").Eval(context)[0]


def _position(dmp, context):
    return dmp.GetOutputPort("position").Eval(context)


def test_ports_and_sizes(knee):
    dmp = ReversibleDmp(knee[2])
    assert dmp.num_input_ports() == 1 and dmp.get_input_port().size() == 1
    assert dmp.get_input_port().get_name() == "relative_velocity"
    sizes = {dmp.get_output_port(i).get_name(): dmp.get_output_port(i).size() for i in range(4)}
    assert sizes == {"phase": 1, "position": 4, "velocity": 4, "acceleration": 4}
    # outputs are state: no direct feedthrough, so a gate can close the loop
    assert not dmp.HasAnyDirectFeedthrough()


def test_forward_phase_is_the_canonical_exponential_and_ends_at_tau(knee):
    t, q, model = knee
    b = DiagramBuilder()
    dmp = b.AddSystem(ReversibleDmp(model))
    nu = b.AddSystem(ConstantVectorSource([1.0]))
    b.Connect(nu.get_output_port(), dmp.get_input_port())
    log = b.AddSystem(VectorLogSink(1, publish_period=TS))
    b.Connect(dmp.GetOutputPort("phase"), log.get_input_port())
    diagram = b.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(t[-1])
    data = log.FindLog(sim.get_context())
    times, x = data.sample_times(), data.data()[0]
    # the log at t_k reads the state after k updates: x(t_k) = exp(-alpha t_k / tau)
    np.testing.assert_allclose(x, np.exp(-2.0 * times / t[-1]), rtol=1e-12)
    assert x[-1] == pytest.approx(model.xf, rel=1e-12)
    assert np.exp(-2.0) == pytest.approx(model.xf)


def test_nu_minus_one_climbs_back_at_the_same_rate(knee):
    model = knee[2]
    dmp = ReversibleDmp(model)
    ctx = _context(dmp)
    dmp.SetState(ctx, 0.3)
    for _ in range(50):
        _step(dmp, ctx, -1.0)
    assert _phase(dmp, ctx) == pytest.approx(0.3 * np.exp(2.0 * 50 * TS / model.duration), rel=1e-12)
    for _ in range(50):
        _step(dmp, ctx, 1.0)
    assert _phase(dmp, ctx) == pytest.approx(0.3, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.one_of(st.floats(-1.0, 1.0), st.floats(allow_nan=True, allow_infinity=True)),
        min_size=1,
        max_size=300,
    )
)
def test_phase_stays_clipped_under_any_nu_sequence(nus):
    """Any nu, in range, far out of it, NaN or infinite: the phase stays in [x_f, x_0] and
    every output stays finite."""
    model = _shared_model()
    dmp = _shared_dmp()
    ctx = _context(dmp)
    for nu in nus:
        _step(dmp, ctx, nu)
        x = _phase(dmp, ctx)
        assert model.xf <= x <= model.x0
        for port in ("position", "velocity", "acceleration"):
            assert np.all(np.isfinite(dmp.GetOutputPort(port).Eval(ctx)))


_CACHE = {}


def _shared_model():
    if "model" not in _CACHE:
        t, pose = KneeExtensionPath()
        _CACHE["model"] = fit_rdmp(LowerLimbPr4Kinematics().inverse(pose), TS)
    return _CACHE["model"]


def _shared_dmp():
    if "dmp" not in _CACHE:
        _CACHE["dmp"] = ReversibleDmp(_shared_model())
    return _CACHE["dmp"]


def test_clipped_phase_has_zero_rate(knee):
    dmp = ReversibleDmp(knee[2])
    ctx = _context(dmp)
    for _ in range(5):
        _step(dmp, ctx, -1.0)  # pushing back past x_0
    assert _phase(dmp, ctx) == knee[2].x0
    np.testing.assert_array_equal(dmp.GetOutputPort("velocity").Eval(ctx), 0.0)
    np.testing.assert_array_equal(dmp.GetOutputPort("acceleration").Eval(ctx), 0.0)


def test_reversal_position_equals_the_demonstration_at_each_phase(knee):
    """Forward 40 %, back 20 %, forward to the end: y(x) = y_x(x) to 1e-12 m (the fit's
    own path; the fit is within 1e-7 of the range from the samples)."""
    t, q, model = knee
    dmp = ReversibleDmp(model)
    ctx = _context(dmp)
    n = len(t) - 1
    plan = [1.0] * int(0.4 * n) + [-1.0] * int(0.2 * n) + [1.0] * (n - int(0.2 * n))
    phases, positions = [], []
    for nu in plan:
        _step(dmp, ctx, nu)
        phases.append(_phase(dmp, ctx))
        positions.append(_position(dmp, ctx).copy())
    phases, positions = np.array(phases), np.array(positions)
    np.testing.assert_allclose(positions, model.position(phases), atol=1e-12)
    # and the demonstration's samples at those phases (through the fit)
    k = np.rint(-np.log(phases) * model.duration / (2.0 * TS)).astype(int)
    np.testing.assert_allclose(positions, q[k], atol=1e-6)
    assert phases[-1] == model.xf
    # it did go back
    assert phases[int(0.4 * n) + int(0.2 * n) - 1] > phases[int(0.4 * n) - 1]


def test_velocity_and_acceleration_follow_eqs_7_8_10(knee):
    """With nu changing every step (through two reversals), velocity and acceleration are
    eqs. 7-8 with x' from eq. 9 and x'' from eq. 10 (nu' = (nu_k - nu_{k-1}) / T_s), and
    the velocity is the position's time derivative (to the step's error)."""
    model = knee[2]
    dmp = ReversibleDmp(model)
    ctx = _context(dmp)
    dmp.SetState(ctx, 0.6)
    nus = np.cos(np.linspace(0, 3 * np.pi, 400))
    x, y, v, a = [], [], [], []
    for nu in nus:
        _step(dmp, ctx, nu)
        x.append(_phase(dmp, ctx))
        y.append(_position(dmp, ctx).copy())
        v.append(dmp.GetOutputPort("velocity").Eval(ctx).copy())
        a.append(dmp.GetOutputPort("acceleration").Eval(ctx).copy())
    x, y, v, a = map(np.array, (x, y, v, a))
    k = 2.0 / model.duration
    nu_prev = np.r_[1.0, nus[:-1]]
    xdot = -nus * k * x  # eq. 9
    xddot = -k * (nus * xdot + (nus - nu_prev) / TS * x)  # eq. 10
    f, f1, f2 = model.evaluate(x)
    np.testing.assert_allclose(v, model.k_s * f1 * xdot[:, None], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(
        a,
        model.k_s * (f2 * xdot[:, None] ** 2 + f1 * xddot[:, None]),
        rtol=1e-9,
        atol=1e-9 * np.abs(a).max(),
    )
    # nu held over a step changes the velocity by at most |nu_k - nu_{k-1}| (2.4 % here)
    v_mean = (y[1:] - y[:-1]) / TS
    np.testing.assert_allclose(v_mean, v[1:], atol=0.03 * np.abs(v).max())


def test_off_path_start_converges_with_K_and_D(knee):
    """Eq. 1 pulls a state started 1 cm off the path back, critically damped (K=1, D=2)."""
    model = knee[2]
    dmp = ReversibleDmp(model)
    ctx = _context(dmp)
    start = model.position(model.x0) + 0.01
    dmp.SetState(ctx, model.x0, position=start)
    errors = []
    for _ in range(1000):
        _step(dmp, ctx, 1.0)
        errors.append(_position(dmp, ctx) - model.position(_phase(dmp, ctx)))
    errors = np.array(errors)
    # e(t) = 0.01 (1 + t) exp(-t) for a critically damped start at rest relative to the path
    tt = (np.arange(1000) + 1) * TS
    np.testing.assert_allclose(errors[:, 0], 0.01 * (1 + tt) * np.exp(-tt), atol=1e-4)
    assert np.all(np.abs(errors[-1]) < 1e-5)


def test_off_path_acceleration_is_eq_1_with_its_stiffness_term(knee):
    """Eq. 1, y'' = y_x'' - D (y' - y_x') - K (y - y_x), on the acceleration output after an
    off-path start (K = 4, D = 3, so neither term is small): the -K e term is there, checked
    against the position and velocity outputs' own errors at every step."""
    model = knee[2]
    dmp = ReversibleDmp(model)
    ctx = _context(dmp)
    K, D = 4.0, 3.0
    dmp.SetGains(ctx, K=K, D=D)
    x0 = 0.7
    start = model.position(x0) + np.array([0.02, -0.01, 0.015, 0.005])
    dmp.SetState(ctx, x0, position=start)
    k = 2.0 / model.duration
    stiffness_share = []
    for _ in range(60):
        _step(dmp, ctx, 1.0)
        x = _phase(dmp, ctx)
        xdot = -k * x  # eq. 9 with nu = 1 held: x'' = -k x' (eq. 10, nu' = 0)
        f, f1, f2 = model.evaluate(x)
        path_v = model.k_s * f1 * xdot
        path_a = model.k_s * (f2 * xdot**2 + f1 * (-k * xdot))
        e = _position(dmp, ctx) - model.position(x)
        edot = dmp.GetOutputPort("velocity").Eval(ctx) - path_v
        a = dmp.GetOutputPort("acceleration").Eval(ctx)
        np.testing.assert_allclose(a, path_a - D * edot - K * e, rtol=0, atol=1e-9)
        stiffness_share.append(np.abs(K * e).max())
    assert min(stiffness_share) > 1e-3  # the -K e term is large against the tolerance


def test_nu_beyond_its_negative_limit_is_saturated_backward_and_counted(knee):
    """Run-time saturation of nu at -nu_max (eq. 9 with nu = -1): a fast backward nu = -3 moves
    the phase back by exactly one nominal step, not forward and not three steps."""
    dmp = ReversibleDmp(knee[2])
    ctx = _context(dmp)
    dmp.SetState(ctx, 0.5)
    _step(dmp, ctx, -3.0)
    assert _phase(dmp, ctx) == pytest.approx(0.5 * np.exp(2.0 * TS / knee[2].duration), rel=1e-12)
    assert _phase(dmp, ctx) > 0.5  # backward: the phase climbs toward x_0
    assert dmp.GetSaturationCount(ctx) == 1


def test_gains_are_numeric_parameters(knee):
    model = knee[2]
    dmp = ReversibleDmp(model)
    ctx = _context(dmp)
    dmp.SetGains(ctx, tau=2 * model.duration)  # half the nominal speed
    for _ in range(100):
        _step(dmp, ctx, 1.0)
    assert _phase(dmp, ctx) == pytest.approx(np.exp(-2.0 * 1.0 / (2 * model.duration)))
    with pytest.raises(ValueError, match="K"):
        dmp.SetGains(ctx, K=-1.0)


def test_non_finite_nu_holds_the_phase_and_is_counted(knee):
    dmp = ReversibleDmp(knee[2])
    ctx = _context(dmp)
    for _ in range(10):
        _step(dmp, ctx, 1.0)
    x = _phase(dmp, ctx)
    for nu in (np.nan, np.inf):
        _step(dmp, ctx, nu)
    assert _phase(dmp, ctx) == x
    assert np.all(np.isfinite(_position(dmp, ctx)))
    assert np.all(np.isfinite(dmp.GetOutputPort("acceleration").Eval(ctx)))
    assert dmp.GetFaultCount(ctx) == 2


def test_nu_beyond_its_limit_is_saturated_and_counted(knee):
    dmp = ReversibleDmp(knee[2])
    ctx = _context(dmp)
    dmp.SetState(ctx, 0.5)
    _step(dmp, ctx, 3.0)
    assert _phase(dmp, ctx) == pytest.approx(0.5 * np.exp(-2.0 * TS / knee[2].duration))
    assert dmp.GetSaturationCount(ctx) == 1


@pytest.mark.parametrize(
    "field, value",
    [("K", 0.0), ("D", -1.0), ("alpha_x", np.nan), ("tau", 0.0), ("time_step", 0.5), ("nu_max", 0)],
)
def test_params_reject_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        RdmpParams(**{field: value})


def test_construction_rejects_mismatched_model(knee):
    with pytest.raises(ValueError, match="alpha_x"):
        ReversibleDmp(knee[2], RdmpParams(alpha_x=3.0))
    with pytest.raises(ValueError, match="RdmpModel"):
        ReversibleDmp(np.zeros(3))
    dmp = ReversibleDmp(knee[2])
    with pytest.raises(ValueError, match="phase"):
        dmp.SetState(dmp.CreateDefaultContext(), 2.0)
    with pytest.raises(ValueError, match="size 4"):
        dmp.SetState(dmp.CreateDefaultContext(), 0.5, position=np.zeros(3))


def test_input_port_rejects_wrong_size(knee):
    dmp = ReversibleDmp(knee[2])
    with pytest.raises(Exception, match="size"):
        dmp.get_input_port().FixValue(dmp.CreateDefaultContext(), [1.0, 2.0])


def test_params_load_from_yaml():
    p = LoadConfig(RdmpParams, data="K: 2.0\ntau: 10.0\n")
    assert p == RdmpParams(K=2.0, tau=10.0)
    with pytest.raises(ValueError, match="K"):
        LoadConfig(RdmpParams, data="K: -2.0\n")
    with pytest.raises(ValueError, match="unknown field stiffness"):
        LoadConfig(RdmpParams, data="stiffness: 2.0\n")
