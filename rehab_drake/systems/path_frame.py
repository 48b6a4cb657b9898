"""The path frame of paper 003 (eqs. 5-9): tangent, normal, the task-frame error and the
contouring error along a desired planar path, and the circle of eq. 25 as a trajectory."""

import dataclasses as dc
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer
from pydrake.trajectories import PiecewisePolynomial, Trajectory

from rehab_drake.common.validation import check_in_range, check_int

__all__ = ["CirclePath", "PathFrame", "PathFrameParams"]


def CirclePath(A: float = 0.1, omega: float = 2 * math.pi, cycles: int = 20, knots_per_cycle: int = 200):
    """The circle of paper 003 eq. 25, x_d = A (1 - cos(omega t)), y_d = A sin(omega t), over
    t in [0, cycles 2 pi / omega], as a PiecewisePolynomial (2 rows).

    It starts at the origin moving along +y around the centre (A, 0), turning clockwise (about
    -z). A C2 cubic spline (``CubicWithContinuousSecondDerivatives``) through the exact points
    at ``knots_per_cycle`` knots per cycle with the exact end velocities. Its error against
    eq. 25, measured with the defaults: 2.5e-10 m, 1.6e-7 m/s, 3.3e-4 m/s^2 (1e-4 of A omega^2);
    it falls as h^4, h^3, h^2 in the knot gap h. A ``FunctionHandleTrajectory`` with analytic
    derivatives would be exact, but calls back into Python at each evaluation (3.5x slower,
    measured); the spline runs in C++, also inside a ``TrajectorySource``.
    """
    check_in_range("A", A, 0.0, 1.0, "m", lo_open=True)
    check_in_range("omega", omega, 0.0, 100.0, "rad/s", lo_open=True)
    check_int("cycles", cycles, 1, 10000)
    check_int("knots_per_cycle", knots_per_cycle, 8, 100000)
    t = np.linspace(0.0, cycles * 2 * math.pi / omega, cycles * knots_per_cycle + 1)
    x = np.vstack([A * (1 - np.cos(omega * t)), A * np.sin(omega * t)])
    v = A * omega * np.vstack([np.sin(omega * t), np.cos(omega * t)])
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(t, x, v[:, :1], v[:, -1:])


@dc.dataclass(frozen=True)
class PathFrameParams:
    """Checks of the path at construction (the paper has none; these are choices).

    Attributes:
        min_speed: the least path speed |dX_od/dt| allowed on the path, m/s, in (0, 10]:
            the tangent of eq. 5 is undefined where the path stops.
        check_step: the grid on which the path is checked, s, in (0, 0.1].
    """

    min_speed: float = 1e-3
    check_step: float = 1e-3

    def __post_init__(self):
        check_in_range("min_speed", self.min_speed, 0.0, 10.0, "m/s", lo_open=True)
        check_in_range("check_step", self.check_step, 0.0, 0.1, "s", lo_open=True)


def _CheckPath(path, params: PathFrameParams):
    if not isinstance(path, Trajectory):
        raise ValueError(f"path must be a pydrake Trajectory, got {type(path)}")
    if path.cols() != 1 or path.rows() not in (2, 3):
        raise ValueError(
            f"path must have 2 rows (x, y) or 3 (z constant) and 1 column, got {path.rows()}x{path.cols()}"
        )
    t0, t1 = path.start_time(), path.end_time()
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise ValueError(f"path must span a finite time interval, got [{t0}, {t1}] s")
    if not path.has_derivative():
        raise ValueError("path must provide derivatives (for a FunctionHandleTrajectory: set_derivative)")
    t = np.linspace(t0, t1, int(math.ceil((t1 - t0) / params.check_step)) + 1)
    try:
        x, v, a = (path.vector_values(t), *(path.MakeDerivative(k).vector_values(t) for k in (1, 2)))
    except RuntimeError as err:
        raise ValueError(f"path must give its value and first two derivatives: {err}") from err
    bad = ~np.all(np.isfinite(np.vstack([x, v, a])), axis=0)
    if bad.any():
        raise ValueError(f"path is not finite at t = {t[np.argmax(bad)]:.6g} s")
    if path.rows() == 3 and np.ptp(x[2]) > 1e-9:
        raise ValueError(
            f"a 3-row path must keep z constant (the plane's path), z varies by {np.ptp(x[2]):.3g} m"
        )
    speed = np.hypot(v[0], v[1])
    if speed.min() < params.min_speed:
        k, j = int(np.argmax(speed < params.min_speed)), int(np.argmin(speed))
        raise ValueError(
            f"path speed |dX_od/dt| falls below min_speed = {params.min_speed:g} m/s at t = {t[k]:.6g} s "
            f"(lowest {speed[j]:.3g} m/s at t = {t[j]:.6g} s): the tangent m of eq. 5 is undefined there"
        )


