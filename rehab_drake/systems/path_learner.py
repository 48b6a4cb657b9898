"""The trajectory learner of paper 003 (eqs. 21-24, appendix eqs. 31-34): the robot's
reference along the path, learned cycle by cycle from the tangential interaction force."""

import dataclasses as dc
import logging
import math

import numpy as np
from pydrake.systems.framework import LeafSystem
from pydrake.trajectories import Trajectory

from rehab_drake.common.validation import check_choice, check_in_range, check_int, check_time_step
from rehab_drake.systems.path_frame import PathFrame

__all__ = ["PAPER_003_DESIRED_FORCES", "PathLearnerParams", "PathTrajectoryLearner"]

#: f_hdt of the paper's three modes (Sections 4.2-4.4), N, in the physical sign of the human's
#: force on the robot along the tangent: assistive < 0 (the robot leads and the user holds it
#: back), resistive > 0 (the robot lags and the user pulls it along).
PAPER_003_DESIRED_FORCES = {"zero": 0.0, "assistive": -2.0, "resistive": 3.0}

_LOG = logging.getLogger(__name__)


@dc.dataclass(frozen=True)
class PathLearnerParams:
    """Parameters of PathTrajectoryLearner; the defaults are paper 003's values where it
    gives them (phi, Section 4.1, and the 1 s cycle of eq. 25's omega = 2 pi).

    Attributes:
        phi: the learning rate of eq. 24, m/N, in (0, 1] (paper: 0.004).
        period: T of eq. 24, the path's cycle, s, in (0, 1000] (eq. 25: 2 pi / omega = 1 s).
            It must be a whole number of ``time_step`` (the memory holds one sample per step).
        desired_force: f_hdt, N, in [-100, 100]: the human's force on the robot along the
            tangent to reach (physical sign; PAPER_003_DESIRED_FORCES has the paper's modes:
            0, -2 assistive, +3 resistive).
        time_step: the learner's sample period, s, in (0, 0.1] (1 ms: H-MAN's controller).
        max_offset: bound on |delta_t|, the learned offset along the tangent, m, in (0, 1]: a
            safety limit (not in the paper); an update beyond it is clipped and counted.
            5 cm: half the radius of eq. 25's circle, twice the largest offset the paper's
            modes need against the arm model (-2.5 cm resistive, for the user 1 cm behind).
        divergence_factor: the growth of a cycle's RMS force error over the previous cycle's
            that counts as divergence, in (1, 100]. 1.2: the printed sign on the H-MAN plant
            under its PD grows by 1.34 per cycle for K_h = 100 N/m (1.65 for 200), while the
            physical law's error never grows by 1.2 twice running above 0.5 N (measured).
        divergence_cycles: consecutive growing cycles that stop the learning, integer >= 1.
        divergence_min_force: N, >= 0: a cycle counts as growing only when its RMS error
            exceeds divergence_factor times max(previous RMS, this), so that a converged
            error at the noise floor does not stop the learning by chance.
        on_divergence: what the robot follows once the learning has stopped: "restore"
            (default) returns, smoothly over one cycle, to the memory that gave the least RMS
            error so far; "freeze" keeps replaying the memory as it was when learning stopped.
        lowpass_harmonics: 0 (default, the paper's law) or the number of the cycle's
            harmonics (1/period, 2/period, ...) the memory keeps: at each cycle's end the
            memory (periodic) is low-passed by its discrete Fourier transform, zero phase. A
            robustness filter (the "Q-filter" of iterative learning control), not in the
            paper; see PathTrajectoryLearner for when it matters.
        wrap_fade: s, in [0, period / 2]: how long the reference takes to join the new
            cycle's memory at each wrap (and the memory from the path at the start), by a
            smoothstep from the last reference followed (0.1 s); 0 follows the memory as it
            is, steps included (the paper's law, which says nothing of the wrap). See
            PathTrajectoryLearner ("The wrap").
        sign_as_printed: False (default): the law that converges with the physical force,
            delta += phi (f_ht - f_hdt); True: eq. 24 as printed, delta -= phi (f_ht - f_hdt),
            which converges only on the opposite force (the one the robot exerts on the
            human, or the printed eq. 11).
        path_tolerance: with a path given, how closely X_od(t + period) must equal X_od(t),
            m, in (0, 0.1].
    """

    phi: float = 0.004
    period: float = 1.0
    desired_force: float = 0.0
    time_step: float = 1e-3
    max_offset: float = 0.05
    divergence_factor: float = 1.2
    divergence_cycles: int = 2
    divergence_min_force: float = 0.5
    on_divergence: str = "restore"
    lowpass_harmonics: int = 0
    wrap_fade: float = 0.1
    sign_as_printed: bool = False
    path_tolerance: float = 1e-6

    def __post_init__(self):
        check_in_range("phi", self.phi, 0.0, 1.0, "m/N", lo_open=True)
        check_in_range("period", self.period, 0.0, 1000.0, "s", lo_open=True)
        check_in_range("desired_force", self.desired_force, -100.0, 100.0, "N")
        check_time_step("time_step", self.time_step)
        check_in_range("max_offset", self.max_offset, 0.0, 1.0, "m", lo_open=True)
        check_in_range("divergence_factor", self.divergence_factor, 1.0, 100.0, lo_open=True)
        check_int("divergence_cycles", self.divergence_cycles, 1, 1000)
        check_in_range("divergence_min_force", self.divergence_min_force, 0.0, 1e3, "N")
        check_choice("on_divergence", self.on_divergence, ("restore", "freeze"))
        if not isinstance(self.sign_as_printed, bool):
            raise ValueError(f"sign_as_printed must be True or False, got {self.sign_as_printed!r}")
        check_in_range("path_tolerance", self.path_tolerance, 0.0, 0.1, "m", lo_open=True)
        n = self.period / self.time_step
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ValueError(
                f"period must be a whole number of time_step = {self.time_step:g} s (the memory holds "
                f"one sample per step), got period = {self.period:g} s = {n:.6g} steps"
            )
        if not 4 <= round(n) <= 10_000_000:
            raise ValueError(
                f"period must hold between 4 and 1e7 samples of time_step = {self.time_step:g} s, "
                f"got period = {self.period:g} s = {round(n)} samples"
            )
        check_int("lowpass_harmonics", self.lowpass_harmonics, 0, round(n) // 2)
        check_in_range("wrap_fade", self.wrap_fade, 0.0, 0.5 * self.period, "s (at most half the period)")

    @property
    def fade_samples(self) -> int:
        """wrap_fade in samples (0: no fade)."""
        return int(round(self.wrap_fade / self.time_step))

    @property
    def samples_per_cycle(self) -> int:
        """N = period / time_step, the memory's length."""
        return int(round(self.period / self.time_step))

    @property
    def sign(self) -> float:
        """+1 (the physical law, default) or -1 (eq. 24 as printed)."""
        return -1.0 if self.sign_as_printed else 1.0

    def cycle_factor(self, stiffness: float) -> float:
        """The predicted ratio of the force error from one cycle to the next at a point of the
        path, for an arm of tangential stiffness K_h (N/m) pulling the handle toward its own
        path, K_h (X_hd - X), and a robot that tracks its reference (quasi-static):
        1 - phi K_h with the physical law, 1 + phi K_h with eq. 24 as printed. The learning
        converges for |factor| < 1."""
        return 1.0 - self.sign * self.phi * float(stiffness)


# The internal state vector, by index.
(
    _SUMSQ,
    _VALID,
    _PREV_RMS,
    _GROWTH,
    _FAULTS,
    _CLIPS,
    _STOPS,
    _STOP_CYCLE,
    _START_CYCLE,
    _BEST_RMS,
    _RESTORE_K,
    _STOP_OFFSET,
    _WRAP_K,
    _WRAP_STEP,
) = range(14)
_HISTORY = 14  # then the RMS of the last (divergence_cycles + 1) cycles, oldest first


def _Smoothstep(a: float) -> float:
    a = min(max(a, 0.0), 1.0)
    return a * a * (3.0 - 2.0 * a)


class PathTrajectoryLearner(LeafSystem):
    """The robot's reference along the path, learned from the tangential force (paper 003, eq. 24).

    .. pydrake_system::

        name: PathTrajectoryLearner
        input_ports:
        - force (optional)
        - rotation (optional)
        - tangential_force (optional)
        output_ports:
        - tangential_offset
        - tangential_offset_rate
        - desired_state (with a path)
        - desired_acceleration (with a path)
        - force_error
        - cycle_force_error_rms
        - cycle
        - learning

    Every ``time_step`` h, at sample k (t = k h), the system reads the human's force on the
    robot along the path's tangent, f_ht = m . f_h (physical sign: f_h = K_h (X_hd - X) for an
    arm pulling the handle toward its own path X_hd, as ``HumanPathForce`` gives it and a
    sensor on the robot reads it), from

    - ``tangential_force`` (1, N), if connected; else
    - ``force`` (2, N, world plane) projected on the tangent m, the first row of ``rotation``
      (4, PathFrame's R row-major [m_x, m_y, n_x, n_y]), or, with no rotation connected, of
      the path given at construction, at t.

    The memory holds one cycle of the offset delta_t of the robot's reference along the
    tangent, N = period / h samples indexed by i = k mod N (the path's time modulo T: cycles
    are the wraps of i). Eq. 24 updates it "for the next cycle according to the interaction
    force in the current one" (Section 1): with Delta f = f_ht - f_hdt (eq. 23),

        delta[i] <- clip(delta[i] + s phi Delta f, +-max_offset),   s = +1 (default) or -1,

    reading delta[i] as the previous cycle left it (X_dt(t - T)) and leaving it for the next.
    The outputs are state, the values for the next sample t + h:

    - ``tangential_offset`` delta_t = delta[(k + 1) mod N] (1, m): the reference is
      X_d = X_od + delta_t m (eq. 24's X_dt is the tangential component of X_d; a controller
      working in PathFrame's task frame uses e_t - delta_t as its tangential error);
    - ``tangential_offset_rate`` d delta_t / dt (1, m/s), the forward difference along the
      memory, (delta[k + 2] - delta[k + 1]) / h;
    - ``desired_state`` (4, only with a path) [X_d, Xdot_d] with X_d = X_od + delta_t m and
      Xdot_d = X_od' + (d delta_t / dt) m + delta_t w n (w the path's turning rate, m' = w n),
      what the plant's PD (``desired_state`` input) and eq. 12's disturbance read;
    - ``desired_acceleration`` (2, only with a path) Xddot_d = Xddot_od + a m + 2 v w n
      + delta_t (w' n - w^2 m), a = (v_k - v_(k-1)) / h the offset's second difference and
      v = (v_k + v_(k-1)) / 2 (central, as X_d's own second difference): the Xdd_d of eq.
      14's feed-forward u1 for the learned path;
    - ``force_error`` Delta f of the sample (1, N; NaN for a rejected sample);
    - ``cycle_force_error_rms`` the RMS of Delta f over the last completed cycle (1, N; 0
      before the first);
    - ``cycle`` cycles completed (1); ``learning`` 1 while learning, 0 once stopped (1).

    Sign (the choice this class makes). Eq. 11 prints f_h = K_h (X - X_hd), a force that would
    push the handle away from the user's path; eq. 24 as printed, delta -= phi Delta f,
    converges only with that sign. With the physical force f_h = K_h (X_hd - X) and a robot
    that tracks its reference (X_t = X_od,t + delta_t), f_ht = K_h (X_hd,t - X_od,t - delta_t),
    so a sample's error changes from one cycle to the next by the factor 1 - s phi K_h: with
    s = -1 (as printed) 1 + phi K_h = 1.8 for the arm model's K_h = 200 N/m, divergent; with
    s = +1 (default) 1 - phi K_h = 0.2, convergent for 0 < phi K_h < 2 (K_h < 500 N/m at
    phi = 0.004). The paper's mode signs agree with the physical force: its assistive mode
    (f_hdt = -2 N) is reached with the robot ahead of the user (Section 4.5 speeds the robot
    up by 1.07 for the assistive fixed-impedance run), where the user's force on the robot
    along its motion is negative. So the default law is X_dt(t) = X_dt(t - T) + phi Delta f
    on the physical force, which is eq. 24 as printed applied to -f_h (the force the robot
    exerts on the human); ``sign_as_printed=True`` reproduces the printed form. At the fixed
    point f_ht = f_hdt, X_t - X_hd,t = -f_hdt / K_h: 1 cm ahead of the user in the assistive
    mode, 1.5 cm behind in the resistive one for K_h = 200 N/m.
    ``PathLearnerParams.cycle_factor`` gives the predicted factor.

    Measured on the H-MAN plant under its own PD (K_p = 300 N/m, K_d = 100 N s/m) tracking
    ``desired_state``, with ``HumanPathForce`` (the user 0.1 rad behind and 1 cm off the
    circle, f_hdt = -2 N): the physical law converges for K_h = 100, 200 and 400 N/m (for
    200 N/m the cycles' RMS error is 2.54, 0.81, 0.21 N, 7 mN by cycle 10); the printed one
    grows by 1.34, 1.65 and 2.1 per cycle. The robot's lag makes the effective factor differ
    from the quasi-static one (0.3 in the first cycles for 200 N/m, 0.6 for 100; the tail
    converges more slowly, 0.9 per cycle) and, for a stiff arm (400 N/m), leaves a
    high-frequency part of the memory that does not converge: the error falls to 2.4 mN RMS
    by cycle 25, then creeps up by 3-5 % per cycle (7.9 mN at cycle 59), too slowly for the
    divergence stop. ``lowpass_harmonics = 30`` removes it (0.01 mN at cycle 59), at the
    cost of a slower start (0.31 N instead of 0.21 N at cycle 3 for 200 N/m: the memory's
    jump at the wrap rings through the truncated spectrum); it is off by default, as in the
    paper.

    The wrap. Eq. 24 learns each sample from its own error, so nothing ties the memory's
    first sample (updated for the next cycle) to its last (still the previous cycle's) at
    the wrap: the first cycle's start alone leaves a step of phi (f_ht(0) - f_hdt), 8 mm for
    2 N, which the forward difference turns into an offset rate of 8 m/s (measured on the
    H-MAN diagram: |u| 864 N before the 50 N clamp, and D stepping up by 0.1 N s/m at every
    wrap; the step does not fade, the robot cannot follow a one-sample step, so the error
    it leaves does not unlearn it). With ``wrap_fade`` > 0 (default 0.1 s) the reference
    at a cycle's first sample goes on from the last one at its last rate and joins the
    memory by a smoothstep over ``wrap_fade``; the run starts the same way from the path
    itself (offset 0, at rest), so a memory set by ``SetMemory`` is not a step either. The
    update then reads eq. 24's X_dt(t - T) as the reference the robot followed at the
    sample (the ``tangential_offset`` output), delta[i] <- followed + s phi Delta f, which
    equals the memory outside the fade: the next cycle's memory starts where this one's
    reference was, and the step left at a wrap is phi times the change of the error across
    it, which vanishes as the learning converges. ``wrap_fade = 0`` gives eq. 24 alone.

    Cycles are events inside the update: when i wraps, the cycle's RMS error is computed
    (over its finite samples, if at least half are) and compared with the previous cycle's.
    If it grows by more than ``divergence_factor`` (above ``divergence_min_force``) for
    ``divergence_cycles`` consecutive cycles, the learning diverges (phi K_h >= 2 for this
    arm, or the force's sign opposite to the law's): the learning stops, ``learning`` goes to
    0, the stop is counted (``GetStopCount``) and ``GetStopMessage`` says why (also logged as
    a warning). The robot then follows, with ``on_divergence = "restore"`` (default), a
    reference that blends (smoothstep over one cycle, no jump) from the memory as it stopped
    to the memory that gave the least RMS error so far, which it keeps; with "freeze" the
    memory as it stopped. ``ResumeLearning`` restarts the learning.

    Safe states. A non-finite force (or rotation) leaves the memory unchanged, is counted
    (``GetFaultCount``), enters no statistics, and the outputs go on along the memory (the
    learned reference, not a made-up one). An update beyond ``max_offset`` is clipped and
    counted (``GetClipCount``). With ``path`` given, the path must repeat with ``period``
    (|X_od(t + T) - X_od(t)| <= path_tolerance over its span, which must hold a cycle):
    otherwise a ValueError says by how much and when the path first returns to its start.
    No force input connected raises a RuntimeError at the first update; so do both
    ``tangential_force`` and ``force`` connected (ambiguous).

    Choices where the paper is silent: the memory is sampled at the controller's rate (one
    value per step, no basis functions); the index follows the context time (the path's
    time, as PathFrame's default); learning acts from the first sample (no warm-up);
    ``max_offset``, the divergence stop and the optional low-pass are safety additions.
    Float only (no scalar conversion: the memory is a sampled table).

    Args:
        params: see PathLearnerParams.
        path: optional, the robot's path X_od, a PathFrame or a pydrake Trajectory (checked
            as PathFrame checks it): enables ``desired_state``, the tangent without
            ``rotation``, and the period check.

    References:
        Maqsood et al., "Iterative learning-based path control for robot-assisted upper-limb
        rehabilitation", Neural Comput. Appl. 2021 (paper 003), Section 3.3, eqs. 21-24,
        appendix eqs. 31-34; Sections 1 (the learning "for the next cycle"), 4.1 (phi = 0.004),
        4.2-4.4 (the modes' f_hdt) and 4.5 (the robot's speed in the modes).
    """

    def __init__(self, params: PathLearnerParams = PathLearnerParams(), path=None):
        super().__init__()
        if not isinstance(params, PathLearnerParams):
            raise ValueError(f"params must be a PathLearnerParams, got {type(params)}")
        self._params = params
        self._n = params.samples_per_cycle
        self._h = params.time_step
        self._fade = params.fade_samples
        self._gain = params.sign * params.phi  # s phi of eq. 24's update
        self._frame = None
        if path is not None:
            if not isinstance(path, (PathFrame, Trajectory)):
                raise ValueError(f"path must be a PathFrame or a pydrake Trajectory, got {type(path)}")
            frame = path if isinstance(path, PathFrame) else PathFrame(path, sample_period=self._h)
            _CheckPeriod(frame.path, params)
            self._frame = frame
        self._accel_table = None if self._frame is None else _AccelerationTable(self._frame.path, self._h)
        self._force = self.DeclareVectorInputPort("force", 2)
        self._rotation = self.DeclareVectorInputPort("rotation", 4)
        self._tangential = self.DeclareVectorInputPort("tangential_force", 1)
        self._memory = self.DeclareDiscreteState(self._n)
        self._start = self.DeclareDiscreteState(self._n)  # the memory the current cycle follows
        self._best = self.DeclareDiscreteState(self._n)  # the memory of the least-error cycle
        self._offset = self.DeclareDiscreteState(1)
        self._rate = self.DeclareDiscreteState(1)
        self._error = self.DeclareDiscreteState(1)
        self._rms = self.DeclareDiscreteState(1)
        self._cycle = self.DeclareDiscreteState(1)
        self._learning = self.DeclareDiscreteState(np.ones(1))
        internal = np.zeros(_HISTORY + params.divergence_cycles + 1)
        internal[[_PREV_RMS, _BEST_RMS, _RESTORE_K, _WRAP_K]] = (math.nan, math.inf, -1.0, -math.inf)
        internal[_HISTORY:] = math.nan
        self._internal = self.DeclareDiscreteState(internal)
        self.DeclareStateOutputPort("tangential_offset", self._offset)
        self.DeclareStateOutputPort("tangential_offset_rate", self._rate)
        if self._frame is not None:
            self._desired = self.DeclareDiscreteState(np.array(self._desired_state(0.0, 0.0, 0.0)))
            self._acceleration = self.DeclareDiscreteState(
                np.array(self._desired_acceleration(0.0, 0.0, 0.0, 0.0))
            )
            self.DeclareStateOutputPort("desired_state", self._desired)
            self.DeclareStateOutputPort("desired_acceleration", self._acceleration)
        self.DeclareStateOutputPort("force_error", self._error)
        self.DeclareStateOutputPort("cycle_force_error_rms", self._rms)
        self.DeclareStateOutputPort("cycle", self._cycle)
        self.DeclareStateOutputPort("learning", self._learning)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._h, offset_sec=0.0, update=self._update)

    @property
    def params(self) -> PathLearnerParams:
        return self._params

    @property
    def samples_per_cycle(self) -> int:
        """N, the memory's length."""
        return self._n

    @property
    def path_frame(self):
        """The PathFrame of the path given at construction (None without one)."""
        return self._frame

    # -- the law ---------------------------------------------------------------------------
    def _desired_acceleration(self, t: float, delta: float, rate: float, accel: float) -> list:
        """Xddot_d at t for the offset delta, its rate (the mean of the steps on either side of
        the sample) and its change per step."""
        path = self._frame.path
        if not path.start_time() <= t <= path.end_time():
            return [0.0, 0.0]  # the path holds its end (PathFrame), the offset with it
        k0, table = self._accel_table
        k = round(t / self._h)
        if table is not None and 0 <= k - k0 < len(table) and k * self._h == t:
            a0, a1, m0, m1, n0, n1, w, w_dot = table[k - k0]
        else:
            a0, a1, m0, m1, n0, n1, w, w_dot = _AccelerationTerms(path, t)
        # d2 + accel m + 2 rate w n + delta (w_dot n - w^2 m), in the order numpy took it
        c, ww = 2.0 * rate * w, w * w
        return [
            a0 + accel * m0 + c * n0 + delta * (w_dot * n0 - ww * m0),
            a1 + accel * m1 + c * n1 + delta * (w_dot * n1 - ww * m1),
        ]

    def _desired_state(self, t: float, delta: float, rate: float) -> list:
        X0, X1, d0, d1, m0, m1, n0, n1, w = self._frame.CalcFrameVector(t)
        dw = delta * w
        return [X0 + delta * m0, X1 + delta * m1, d0 + rate * m0 + dw * n0, d1 + rate * m1 + dw * n1]

    def _reference(self, discrete_state, internal, s: int, memory=None) -> float:
        """The offset the robot follows at sample s: the memory, or during a restoring cycle
        the blend from it to the best memory, joined at a wrap by the fade. ``memory``: the
        memory's values if the caller holds them (a view of ``discrete_state``'s)."""
        j = s % self._n
        if memory is None:
            value = discrete_state.get_vector(self._memory).GetAtIndex(j)
        else:
            value = float(memory[j])
        k_r = float(internal[_RESTORE_K])
        if k_r >= 0:
            best = discrete_state.get_vector(self._best).GetAtIndex(j)
            value += _Smoothstep((s - k_r) / self._n) * (best - value)
        a = s - float(internal[_WRAP_K])
        if 0 <= a < self._fade:
            value -= float(internal[_WRAP_STEP]) * (1.0 - _Smoothstep(a / self._fade))
        return value

    def _join_wrap(self, discrete_state, internal, s: int, value: float) -> None:
        """Starts the fade at sample s (a cycle's first, or the run's): the reference at s is
        ``value`` and joins the memory by the smoothstep over ``wrap_fade``."""
        internal[_WRAP_K], internal[_WRAP_STEP] = float(s), 0.0
        internal[_WRAP_STEP] = self._reference(discrete_state, internal, s) - value

    def _outputs(self, discrete_state, internal, s: int, memory=None):
        """Writes the outputs for sample s (offset, rate, desired state)."""
        offset = discrete_state.get_mutable_vector(self._offset)
        rate = discrete_state.get_mutable_vector(self._rate)
        v_prev = rate.GetAtIndex(0)
        if self._fade > 0 and s % self._n == 0:
            # the reference goes on from the last sample at its last rate (no step, no kink)
            last = offset.GetAtIndex(0) + self._h * v_prev
            self._join_wrap(discrete_state, internal, s, last)
        delta = self._reference(discrete_state, internal, s, memory)
        if self._fade > 0 and (s + 1) % self._n == 0:
            v = v_prev  # the next sample, a wrap, goes on at this rate
        else:
            v = (self._reference(discrete_state, internal, s + 1, memory) - delta) / self._h
        accel = (v - v_prev) / self._h
        offset.SetAtIndex(0, delta)
        rate.SetAtIndex(0, v)
        if self._frame is not None:
            t = s * self._h
            discrete_state.set_value(self._desired, np.array(self._desired_state(t, delta, v)))
            discrete_state.set_value(
                self._acceleration, np.array(self._desired_acceleration(t, delta, 0.5 * (v + v_prev), accel))
            )
        discrete_state.set_value(self._internal, internal)

    def _step(self, context) -> int:
        return int(round(context.get_time() / self._h))

    def _initialize(self, context, discrete_state):
        k0 = self._step(context)
        internal = discrete_state.get_vector(self._internal).value().copy()
        internal[_START_CYCLE] = k0 // self._n
        discrete_state.set_value(self._start, discrete_state.get_vector(self._memory).value())
        discrete_state.get_mutable_vector(self._offset).SetAtIndex(0, 0.0)
        discrete_state.get_mutable_vector(self._rate).SetAtIndex(0, 0.0)
        if self._fade > 0:  # from the path itself, at rest
            self._join_wrap(discrete_state, internal, k0, 0.0)
        self._outputs(discrete_state, internal, k0)

    def _read_tangential_force(self, context, k: int) -> float:
        has_t, has_f = self._tangential.HasValue(context), self._force.HasValue(context)
        if has_t and has_f:
            raise RuntimeError(
                "PathTrajectoryLearner: both tangential_force and force are connected; connect one"
            )
        if has_t:
            return float(self._tangential.Eval(context)[0])
        if not has_f:
            raise RuntimeError(
                "PathTrajectoryLearner: no force input: connect tangential_force (1), or force (2) "
                "with rotation (4) or a path given at construction"
            )
        f = self._force.Eval(context)
        if self._rotation.HasValue(context):
            m = self._rotation.Eval(context)[:2]
        elif self._frame is not None:
            m = self._frame.CalcFrame(k * self._h)[2][0]
        else:
            raise RuntimeError(
                "PathTrajectoryLearner: force is connected but neither rotation nor a path gives the tangent"
            )
        return float(m[0] * f[0] + m[1] * f[1])

    def _end_cycle(self, discrete_state, internal, k: int, cycle: int):
        """A cycle boundary (i wrapped): the statistics, the divergence check, the restore."""
        p = self._params
        valid = internal[_VALID]
        rms = math.sqrt(internal[_SUMSQ] / valid) if valid >= 0.5 * self._n else math.nan
        internal[_SUMSQ] = internal[_VALID] = 0.0
        discrete_state.get_mutable_vector(self._cycle).SetAtIndex(0, cycle)
        if math.isfinite(rms):
            discrete_state.get_mutable_vector(self._rms).SetAtIndex(0, rms)
        if discrete_state.get_vector(self._learning).GetAtIndex(0) == 0:
            if internal[_RESTORE_K] >= 0 and k >= internal[_RESTORE_K] + self._n:
                discrete_state.set_value(self._memory, discrete_state.get_vector(self._best).value())
                internal[_RESTORE_K] = -1.0
            return
        if math.isfinite(rms):
            if rms < internal[_BEST_RMS]:
                internal[_BEST_RMS] = rms
                discrete_state.set_value(self._best, discrete_state.get_vector(self._start).value())
            history = internal[_HISTORY:]
            history[:-1] = history[1:].copy()
            history[-1] = rms
            prev, internal[_PREV_RMS] = internal[_PREV_RMS], rms
            grew = math.isfinite(prev) and rms > p.divergence_factor * max(prev, p.divergence_min_force)
            internal[_GROWTH] = internal[_GROWTH] + 1.0 if grew else 0.0
            if internal[_GROWTH] >= p.divergence_cycles:
                discrete_state.get_mutable_vector(self._learning).SetAtIndex(0, 0.0)
                internal[_STOPS] += 1.0
                internal[_STOP_CYCLE] = cycle
                if p.on_divergence == "restore":
                    internal[_RESTORE_K] = float(k)
                internal[_STOP_OFFSET] = np.abs(discrete_state.get_vector(self._memory).value()).max()
                _LOG.warning(self._stop_message(internal))
                return
        memory = discrete_state.get_vector(self._memory).value()
        if p.lowpass_harmonics > 0:
            spectrum = np.fft.rfft(memory)
            spectrum[p.lowpass_harmonics + 1 :] = 0.0
            memory = np.clip(np.fft.irfft(spectrum, self._n), -p.max_offset, p.max_offset)
            discrete_state.set_value(self._memory, memory)
        discrete_state.set_value(self._start, memory)

    def _update(self, context, discrete_state):
        p = self._params
        k = self._step(context)
        internal = discrete_state.get_vector(self._internal).value().copy()
        cycle = k // self._n - int(internal[_START_CYCLE])
        if cycle > discrete_state.get_vector(self._cycle).GetAtIndex(0):
            self._end_cycle(discrete_state, internal, k, cycle)
            if self._fade > 0:  # a memory filtered or restored: the sample followed now unchanged
                self._join_wrap(discrete_state, internal, k, discrete_state.get_vector(self._offset)[0])
        error = self._read_tangential_force(context, k) - p.desired_force  # NaN: bad force or rotation
        # the memory's values, a view of discrete_state's (read and written in place: fewer
        # calls into the framework per step than one per value)
        memory = discrete_state.get_mutable_vector(self._memory).get_mutable_value()
        if not math.isfinite(error):
            internal[_FAULTS] += 1.0
            discrete_state.get_mutable_vector(self._error).SetAtIndex(0, math.nan)
        else:
            internal[_SUMSQ] += error * error
            internal[_VALID] += 1.0
            discrete_state.get_mutable_vector(self._error).SetAtIndex(0, error)
            if discrete_state.get_vector(self._learning).GetAtIndex(0) > 0:
                # eq. 24's X_dt(t - T): the reference followed at this sample (the memory,
                # but for the fade after a wrap: the tangential_offset output)
                followed = self._reference(discrete_state, internal, k, memory)
                raw = followed + self._gain * error  # s phi Delta f
                new = min(max(raw, -p.max_offset), p.max_offset)
                if new != raw:
                    internal[_CLIPS] += 1.0
                memory[k % self._n] = new
        self._outputs(discrete_state, internal, k + 1, memory)

    def _stop_message(self, internal) -> str:
        p = self._params
        rms = " -> ".join(f"{v:.3g}" for v in internal[_HISTORY:] if math.isfinite(v))
        sign = "as printed, sign_as_printed=True" if p.sign_as_printed else "physical, sign_as_printed=False"
        then = (
            f"returns over one cycle to the memory of least error (RMS {internal[_BEST_RMS]:.3g} N)"
            if p.on_divergence == "restore"
            else "replays the memory as it stopped"
        )
        return (
            f"PathTrajectoryLearner: learning stopped at the end of cycle {int(internal[_STOP_CYCLE])}: "
            f"the RMS tangential force error |f_ht - f_hdt| grew by more than divergence_factor = "
            f"{p.divergence_factor:g} for {p.divergence_cycles} consecutive cycles ({rms} N). The robot "
            f"{then}; |offset| had reached {internal[_STOP_OFFSET]:.3g} m (max_offset = "
            f"{p.max_offset:g} m). The "
            f"learning diverges when phi K_h >= 2 (phi = {p.phi:g} m/N: an arm stiffer than "
            f"{2.0 / p.phi:.4g} N/m along the path) or when the force's sign is opposite to the law's "
            f"(law: {sign}, for the human's force on the robot, K_h (X_hd - X)). Lower phi or check the "
            f"force's sign."
        )

    # -- context access --------------------------------------------------------------------
    def GetMemory(self, context) -> np.ndarray:
        """The one-cycle memory delta_t[i], i = 0..N-1 (m), index i at path time i h mod T."""
        return context.get_discrete_state(self._memory).get_value().copy()

    def SetMemory(self, context, memory) -> None:
        """Sets the memory (N,) before a run (before the Simulator initializes), e.g. to carry
        a learned reference to a new session; each |value| must be <= max_offset."""
        values = np.asarray(memory, float)
        if values.shape != (self._n,) or not np.all(np.isfinite(values)):
            raise ValueError(f"memory must be {self._n} finite values, got shape {values.shape}")
        if np.abs(values).max() > self._params.max_offset:
            raise ValueError(
                f"memory must stay within max_offset = {self._params.max_offset:g} m, "
                f"got |value| up to {np.abs(values).max():.4g} m"
            )
        context.SetDiscreteState(self._memory, values)
        context.SetDiscreteState(self._start, values)

    def IsLearning(self, context) -> bool:
        """False once the divergence check has stopped the learning."""
        return bool(context.get_discrete_state(self._learning).GetAtIndex(0) > 0)

    def IsRestoring(self, context) -> bool:
        """True during the cycle in which the reference returns to the least-error memory."""
        return bool(context.get_discrete_state(self._internal).GetAtIndex(_RESTORE_K) >= 0)

    def ResumeLearning(self, context) -> None:
        """Restarts the learning after a stop, from the memory in use (the growth count and
        history cleared). Not during a restoring cycle (RuntimeError): wait for its end."""
        if self.IsRestoring(context):
            raise RuntimeError(
                "PathTrajectoryLearner: ResumeLearning during the restoring cycle; wait for its end"
            )
        context.get_mutable_discrete_state(self._learning).SetAtIndex(0, 1.0)
        internal = context.get_discrete_state(self._internal).get_value().copy()
        internal[[_GROWTH, _PREV_RMS, _BEST_RMS]] = (0.0, math.nan, math.inf)
        internal[_HISTORY:] = math.nan
        context.SetDiscreteState(self._internal, internal)
        context.SetDiscreteState(self._start, self.GetMemory(context))

    def GetStopMessage(self, context) -> str:
        """Why the learning stopped ("" while it learns)."""
        if self.IsLearning(context):
            return ""
        return self._stop_message(context.get_discrete_state(self._internal).get_value())

    def GetStopCount(self, context) -> int:
        """Divergence stops so far."""
        return int(context.get_discrete_state(self._internal).GetAtIndex(_STOPS))

    def GetFaultCount(self, context) -> int:
        """Samples with a non-finite force or rotation (the memory held)."""
        return int(context.get_discrete_state(self._internal).GetAtIndex(_FAULTS))

    def GetClipCount(self, context) -> int:
        """Updates clipped to +-max_offset."""
        return int(context.get_discrete_state(self._internal).GetAtIndex(_CLIPS))


