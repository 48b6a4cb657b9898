"""PhaseStoppingDmp: paper 001, eqs. 9-12 and 15-16, on a demonstrated 3-DOF ankle exercise."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from rehab_drake.learning import DmpModel, fit_dmp
from rehab_drake.models.ankle_3prs.exercises import WorkspacePoses
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics
from rehab_drake.systems import (
    CanonicalSystem,
    PhaseStoppingDmp,
    PhaseStoppingDmpParams,
    ReversibleDmp,
    phase_stop_nu,
)
from rehab_drake.systems.dmp import transformation_step

TS = 0.01
DURATION = 12.0
#: Reproduction error of the demonstrated ankle exercise (N = 100 kernels, 10 ms steps),
#: measured: at most 5.0e-5, 3.4e-5 and 1.15e-4 m on q1, q6 and q8 (RMS 7e-6, 4e-6 and
#: 1.2e-5 m), against ranges of 0.19, 0.17 and 0.12 m.
REPRODUCTION_TOL = 2e-4  # m


def _ankle_demo():
    """q1, q6, q8 (m) of a therapist's 3-DOF exercise: WorkspacePoses' sines in heave,
    pitch and roll, faded out over the last second and drifting to a raised, tilted end
    pose, so the demonstration starts and ends at rest (no velocity, no acceleration) with
    g != y_0 on every joint."""
    kin = Ankle3PrsKinematics()
    t = np.arange(0.0, DURATION + TS / 2, TS)
    s = np.clip(DURATION - t, 0.0, 1.0)
    fade_out = s**3 * (10 - 15 * s + 6 * s * s)  # quintic: at rest, no acceleration at the end
    u = t / DURATION
    drift = u**3 * (10 - 15 * u + 6 * u * u)
    poses = (
        kin.home_pose
        + (WorkspacePoses(t, kinematics=kin) - kin.home_pose) * fade_out[:, None]
        + drift[:, None] * np.array([0.03, 0.08, -0.1])
    )
    return t, kin.inverse(poses)


@pytest.fixture(scope="module")
def demo():
    t, q = _ankle_demo()
    return t, q, fit_dmp(q, TS)


class _Runner:
    """Steps a PhaseStoppingDmp with its own Simulator, one periodic update per call."""

    def __init__(self, dmp):
        self.dmp = dmp
        self.sim = Simulator(dmp)
        self.ctx = self.sim.get_mutable_context()
        self.k = 0
        self.error(0.0)

    def error(self, eps):
        self.dmp.GetInputPort("error_norm").FixValue(self.ctx, [eps])

    def step(self, eps=None, n=1):
        if eps is not None:
            self.error(eps)
        self.k += n
        self.sim.AdvanceTo(self.k * TS)

    def phase(self):
        return self.dmp.GetOutputPort("phase").Eval(self.ctx)[0]

    def position(self):
        return self.dmp.GetOutputPort("position").Eval(self.ctx).copy()

    def velocity(self):
        return self.dmp.GetOutputPort("velocity").Eval(self.ctx).copy()

    def rollout(self, steps, eps=0.0):
        """[phase, position] after each of ``steps`` updates, the initial ones first."""
        self.error(eps)
        x, y = [self.phase()], [self.position()]
        for _ in range(steps):
            self.step()
            x.append(self.phase())
            y.append(self.position())
        return np.array(x), np.array(y)


def test_ports_and_sizes(demo):
    dmp = PhaseStoppingDmp(demo[2])
    inputs = {dmp.get_input_port(i).get_name(): dmp.get_input_port(i).size() for i in range(2)}
    assert inputs == {"error_norm": 1, "measured_position": 3}
    outputs = {dmp.get_output_port(i).get_name(): dmp.get_output_port(i).size() for i in range(3)}
    assert outputs == {"phase": 1, "position": 3, "velocity": 3}
    assert not dmp.HasAnyDirectFeedthrough()
    assert dmp.params.beta_z == dmp.params.alpha_z / 4  # alpha_z = 4 beta_z (section 4.2)
    assert ".. pydrake_system::" in PhaseStoppingDmp.__doc__


def test_reproduces_the_demonstrated_ankle_exercise(demo):
    t, q, model = demo
    assert isinstance(model, DmpModel) and model.n_dof == 3 and np.all(model.scaled)
    run = _Runner(PhaseStoppingDmp(model))
    x, y = run.rollout(len(t) - 1)
    err = np.abs(y - q).max(axis=0)
    assert np.all(err < REPRODUCTION_TOL), err
    assert np.all(err < 1.5e-3 * np.ptp(q, axis=0)), err / np.ptp(q, axis=0)
    # after the phase has run out the DMP settles on the goal
    run.step(n=1500)
    np.testing.assert_allclose(run.position(), model.g, atol=1e-7)
    assert np.abs(run.velocity()).max() < 1e-7


def test_zero_error_gives_the_nominal_duration(demo):
    model = demo[2]
    dmp = PhaseStoppingDmp(model)
    run = _Runner(dmp)
    x, _ = run.rollout(round(DURATION / TS) + 5)
    k = np.arange(x.size)
    np.testing.assert_allclose(x[:-6], np.exp(-2.0 * k[:-6] * TS / DURATION), rtol=1e-12)
    first_end = int(np.flatnonzero(x <= model.xf * (1 + 1e-12))[0])
    assert abs(first_end - DURATION / TS) <= 1
    assert dmp.IsFinished(run.ctx) and dmp.GetRelativeVelocity(run.ctx) == 1.0


@pytest.mark.parametrize("eps", [0.5, 3.0])
def test_constant_error_slows_the_phase_by_exactly_nu(demo, eps):
    model = demo[2]
    params = PhaseStoppingDmpParams(alpha_px=2.0)
    nu = 1.0 / (1.0 + 2.0 * eps)
    assert phase_stop_nu(eps, 2.0) == nu
    slow = _Runner(PhaseStoppingDmp(model, params))
    x, y = slow.rollout(400, eps)
    # paper 001, eq. 15: tau x' = -alpha_x x / (1 + alpha_px eps), exactly over each step
    rate = np.log(x[1:] / x[:-1]) / (-model.alpha_x * TS / model.duration)
    np.testing.assert_allclose(rate, nu, rtol=1e-9)
    assert slow.dmp.GetRelativeVelocity(slow.ctx) == pytest.approx(nu, rel=1e-15)
    # time scaling: the slowed DMP passes the nominal one's positions at the same phases
    nominal = _Runner(PhaseStoppingDmp(model))
    m = round(1.0 / nu)  # nu = 1/2 and 1/7: m slow steps span one nominal step
    xn, yn = nominal.rollout(400 // m)
    np.testing.assert_allclose(x[::m], xn, rtol=1e-12)
    np.testing.assert_allclose(y[::m], yn, atol=3e-5)  # within the integration error


def test_large_error_nearly_stops_the_phase_and_it_resumes(demo):
    model = demo[2]
    run = _Runner(PhaseStoppingDmp(model))
    run.step(0.0, n=300)
    x1, y1 = run.phase(), run.position()
    run.step(1e6, n=200)  # 2 s with nu = 1e-6
    x2, y2 = run.phase(), run.position()
    assert abs(x2 - x1) < 1e-5 * x1
    assert np.abs(y2 - y1).max() < 1e-6
    assert np.abs(run.velocity()).max() < 1e-6
    run.step(0.0)
    x3 = run.phase()
    assert x3 == pytest.approx(x2 * math.exp(-model.alpha_x * TS / model.duration), rel=1e-12)
    run.step(0.0, n=99)
    assert run.phase() < 0.97 * x2 and np.abs(run.velocity()).max() > 1e-3


def test_a_new_goal_scales_the_amplitude(demo):
    t, q, model = demo
    base = _Runner(PhaseStoppingDmp(model)).rollout(len(t) - 1)[1]
    goal = model.y0 + 2.0 * (model.g - model.y0)
    scaled = _Runner(PhaseStoppingDmp(model, goal=goal)).rollout(len(t) - 1)[1]
    # eq. 12's D = diag(g - y_0): twice the displacement, the same shape
    np.testing.assert_allclose(scaled - model.y0, 2.0 * (base - model.y0), atol=1e-10)
    # the same through a Context parameter
    dmp = PhaseStoppingDmp(model)
    run = _Runner(dmp)
    dmp.SetGoal(run.ctx, goal)
    np.testing.assert_allclose(run.rollout(len(t) - 1)[1], scaled, atol=1e-12)


def test_a_demonstration_that_returns_home_is_not_scaled():
    t = np.arange(0.0, 6.0 + TS / 2, TS)
    u = t / t[-1]
    q = np.stack([0.05 * np.sin(np.pi * u) ** 2, 0.02 * u**3 * (10 - 15 * u + 6 * u * u)], axis=1)
    model = fit_dmp(q, TS)
    assert model.scaled.tolist() == [False, True]
    y = _Runner(PhaseStoppingDmp(model)).rollout(len(t) - 1)[1]
    assert np.abs(y - q).max() < 1e-4


@pytest.mark.parametrize("bad", [math.nan, -1.0, math.inf, -math.inf])
def test_bad_error_holds_the_dmp_and_is_counted(demo, bad):
    dmp = PhaseStoppingDmp(demo[2])
    run = _Runner(dmp)
    run.step(0.0, n=150)
    x, y = run.phase(), run.position()
    run.step(bad, n=10)
    assert run.phase() == x and np.array_equal(run.position(), y)
    assert np.all(np.isfinite(run.velocity())) and np.abs(run.velocity()).max() == 0.0
    assert dmp.GetFaultCount(run.ctx) == 10 and dmp.GetRelativeVelocity(run.ctx) == 0.0
    run.step(0.0, n=10)
    assert run.phase() < x and dmp.GetFaultCount(run.ctx) == 10
    assert np.all(np.isfinite(run.position()))


def test_position_coupling_of_eq_16_pulls_toward_the_measured_position(demo):
    model = demo[2]
    dmp = PhaseStoppingDmp(model, PhaseStoppingDmpParams(alpha_py=50.0))
    run = _Runner(dmp)
    target = model.y0 + np.array([0.01, -0.01, 0.005])
    dmp.GetInputPort("measured_position").FixValue(run.ctx, target)
    run.step(1e9, n=300)  # phase stopped: only the coupling moves q
    np.testing.assert_allclose(run.position(), target, atol=1e-5)
    dmp.GetInputPort("measured_position").FixValue(run.ctx, [math.nan] * 3)
    run.step(n=3)
    assert dmp.GetFaultCount(run.ctx) == 3 and np.all(np.isfinite(run.position()))


def test_one_canonical_system_for_both_dmps(demo):
    from rehab_drake.learning import fit_rdmp

    t, q, model = demo
    dmp = PhaseStoppingDmp(model)
    assert isinstance(dmp.canonical, CanonicalSystem)
    run = _Runner(dmp)
    run.step(0.4, n=120)
    cs = CanonicalSystem.Nominal(model.alpha_x)
    x = 1.0
    for _ in range(120):
        x = cs.step(x, 1.0 / 1.4, 1.0, model.alpha_x / model.duration, TS).x
    assert run.phase() == x  # bit for bit
    rdmp = ReversibleDmp(fit_rdmp(q[:, :1], TS, n_basis=200))
    sim = Simulator(rdmp)
    rdmp.get_input_port().FixValue(sim.get_mutable_context(), [1.0 / 1.4])
    sim.AdvanceTo(120 * TS)
    assert rdmp.GetOutputPort("phase").Eval(sim.get_context())[0] == x


def test_canonical_system_clips_and_checks():
    cs = CanonicalSystem.Nominal(2.0)
    end = cs.step(cs.xf * 1.001, 1.0, 1.0, 2.0, 0.1)
    assert end.x == cs.xf and end.clipped and end.xdot == 0.0 and end.xddot == 0.0
    start = cs.step(0.999, -1.0, -1.0, 2.0, 0.1)
    assert start.x == 1.0 and start.clipped
    assert cs.time_at(cs.phase_at(3.0, 10.0, 0.5), 10.0, 0.5) == pytest.approx(3.0)
    with pytest.raises(ValueError, match="xf"):
        CanonicalSystem(alpha_x=1.0, xf=2.0)
    with pytest.raises(ValueError, match="epsilon"):
        phase_stop_nu(-1.0, 1.0)


@pytest.mark.parametrize(
    "field, value",
    [
        ("alpha_z", 0.0),
        ("alpha_z", math.nan),
        ("alpha_x", -1.0),
        ("alpha_px", -0.1),
        ("alpha_px", math.inf),
        ("alpha_py", -1.0),
        ("tau", 0.0),
        ("time_step", 0.5),
        ("time_step", 0.0),
    ],
)
def test_bad_params_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PhaseStoppingDmpParams(**{field: value})


def test_bad_construction_raises(demo):
    t, q, model = demo
    with pytest.raises(ValueError, match="alpha_z"):
        PhaseStoppingDmp(model, PhaseStoppingDmpParams(alpha_z=30.0))
    with pytest.raises(ValueError, match="alpha_x"):
        PhaseStoppingDmp(model, PhaseStoppingDmpParams(alpha_x=3.0))
    with pytest.raises(ValueError, match="DmpModel"):
        PhaseStoppingDmp("not a model")
    with pytest.raises(ValueError, match="goal"):
        PhaseStoppingDmp(model, goal=[0.0, 0.0])
    with pytest.raises(ValueError, match="start"):
        PhaseStoppingDmp(model, start=[0.0, math.nan, 0.0])
    dmp = PhaseStoppingDmp(model)
    ctx = dmp.CreateDefaultContext()
    with pytest.raises(ValueError, match="phase"):
        dmp.SetState(ctx, phase=2.0)
    with pytest.raises(ValueError, match="tau"):
        dmp.SetTau(ctx, -1.0)
    with pytest.raises(ValueError, match="goal"):
        dmp.SetGoal(ctx, [math.inf, 0.0, 0.0])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dt": 0.0}, "dt"),
        ({"n_basis": 1}, "n_basis"),
        ({"alpha_z": -1.0}, "alpha_z"),
        ({"alpha_x": 0.0}, "alpha_x"),
        ({"width_scale": 0.0}, "width_scale"),
        ({"ridge": -1.0}, "ridge"),
    ],
)
def test_fit_dmp_rejects_bad_input(demo, kwargs, match):
    q = demo[1]
    args = {"dt": TS, **kwargs}
    with pytest.raises(ValueError, match=match):
        fit_dmp(q, **args)


def test_fit_dmp_rejects_bad_data():
    with pytest.raises(ValueError, match="finite"):
        fit_dmp(np.array([0.0, math.nan, 1.0, 2.0]), TS)
    with pytest.raises(ValueError, match="3 samples"):
        fit_dmp(np.zeros((2, 3)), TS)


@pytest.mark.parametrize("s", [1e-9, 1e-4, 0.01, 0.3, 2.0])
def test_transformation_step_is_the_matrix_exponential(s):
    from scipy.linalg import expm

    az, tau = 25.0, 1.5
    m = np.zeros((4, 4))
    m[0, 1] = 1.0 / tau
    m[1, :3] = -az * az / 4 / tau, -az / tau, 1.0 / tau
    m[2, 3] = 1.0 / s
    e = expm(m * s)
    phi, g0, g1 = transformation_step(az, az / 4, tau, s)
    np.testing.assert_allclose(phi, e[:2, :2], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(g0, e[:2, 2], rtol=1e-10, atol=1e-300)
    np.testing.assert_allclose(g1, e[:2, 3], rtol=1e-8, atol=1e-300)


def test_relative_velocity_input_holds_and_scales_the_dmp(demo):
    """The optional relative velocity multiplies eq. 15's nu: 0 holds phase and joints,
    0.5 runs the phase at half speed, a value outside [0, 1] holds and is counted."""
    model = demo[2]

    def run(nu_ext, steps=30):
        r = _Runner(PhaseStoppingDmp(model, PhaseStoppingDmpParams()))
        r.dmp.GetInputPort("relative_velocity").FixValue(r.ctx, [nu_ext])
        x0, q0 = r.phase(), r.position()
        r.step(n=steps)
        return r, x0, q0

    nominal, x0, _ = run(1.0)
    half, _, _ = run(0.5)
    assert np.log(half.phase()) == pytest.approx(0.5 * np.log(nominal.phase()), rel=1e-12)
    assert nominal.phase() < x0
    for nu_ext, faults in ((0.0, 0), (1.5, 30), (float("nan"), 30)):  # one per update
        r, x0, q0 = run(nu_ext)
        assert r.phase() == x0 and np.array_equal(r.position(), q0)
        assert r.dmp.GetFaultCount(r.ctx) == faults


def test_repetitions_restart_the_phase_and_continue_the_joints():
    """PhaseStoppingDmpParams.repetitions: the phase jumps back to 1 when it has run out and
    the joints go on from where they are, without a jump."""
    ts, duration = 0.01, 2.0
    t = np.arange(0.0, duration + ts / 2, ts)
    model = fit_dmp((0.05 * np.sin(np.pi * t / duration) ** 2)[:, None], ts, n_basis=30)
    b = DiagramBuilder()
    dmp = b.AddSystem(PhaseStoppingDmp(model, PhaseStoppingDmpParams(repetitions=3)))
    b.Connect(b.AddSystem(ConstantVectorSource([0.0])).get_output_port(), dmp.GetInputPort("error_norm"))
    log_x = LogVectorOutput(dmp.GetOutputPort("phase"), b, ts)
    log_q = LogVectorOutput(dmp.GetOutputPort("position"), b, ts)
    sim = Simulator(b.Build())
    sim.AdvanceTo(3 * duration + 0.5)
    context = dmp.GetMyContextFromRoot(sim.get_context())
    assert dmp.GetRepetition(context) == 2 and dmp.IsFinished(context)
    x = log_x.FindLog(sim.get_context()).data()[0]
    q = log_q.FindLog(sim.get_context()).data()[0]
    assert np.flatnonzero(np.diff(x) > 0).size == 2  # two restarts
    assert np.abs(np.diff(q)).max() < 0.05 * np.pi / duration * ts * 1.5  # no jump
    for r in range(3):  # each repetition reproduces the bump
        k = slice(int(r * (duration / ts + 1)), int((r + 1) * (duration / ts + 1)))
        assert abs(q[k].max() - 0.05) < 2e-3
    with pytest.raises(ValueError, match="repetitions"):
        PhaseStoppingDmpParams(repetitions=0)


def test_contexts_stepped_in_turn_match_each_stepped_alone(demo):
    """The kernel sums are memoised on the last phase (the system's, not a context's):
    two contexts of one DMP stepped in turn, at different paces, give bit for bit what each
    gives alone, and a SetState jump between steps changes nothing either."""
    model = demo[2]
    shared = PhaseStoppingDmp(model)
    a, b = _Runner(shared), _Runner(shared)
    a.error(0.0)
    b.error(0.7)
    xa, ya, xb, yb = [], [], [], []
    for k in range(300):
        a.step()
        b.step()
        if k == 150:
            shared.SetState(b.ctx, phase=0.6)
        xa.append(a.phase())
        ya.append(a.position())
        xb.append(b.phase())
        yb.append(b.position())
    alone_a, alone_b = _Runner(PhaseStoppingDmp(model)), _Runner(PhaseStoppingDmp(model))
    alone_b.error(0.7)
    for k in range(300):
        alone_a.step()
        alone_b.step()
        if k == 150:
            alone_b.dmp.SetState(alone_b.ctx, phase=0.6)
        assert alone_a.phase() == xa[k] and np.array_equal(alone_a.position(), ya[k])
        assert alone_b.phase() == xb[k] and np.array_equal(alone_b.position(), yb[k])