class PathFrame(LeafSystem):
    """The task frame along a desired planar path X_od and the errors in it (paper 003 eqs. 5-9).

    .. pydrake_system::

        name: PathFrame
        input_ports:
        - position
        - velocity
        - path_time (optional)
        - path_rate (optional)
        output_ports:
        - desired_position
        - desired_velocity
        - rotation
        - task_error
        - task_error_rate
        - contouring_error
        - rotation_and_errors

    The path is evaluated at the path time tau: the ``path_time`` input (1) if connected
    (a path whose timing a learner changes), else the context time; ``path_rate`` (1) is
    dtau/dt (default 1, read only with ``path_time``). With X' = dX_od/dtau:

    - ``desired_position`` X_od(tau) (2) and ``desired_velocity`` X' dtau/dt (2);
    - ``rotation`` R = [m^T; n^T] (2x2, row-major: [m_x, m_y, n_x, n_y]) with the tangent
      m = X'/|X'| (eq. 5) and the left normal n = [-m_y, m_x] (m turned by +90 degrees);
    - ``task_error`` e = [e_t, e_n] = R e_o (eqs. 7, 9), e_t = m . e_o, e_n = n . e_o, with
      e_o = X - X_od (eq. 3, as printed; X the measured ``position``, 2);
    - ``task_error_rate`` de/dt = R_dot e_o + R de_o/dt (2), de_o/dt = X_dot - X' dtau/dt
      (X_dot the measured ``velocity``, 2), R_dot e_o = w dtau/dt [e_n, -e_t] with
      w = (x' y'' - y' x'') / |X'|^2 the path's turning rate (m' = w n, n' = -w m);
    - ``contouring_error`` e_c = e_n (1), eq. 8's first-order approximation of eq. 4
      (exact distance - e_n = e_t^2 / (2 radius) + O(|e|^3));
    - ``rotation_and_errors`` [rotation (4), task_error (2), task_error_rate (2)] (8): the
      three a controller reads every step, computed in one call (a diagram splits it with a
      Demultiplexer: one evaluation of Python a step instead of three).

    Choices. Eq. 6 prints R = [m, n, p] with m, n, p as columns and e = R e_o (eq. 7): that
    maps task coordinates into the world, the wrong way round; R here has m and n as rows, so
    e = R e_o holds as printed. Eq. 5's normal n = m_dot / |m_dot| is undefined where the path
    is straight and flips at inflections; the left normal is defined everywhere, gives
    det R = +1 (the binormal p = m x n = +z) and equals m_dot/|m_dot| where the path turns
    counter-clockwise. Eq. 25's circle turns clockwise: there n = -m_dot/|m_dot| points out of
    the circle and e_n > 0 outside it, the opposite sign to the paper's e_n. The sign of n
    leaves eqs. 13-20 unchanged in the world: with S = diag(1, -1), e -> S e, K, D -> S K S
    (eq. 20) and u -> S u, so R^T u is the same. m follows the path's own direction X'(tau),
    so a stopped or reversed path time (dtau/dt <= 0) keeps the frame. Outside the path's span
    the path holds its end: tau is clamped to [start, end], X' and w are taken as 0 (desired
    velocity 0) and R stays at the end's frame. A non-finite input (position, velocity,
    path_time, path_rate) raises a RuntimeError naming the port: a stop, not a made-up
    error. At construction the path is checked on a ``check_step`` grid: 2 rows (or 3 with z
    constant, z dropped), finite, derivatives to order 2, speed >= ``min_speed`` (the error
    names the time). Direct feedthrough, no state; each output declares exactly what it
    reads (desired_position and rotation neither input X nor X_dot), so a controller fed by
    the measured state forms no algebraic loop. Float only: the path is a float Trajectory.

    Args:
        path: a pydrake Trajectory of X_od (2 rows, or 3 with constant z; 1 column) with
            derivatives (PiecewisePolynomial, BezierCurve, FunctionHandleTrajectory with
            set_derivative, ...); e.g. ``CirclePath()``.
        params: see PathFrameParams.
        sample_period: optional, s (> 0): the frame is tabulated at construction at the path
            times k sample_period in the span (the same formulas on the path's values and
            derivatives there), and a path time that is exactly one of them reads its row
            instead of evaluating the path (a controller's samples: 3 evaluations of the path
            fewer per step). Other times are evaluated as without it. Speed only.

    References:
        Paper 003 (H-MAN path learning, 2021), sections 2.2.1-2.2.2, eqs. 3-9, used by eqs. 13-20.
    """

    def __init__(self, path, params: PathFrameParams = PathFrameParams(), sample_period=None):
        super().__init__()
        if not isinstance(params, PathFrameParams):
            raise ValueError(f"params must be a PathFrameParams, got {type(params)}")
        _CheckPath(path, params)
        self._path, self._params = path.Clone(), params
        self._span = (path.start_time(), path.end_time())
        self._table, self._sample_period, self._k0 = None, None, 0
        if sample_period is not None:
            h = check_in_range("sample_period", sample_period, 0.0, 1.0, "s", lo_open=True)
            self._sample_period = float(h)
            self._k0, self._table = _FrameTable(self._path, self._span, self._sample_period)
        self._position = self.DeclareVectorInputPort("position", 2)
        self._velocity = self.DeclareVectorInputPort("velocity", 2)
        self._path_time = self.DeclareVectorInputPort("path_time", 1)
        self._path_rate = self.DeclareVectorInputPort("path_rate", 1)
        ports = (self._position, self._velocity, self._path_time, self._path_rate)
        pos, vel, tau, rate = (self.input_port_ticket(p.get_index()) for p in ports)
        self._frame = self.DeclareCacheEntry(
            "path frame [X_od, X', m, n, w]",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(9)), calc=self._calc_cache),
            prerequisites_of_calc={self.time_ticket(), tau},
        )
        frame = self._frame.ticket()
        self.DeclareVectorOutputPort(
            "rotation_and_errors",
            8,
            lambda c, o: o.SetFromVector(self._rotation_and_errors(c)),
            prerequisites_of_calc={self.time_ticket(), tau, rate, pos, vel},
        )
        for name, size, calc, needs in (
            ("desired_position", 2, lambda f, c: f[:2], {frame}),
            ("desired_velocity", 2, lambda f, c: f[2:4] * self._rate(c), {frame, rate}),
            ("rotation", 4, lambda f, c: f[4:8], {frame}),
            ("task_error", 2, lambda f, c: self._error(f, c), {frame, pos}),
            ("task_error_rate", 2, self._error_rate, {frame, rate, pos, vel}),
            ("contouring_error", 1, lambda f, c: self._error(f, c)[1:], {frame, pos}),
        ):
            self.DeclareVectorOutputPort(
                name,
                size,
                lambda c, o, calc=calc: o.SetFromVector(calc(self._frame.Eval(c), c)),
                prerequisites_of_calc=needs,
            )

    @property
    def path(self) -> Trajectory:
        return self._path

    @property
    def params(self) -> PathFrameParams:
        return self._params

    @property
    def sample_period(self):
        """The tabulated sample period, s (None: no table)."""
        return self._sample_period

    def CalcFrame(self, path_time: float):
        """(X_od (2), X' = dX_od/dtau (2), R (2, 2), w) at a path time, held outside the span."""
        f = self._frame_at(path_time).copy()
        return f[:2], f[2:4], f[4:8].reshape(2, 2), float(f[8])

    def CalcFrameVector(self, path_time: float) -> list:
        """CalcFrame's values as one list of floats [X_od (2), X' (2), m (2), n (2), w]."""
        return self._frame_at(path_time).tolist()

    def _frame_at(self, tau: float) -> np.ndarray:
        """[X_od, X', m, n, w] at path time tau (9; a table row: do not change it)."""
        if self._table is not None:
            k = round(tau / self._sample_period)
            j = k - self._k0
            if 0 <= j < len(self._table) and k * self._sample_period == tau:
                return self._table[j]
        t = min(max(tau, self._span[0]), self._span[1])
        d1 = self._path.EvalDerivative(t, 1)[:2, 0]
        d2 = self._path.EvalDerivative(t, 2)[:2, 0]
        m = d1 / math.hypot(d1[0], d1[1])
        w = (d1[0] * d2[1] - d1[1] * d2[0]) / (d1 @ d1)
        if t != tau:  # the path holds its end
            d1, w = np.zeros(2), 0.0
        return np.concatenate([self._path.value(t)[:2, 0], d1, m, [-m[1], m[0], w]])

    def _read(self, port, context) -> list:
        value = port.Eval(context).tolist()
        # one test on the sum, then each value only if it is not finite (or overflowed)
        if not math.isfinite(sum(value)) and not all(math.isfinite(v) for v in value):
            raise RuntimeError(
                f"PathFrame: the {port.get_name()} input must be finite, got {np.array(value)}"
            )
        return value

    def _calc_cache(self, context, value):
        has_time = self._path_time.HasValue(context)
        tau = float(self._read(self._path_time, context)[0]) if has_time else context.get_time()
        value.set_value(self._frame_at(tau))

    def _rate(self, context) -> float:
        if not self._path_rate.HasValue(context):
            return 1.0
        if not self._path_time.HasValue(context):
            raise RuntimeError("PathFrame: path_rate is connected but path_time is not; connect both")
        return float(self._read(self._path_rate, context)[0])

    # the errors in scalar float arithmetic (the same operations as on numpy 2-vectors, a
    # fraction of the time: these run at the controller's rate)
    def _error(self, f, context) -> list:
        x, y = self._read(self._position, context)
        X_od0, X_od1, _, _, m0, m1, n0, n1, _ = f.tolist()
        e0, e1 = x - X_od0, y - X_od1
        return [m0 * e0 + m1 * e1, n0 * e0 + n1 * e1]

    def _rotation_and_errors(self, context) -> list:
        """[R (4), e (2), de/dt (2)]: rotation, task_error and task_error_rate at once (the
        frame at tau, not through the cache entry: one call into Python)."""
        has_time = self._path_time.HasValue(context)
        tau = float(self._read(self._path_time, context)[0]) if has_time else context.get_time()
        f = self._frame_at(tau)
        rate = self._rate(context)
        x, y = self._read(self._position, context)
        vx, vy = self._read(self._velocity, context)
        X_od0, X_od1, d0, d1, m0, m1, n0, n1, w = f.tolist()
        e0, e1 = x - X_od0, y - X_od1
        e_t, e_n = m0 * e0 + m1 * e1, n0 * e0 + n1 * e1
        de0, de1 = vx - d0 * rate, vy - d1 * rate
        return [
            m0,
            m1,
            n0,
            n1,
            e_t,
            e_n,
            m0 * de0 + m1 * de1 + w * rate * e_n,
            n0 * de0 + n1 * de1 - w * rate * e_t,
        ]

    def _error_rate(self, f, context) -> list:
        rate = self._rate(context)
        e_t, e_n = self._error(f, context)
        vx, vy = self._read(self._velocity, context)
        _, _, d0, d1, m0, m1, n0, n1, w = f.tolist()
        de0, de1 = vx - d0 * rate, vy - d1 * rate
        return [m0 * de0 + m1 * de1 + w * rate * e_n, n0 * de0 + n1 * de1 - w * rate * e_t]


def _FrameTable(path, span, h: float):
    """(k0, rows): PathFrame's [X_od, X', m, n, w] at the path times k h, k = k0, k0 + 1, ...,
    inside ``span`` (the same formulas as ``PathFrame._frame_at``, on the path's values and
    derivatives there)."""
    k0, k1 = math.ceil(span[0] / h - 1e-9), math.floor(span[1] / h + 1e-9)
    k = np.arange(k0, k1 + 1)
    t = k * h
    inside = (t >= span[0]) & (t <= span[1])
    k, t = k[inside], t[inside]
    if k.size == 0:
        return 0, None
    x = path.vector_values(t)[:2]
    d1 = path.MakeDerivative(1).vector_values(t)[:2]
    d2 = path.MakeDerivative(2).vector_values(t)[:2]
    speed = np.hypot(d1[0], d1[1])
    m = d1 / speed
    w = (d1[0] * d2[1] - d1[1] * d2[0]) / (d1[0] * d1[0] + d1[1] * d1[1])
    rows = np.vstack([x, d1, m, -m[1], m[0], w]).T.copy()
    return int(k[0]), rows