def _AccelerationTerms(path, t: float) -> tuple:
    """(Xddot_od (2), m (2), n (2), w, w_dot) of the path at t, for the desired acceleration."""
    d1, d2, d3 = (path.EvalDerivative(t, n)[:2, 0] for n in (1, 2, 3))
    speed2 = d1 @ d1
    cross12 = d1[0] * d2[1] - d1[1] * d2[0]
    w = cross12 / speed2
    w_dot = (d1[0] * d3[1] - d1[1] * d3[0]) / speed2 - 2.0 * cross12 * (d1 @ d2) / speed2**2
    m = d1 / math.sqrt(speed2)
    return (
        float(d2[0]),
        float(d2[1]),
        float(m[0]),
        float(m[1]),
        float(-m[1]),
        float(m[0]),
        float(w),
        float(w_dot),
    )


def _AccelerationTable(path, h: float) -> tuple:
    """(k0, rows (n, 8)): ``_AccelerationTerms`` at the times k h, k = k0, k0 + 1, ..., inside
    the path's span (vectorized; the same formulas): the learner's samples read a row."""
    t0, t1 = path.start_time(), path.end_time()
    k = np.arange(math.ceil(t0 / h - 1e-9), math.floor(t1 / h + 1e-9) + 1)
    t = k * h
    inside = (t >= t0) & (t <= t1)
    k, t = k[inside], t[inside]
    if k.size == 0:
        return 0, None
    d1, d2, d3 = (path.MakeDerivative(n).vector_values(t)[:2] for n in (1, 2, 3))
    speed2 = d1[0] * d1[0] + d1[1] * d1[1]
    cross12 = d1[0] * d2[1] - d1[1] * d2[0]
    w = cross12 / speed2
    w_dot = (d1[0] * d3[1] - d1[1] * d3[0]) / speed2 - 2.0 * cross12 * (
        d1[0] * d2[0] + d1[1] * d2[1]
    ) / speed2**2
    m = d1 / np.sqrt(speed2)
    rows = np.vstack([d2, m, -m[1], m[0], w, w_dot]).T
    return int(k[0]), [tuple(row) for row in rows.tolist()]


def _CheckPeriod(path, params: PathLearnerParams) -> None:
    """The path must repeat with params.period over its span (ValueError otherwise)."""
    T, h = params.period, params.time_step
    t0, t1 = path.start_time(), path.end_time()
    if t1 - t0 < T - 1e-9:
        raise ValueError(
            f"period = {T:g} s is longer than the path ({t1 - t0:g} s from t = {t0:g} s): the path must "
            f"hold at least one cycle"
        )
    t = np.arange(t0, t1 - T + 1e-9, h)
    x = path.vector_values(t)[:2]
    x_next = path.vector_values(np.minimum(t + T, t1))[:2]
    gap = np.hypot(*(x_next - x))
    if gap.max() > params.path_tolerance:
        j = int(np.argmax(gap))
        grid = np.arange(t0, t1 + 1e-12, h)
        d = np.hypot(*(path.vector_values(grid)[:2] - path.vector_values([t0])[:2]))
        hint, far = "", np.flatnonzero(d > 0.5 * d.max())
        near = np.flatnonzero(d[far[0] :] < 0.01 * d.max()) + far[0] if far.size else far
        if near.size:  # the first return to the start: the least distance in that stretch
            end = np.flatnonzero(d[near[0] :] >= 0.01 * d.max())
            stretch = d[near[0] : near[0] + end[0]] if end.size else d[near[0] :]
            hint = (
                f"; it first returns to its start after {grid[near[0] + int(np.argmin(stretch))] - t0:.6g} s"
            )
        raise ValueError(
            f"period = {T:g} s does not match the path: |X_od(t + period) - X_od(t)| = {gap[j]:.3g} m "
            f"at t = {t[j]:.6g} s (path_tolerance = {params.path_tolerance:g} m){hint}"
        )
