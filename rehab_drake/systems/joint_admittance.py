"""The admittance-modified trajectory of paper 002, sections 4.2-4.3 (eqs. 25-27)."""

import dataclasses as dc
import logging
import math
import typing

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from rehab_drake.common.validation import check_choice, check_in_range, check_time_step, check_vector

__all__ = [
    "HIGH_HELP_DAMPING",
    "HIGH_HELP_STIFFNESS",
    "LOW_HELP_DAMPING",
    "LOW_HELP_STIFFNESS",
    "JointAdmittance",
    "JointAdmittanceParams",
]

_LOG = logging.getLogger(__name__)

#: Paper 002, section 5.1, "high degree of help": diag K (N m/rad, see JointAdmittanceParams).
HIGH_HELP_STIFFNESS = (0.05, 0.06, 0.06, 0.05, 0.02, 0.02, 0.02)
#: Paper 002, section 5.1, both tests: diag C (N m s/rad).
HIGH_HELP_DAMPING = (5.0, 1.0, 5.0, 10.0, 5.0, 5.0, 5.0)
#: Paper 002, section 5.1, "low degree of help": the paper prints six values,
#: [0.1 0.12 0.1 0.04 0.04 0.04], for seven joints. Our completion: the missing entry is the
#: elbow (joint 4), set to 0.1. Reason: the three trailing 0.04 are the three wrist joints
#: (5-7; their high-help values are the three equal 0.02), and every other low-help entry is
#: (about) twice its high-help value (ratios 2, 2, 1.67, -, 2, 2, 2), so joint 4 takes
#: 2 x 0.05. Appending a seventh 0.04 instead would give the elbow a lower K in the low-help
#: set (0.04) than in the high-help set (0.05), against every other joint.
LOW_HELP_STIFFNESS = (0.1, 0.12, 0.1, 0.1, 0.04, 0.04, 0.04)
#: Paper 002, section 5.1: C is the same in both tests.
LOW_HELP_DAMPING = HIGH_HELP_DAMPING

_MODES = ("assistive", "active")


@dc.dataclass(frozen=True)
class JointAdmittanceParams:
    """Parameters of JointAdmittance; defaults are paper 002's high-help set (section 5.1).

    Units (a reading; the paper gives none). We read K and C in SI joint units, K in N m/rad
    and C in N m s/rad, acting on the joint torque tau = J^T F of eq. 25 in N m. Then the
    admittance 1/(K + C s) of eq. 26 has a static compliance 1/K of 8-50 rad/(N m), which
    would be meaningless on its own, but time constants C/K of 8-250 s (high help: 100, 17,
    83, 200, 250, 250, 250 s; low help: 50, 8.3, 50, 100, 125, 125, 125 s): over the 1.5-2 s
    segments of an exercise the admittance is nearly a damper, Delta q ~ tau t / C (within
    K t / (2 C): 3 % at 1 s for joint 2, high help), 0.1-1 rad/s of command per N m (a 10 N
    push at 0.3 m, 3 N m, moves joint 1's command at 0.6 rad/s), with a slow leak back to the
    path at rate K/C. The two help levels differ only in K (C is the same), i.e. in that
    leak; the labels are the paper's (note that eq. 26 gives the larger deflection to the
    smaller K of the "high help" set).
    With this reading eq. 27's q_a = q + Delta q makes the robot's speed about w Delta q for
    an inner loop of bandwidth w: active mode is an integrating, velocity-like admittance.

    Attributes:
        stiffness: diag K (n,), N m/rad, each > 0. Default HIGH_HELP_STIFFNESS (7).
        damping: diag C (n,), N m s/rad, each > 0. Default HIGH_HELP_DAMPING (7).
        mode: "assistive" (eq. 26, q_a = q_d + Delta q) or "active" (eq. 27, q_a = q + Delta q)
            at start; switchable at run time (JointAdmittance.SetMode or the ``mode`` port).
        time_step: the control period h, s, in (0, 0.1]. 1 ms (paper 002's 1 kHz loop).
        gain_log_rate: the largest rate of change of ln K_ii and ln C_ii when the gains are
            switched at run time, 1/s, in (0, 1000]. 1/s: high -> low help (K doubles) takes
            ln 2 = 0.69 s.
        mode_blend_time: the time of a mode change, s, in [h, 10]: the base of q_a moves from
            q_d to q (or back) by the smoothstep 3 s^2 - 2 s^3 of eq. 22 over this time. 0.5 s.
        limit_margin: the command saturates at lower + margin and upper - margin, rad, in
            [0, 0.2]. 0.
        limit_deceleration: soft joint limits: the command approaches each limit (with its
            margin) at most at sqrt(2 a d), d its distance to the limit, i.e. it comes to rest
            at the limit decelerating at most a, rad/s^2, in (0, 1000]; or None (default: the
            paper's law up to the limit, then a hard stop). See "Safety limits" in
            JointAdmittance.
    """

    stiffness: typing.Tuple[float, ...] = HIGH_HELP_STIFFNESS
    damping: typing.Tuple[float, ...] = HIGH_HELP_DAMPING
    mode: str = "assistive"
    time_step: float = 1e-3
    gain_log_rate: float = 1.0
    mode_blend_time: float = 0.5
    limit_margin: float = 0.0
    limit_deceleration: typing.Optional[float] = None

    def __post_init__(self):
        K = check_vector("stiffness", self.stiffness, lo=0.0, unit="N m/rad", lo_open=True)
        C = check_vector("damping", self.damping, lo=0.0, unit="N m s/rad", lo_open=True)
        if len(K) != len(C):
            raise ValueError(f"stiffness and damping must have the same size, got {len(K)} and {len(C)}")
        object.__setattr__(self, "stiffness", K)
        object.__setattr__(self, "damping", C)
        check_choice("mode", self.mode, _MODES)
        check_time_step("time_step", self.time_step)
        check_in_range("gain_log_rate", self.gain_log_rate, 0.0, 1000.0, "1/s", lo_open=True)
        check_in_range("mode_blend_time", self.mode_blend_time, self.time_step, 10.0, "s")
        check_in_range("limit_margin", self.limit_margin, 0.0, 0.2, "rad")
        if self.limit_deceleration is not None:
            check_in_range(
                "limit_deceleration", self.limit_deceleration, 0.0, 1000.0, "rad/s^2", lo_open=True
            )

    @classmethod
    def HighHelp(cls, **kwargs) -> "JointAdmittanceParams":
        """Section 5.1's high-help gains (the defaults)."""
        return cls(stiffness=HIGH_HELP_STIFFNESS, damping=HIGH_HELP_DAMPING, **kwargs)

    @classmethod
    def LowHelp(cls, **kwargs) -> "JointAdmittanceParams":
        """Section 5.1's low-help gains, K completed as LOW_HELP_STIFFNESS says."""
        return cls(stiffness=LOW_HELP_STIFFNESS, damping=LOW_HELP_DAMPING, **kwargs)


def _check_gains(n: int, stiffness, damping):
    K = np.asarray(check_vector("stiffness", stiffness, n, lo=0.0, unit="N m/rad", lo_open=True))
    C = np.asarray(check_vector("damping", damping, n, lo=0.0, unit="N m s/rad", lo_open=True))
    return K, C


class JointAdmittance(LeafSystem):
    """The admittance-modified joint trajectory of paper 002, eqs. 25-27 (Fig. 6).

    .. pydrake_system::

        name: JointAdmittance
        input_ports:
        - state
        - desired_state
        - handle_wrench
        - mode
        - gains
        - accepted_desired_state
        - command_refused
        output_ports:
        - desired_state
        - delta_q
        - joint_torque
        - status

    The last four inputs are optional (unconnected: the context parameters and no
    anti-windup). Every ``time_step`` h it samples the measured robot state x = [q; v] (``state``, 2n), the
    planner's desired state [q_d; qdot_d] (``desired_state``, 2n, e.g. a TrajectorySource of
    PlanCubicJointTrajectory with its derivative) and the wrench the user applies on the
    handle (``handle_wrench``: 6, [m; f] in Drake's SpatialForce order, about the grip centre,
    or 3, the force alone, chosen by ``wrench_size``), expressed in the kinematics' task frame
    (frame 0 for EtsMarseKinematics). Then:

    - eq. 25: tau = J(q)^T F, J the handle Jacobian at the measured q (6 x n [w; v] rows for
      a wrench, 3 x n for a force).
    - eq. 26's admittance Delta q = tau / (K + C s), i.e. C dDq/dt + K Dq = tau per joint,
      discretised exactly for tau held over the step (zero-order hold):
      Dq_{k+1} = a Dq_k + (1 - a) tau_k / K, a = exp(-h K / C). At the samples this equals the
      continuous response for any h (the step response is (tau / K)(1 - exp(-K t / C)) to
      rounding), and 0 < a < 1 for every K, C > 0, so it is unconditionally stable and never
      overshoots. (Backward Euler would add a relative error of about h K / (2 C), up to 3e-5
      with the paper's gains.) The discretisation error is only that of holding tau over a
      step, O(h |dtau/dt| / K).
    - q_a = (1 - w) q_d + w q + Dq: w = 0 is eq. 26 (assistive), w = 1 eq. 27 (active).
    - ``desired_state`` [q_a; qdot_a] (2n), for an inner controller (the VDC of Fig. 6), with
      qdot_a = (1 - w) qdot_d + w v + (q - q_d) dw/dt + (Dq_{k+1} - Dq_k) / h; ``delta_q``
      Dq_{k+1} (n); ``joint_torque`` tau (n); ``status`` [steps with a joint at its limit,
      steps held on a fault, fault now (0/1), rejected gain/mode inputs, steps with a joint
      braked approaching its limit] (5).

    Outputs are state (computed at t_k from the samples at t_k, held over [t_k, t_k + h), Dq
    being its value at t_k + h), so no algebraic loop. Before the first update they hold the
    context's state: call SetInitialPosition (else q_a = 0).

    The Jacobian comes from a kinematics object (e.g. EtsMarseKinematics; any object with
    ``jacobian(q, task)``, ``lower`` and ``upper`` works, n = len(lower)): it holds its own
    plant context, so the system needs no plant context wired to it and never writes the
    simulated plant's context (which would invalidate its caches), and it is the same
    interface the planner (PlanCubicJointTrajectory) and VirtualWalls use.

    Switching at run time, without a jump in the command:

    - mode: a numeric context parameter (SetMode) or, when connected, the ``mode`` input
      (1; 0 assistive, 1 active, >= 0.5 read as active). The blend w follows the target by
      s -> s +- h / mode_blend_time, w = 3 s^2 - 2 s^3 (eq. 22's shape): q_a moves from
      q_d + Dq to q + Dq over mode_blend_time (0.5 s) with zero rate at both ends. Dq is kept
      across the change (it is the admittance's state).
    - gains: a numeric context parameter [K; C] (SetGains) or, when connected, the ``gains``
      input (2n). The gains in use approach the target with |d ln K / dt|, |d ln C / dt| <=
      gain_log_rate (1/s). Dq is continuous under any gain change (it is the state of the
      filter); the rate limit keeps its rate continuous to within h (tau - K Dq) / C.
      A non-finite or non-positive gain input, or a non-finite mode input, is ignored (the
      gains in use are kept as the target) and counted (status[3]); SetGains raises instead.

    Safety limits (a choice; the paper relies on its hardware stops). A q_a beyond a joint
    limit (lower + limit_margin, upper - limit_margin) saturates at it (qdot_a = 0), and Dq
    of that joint is re-set so that the admittance does not wind up past the limit: pushing
    back moves the command off the limit at once. The re-set Dq is limit - base clipped to
    keep its sign toward the limit: with the joint itself past the limit (the inner loop's
    overshoot, base = q in active mode) limit - base points away from the limit, a
    deflection the user's torque did not make, which eq. 27 would turn into a drive off the
    limit (the command leading q) once the joint is back, so Dq is kept at 0 then (or at the
    user's own pull away, if smaller). Measured in Fig. 14's wall run: a 4.7 mrad overshoot
    of joint 3 kept as Dq drove it off its limit at 1.8 rad/s while the user pushed it in.

    With ``limit_deceleration`` a the limits are soft: each step the command may move toward
    a limit by at most h sqrt(2 a d), d the distance of the last command sent (the walls'
    when they refused) to it, so it brakes to rest at the limit at most at a instead of
    stopping dead in one step; the command inside that braking window is clipped (qdot_a its
    own secant) and Dq re-set as at the limit. Reason: in active mode the joints have no
    stiffness of their own (the inner loop follows q), and a joint stopped dead hands its
    momentum to the others; measured in Fig. 14's run, joint 3 stopped at its limit from 0.6
    rad/s swung wrist joint 5 to 2 rad/s (the supervisor's command_rate stop); with a = 5
    rad/s^2 the fastest command after it is 0.59 rad/s. The soft limit acts only within
    v^2 / (2 a) of a limit when the command moves toward it at v; it never slows a move away.

    Steps with a saturated joint are counted (GetLimitCount), steps with a joint braked by
    the soft limit too (GetBrakeCount), and a joint entering either is logged (warning, once
    per entry; braked then saturated logs the saturation). The
    wrench port has its size fixed at construction, so a wrong-size source is refused by
    DiagramBuilder.Connect. A non-finite input (wrench, state, desired state or the
    anti-windup inputs) holds the last command (q_a held, qdot_a = 0, Dq held), flags
    status[2] and counts the step (GetFaultCount); the command resumes from the held Dq at
    the next good sample.

    Anti-windup at a virtual wall: with ``accepted_desired_state`` (2n) and ``command_refused``
    (1) connected to VirtualWalls' ``desired_state`` and ``refused``, while the walls refuse
    (refused > 0.5) Dq is re-based each step to q_accepted - base before the update, so the
    admittance integrates from what the robot is actually asked to do, not from a refused
    command, and the user's pull away from the wall takes effect at once (Fig. 7, the paper's
    Fig. 14 at 20.40 s). Connect both or neither.

    Float only: the limits and the fault logic are not smooth.

    Args:
        kinematics: the chain's kinematics (see above).
        params: see JointAdmittanceParams; its sizes must equal the number of joints.
        wrench_size: 6 (wrench [m; f]) or 3 (force).

    References:
        Paper 002, sections 4.2-4.3, eqs. 25-27, Fig. 6; section 5.1 for the gains.
    """

    def __init__(self, kinematics, params: JointAdmittanceParams = JointAdmittanceParams(), wrench_size=6):
        super().__init__()
        if not isinstance(params, JointAdmittanceParams):
            raise ValueError(f"params must be a JointAdmittanceParams, got {type(params)}")
        if wrench_size not in (3, 6):
            raise ValueError(f"wrench_size must be 6 ([m; f]) or 3 (f), got {wrench_size!r}")
        lower = np.asarray(kinematics.lower, dtype=float).ravel()
        upper = np.asarray(kinematics.upper, dtype=float).ravel()
        n = lower.size
        if len(params.stiffness) != n:
            raise ValueError(
                f"params.stiffness and params.damping must have {n} entries (the kinematics has {n} "
                f"joints), got {len(params.stiffness)}"
            )
        if np.any(upper - lower < 2 * params.limit_margin):
            raise ValueError("limit_margin leaves no room between the joint limits")
        self._kin, self._params, self._n = kinematics, params, n
        self._task = "pose" if wrench_size == 6 else "position"
        self._lo, self._hi = lower + params.limit_margin, upper - params.limit_margin
        # the soft limits' 2 a h^2: a command at distance d of a limit moves toward it by at
        # most h sqrt(2 a d) = sqrt(2 a h^2 d) per step
        dec = params.limit_deceleration
        self._brake = None if dec is None else 2.0 * dec * params.time_step**2
        self._state = self.DeclareVectorInputPort("state", 2 * n)
        self._desired = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._wrench = self.DeclareVectorInputPort("handle_wrench", wrench_size)
        self._mode_in = self.DeclareVectorInputPort("mode", 1)
        self._gains_in = self.DeclareVectorInputPort("gains", 2 * n)
        self._accepted = self.DeclareVectorInputPort("accepted_desired_state", 2 * n)
        self._refused = self.DeclareVectorInputPort("command_refused", 1)
        self._mode_param = self.DeclareNumericParameter(
            BasicVector([1.0 if params.mode == "active" else 0.0])
        )
        self._gains_param = self.DeclareNumericParameter(
            BasicVector(np.concatenate([params.stiffness, params.damping]))
        )
        s0 = 1.0 if params.mode == "active" else 0.0
        self._out = self.DeclareDiscreteState(2 * n)
        self._dq = self.DeclareDiscreteState(n)
        self._tau = self.DeclareDiscreteState(n)
        self._status = self.DeclareDiscreteState(5)
        # [K in use (n), C in use (n), blend s, saturated flags (n)]
        self._internal = self.DeclareDiscreteState(
            np.concatenate([params.stiffness, params.damping, [s0], np.zeros(n)])
        )
        self.DeclareStateOutputPort("desired_state", self._out)
        self.DeclareStateOutputPort("delta_q", self._dq)
        self.DeclareStateOutputPort("joint_torque", self._tau)
        self.DeclareStateOutputPort("status", self._status)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=params.time_step, offset_sec=0.0, update=self._update
        )

    @property
    def params(self) -> JointAdmittanceParams:
        return self._params

    @property
    def num_joints(self) -> int:
        return self._n

    # -- the update ------------------------------------------------------------------------
    def _targets(self, context, K, C, status):
        """(K target, C target, mode target) from the ports when connected, else parameters."""
        n = self._n
        gains = context.get_numeric_parameter(self._gains_param).get_value()
        if self._gains_in.HasValue(context):
            g = self._gains_in.Eval(context)
            if np.all(np.isfinite(g)) and np.all(g > 0):
                gains = g
            else:
                status[3] += 1.0
                gains = np.concatenate([K, C])
        mode = float(context.get_numeric_parameter(self._mode_param).GetAtIndex(0))
        if self._mode_in.HasValue(context):
            m = float(self._mode_in.Eval(context)[0])
            if math.isfinite(m):
                mode = m
            else:
                status[3] += 1.0
                mode = math.nan
        return gains[:n], gains[n:], mode

    def _update(self, context, discrete_state):
        n, p, h = self._n, self._params, self._params.time_step
        internal = context.get_discrete_state(self._internal).get_value().copy()
        status = context.get_discrete_state(self._status).get_value().copy()
        K, C, s, saturated = internal[:n], internal[n : 2 * n], internal[2 * n], internal[2 * n + 1 :]
        K_target, C_target, mode = self._targets(context, K, C, status)
        x = self._state.Eval(context)
        xd = self._desired.Eval(context)
        F = self._wrench.Eval(context)
        inputs = [x, xd, F]
        refused = False
        if self._refused.HasValue(context) != self._accepted.HasValue(context):
            raise RuntimeError(
                "JointAdmittance: connect both accepted_desired_state and command_refused, or neither"
            )
        if self._refused.HasValue(context):
            accepted = self._accepted.Eval(context)
            r = self._refused.Eval(context)
            inputs += [accepted, r]
            refused = bool(r[0] > 0.5)
        if not all(np.all(np.isfinite(v)) for v in inputs):
            if status[2] == 0.0:
                _LOG.warning(
                    "JointAdmittance: non-finite input at t = %.4f s, command held", context.get_time()
                )
            status[1] += 1.0
            status[2] = 1.0
            held = context.get_discrete_state(self._out).get_value().copy()
            held[n:] = 0.0
            discrete_state.set_value(self._out, held)
            discrete_state.set_value(self._status, status)
            return
        status[2] = 0.0
        q, v, q_d, qdot_d = x[:n], x[n:], xd[:n], xd[n:]
        # gains: rate-limited in log space
        step = p.gain_log_rate * h
        K = K * np.exp(np.clip(np.log(K_target / K), -step, step))
        C = C * np.exp(np.clip(np.log(C_target / C), -step, step))
        # mode blend
        w_old = s * s * (3 - 2 * s)
        if math.isfinite(mode):
            s = min(max(s + math.copysign(h / p.mode_blend_time, mode - 0.5), 0.0), 1.0)
        w = s * s * (3 - 2 * s)
        base = (1 - w) * q_d + w * q
        dq = context.get_discrete_state(self._dq).get_value()
        if refused:
            dq = accepted[:n] - base
        # eq. 25 and the admittance of eq. 26 (exact for tau held over the step)
        J = np.asarray(self._kin.jacobian(q, self._task), dtype=float)
        tau = J.T @ F
        r = h * K / C
        dq_new = np.exp(-r) * dq - np.expm1(-r) * tau / K
        q_a = base + dq_new
        qdot_a = (1 - w) * qdot_d + w * v + (q - q_d) * (w - w_old) / h + (dq_new - dq) / h
        # joint limits (soft with limit_deceleration): the step's window [lo_k, hi_k]
        lo_k, hi_k = self._lo, self._hi
        if self._brake is not None:
            # from the command sent on: the walls' when they refused (the update re-based on
            # it), else this system's own last output
            prev = accepted[:n] if refused else context.get_discrete_state(self._out).get_value()[:n]
            lo, hi = self._lo, self._hi
            lo_k = np.minimum(np.maximum(lo, prev - np.sqrt(self._brake * np.maximum(prev - lo, 0.0))), hi)
            hi_k = np.maximum(np.minimum(hi, prev + np.sqrt(self._brake * np.maximum(hi - prev, 0.0))), lo)
        below, above = q_a < lo_k, q_a > hi_k
        sat = below | above
        kind = np.zeros(n)  # 1: at a limit, 2: braked approaching one
        if np.any(sat):
            at_limit = (below & (lo_k <= self._lo)) | (above & (hi_k >= self._hi))
            braked = sat & ~at_limit
            q_a = np.clip(q_a, lo_k, hi_k)
            # the admittance state is kept within [min(lo_k - base, 0), max(hi_k - base, 0)]:
            # what the window needs, but never a deflection out of the window that the
            # user's torque did not make (see "Safety limits" in the class docstring)
            kept = np.clip(dq_new, np.minimum(lo_k - base, 0.0), np.maximum(hi_k - base, 0.0))
            dq_new = np.where(sat, kept, dq_new)
            if np.any(braked):
                qdot_a = np.where(braked, (q_a - prev) / h, qdot_a)
                status[4] += 1.0
            qdot_a = np.where(at_limit, 0.0, qdot_a)
            if np.any(at_limit):
                status[0] += 1.0
            kind = np.where(at_limit, 1.0, np.where(braked, 2.0, 0.0))
            for j in np.flatnonzero(sat & (saturated != kind)):
                side = "lower" if below[j] else "upper"
                if at_limit[j]:
                    _LOG.warning(
                        "JointAdmittance: joint %d command saturated at its %s limit %.4f rad (t = %.4f s)",
                        j + 1,
                        side,
                        q_a[j],
                        context.get_time(),
                    )
                elif saturated[j] == 0.0:
                    _LOG.warning(
                        "JointAdmittance: joint %d command braked approaching its %s limit (t = %.4f s)",
                        j + 1,
                        side,
                        context.get_time(),
                    )
        internal[:n], internal[n : 2 * n], internal[2 * n] = K, C, s
        internal[2 * n + 1 :] = kind
        discrete_state.set_value(self._out, np.concatenate([q_a, qdot_a]))
        discrete_state.set_value(self._dq, dq_new)
        discrete_state.set_value(self._tau, tau)
        discrete_state.set_value(self._status, status)
        discrete_state.set_value(self._internal, internal)

    # -- context access --------------------------------------------------------------------
    def SetInitialPosition(self, context, q) -> None:
        """Sets the held command to [q; 0] and Dq to 0 (the output before the first update
        and on a fault at the first sample)."""
        q = np.asarray(check_vector("q", np.asarray(q, dtype=float).ravel(), self._n, unit="rad"))
        context.SetDiscreteState(self._out, np.concatenate([q, np.zeros(self._n)]))
        context.SetDiscreteState(self._dq, np.zeros(self._n))

    def SetGains(self, context, stiffness, damping, immediately: bool = False) -> None:
        """Sets the target diag K (N m/rad) and C (N m s/rad), each (n,) > 0 (ValueError naming
        the parameter otherwise). The gains in use follow at gain_log_rate, or at once with
        ``immediately`` (only before a run: that can make qdot_a jump)."""
        K, C = _check_gains(self._n, stiffness, damping)
        context.get_mutable_numeric_parameter(self._gains_param).SetFromVector(np.concatenate([K, C]))
        if immediately:
            internal = context.get_discrete_state(self._internal).get_value().copy()
            internal[: 2 * self._n] = np.concatenate([K, C])
            context.SetDiscreteState(self._internal, internal)

    def SetMode(self, context, mode: str, immediately: bool = False) -> None:
        """Sets the target mode, "assistive" (eq. 26) or "active" (eq. 27); the blend follows
        over mode_blend_time, or at once with ``immediately`` (only before a run)."""
        check_choice("mode", mode, _MODES)
        value = 1.0 if mode == "active" else 0.0
        context.get_mutable_numeric_parameter(self._mode_param).SetAtIndex(0, value)
        if immediately:
            internal = context.get_discrete_state(self._internal).get_value().copy()
            internal[2 * self._n] = value
            context.SetDiscreteState(self._internal, internal)

    def GetGains(self, context) -> typing.Tuple[np.ndarray, np.ndarray]:
        """The diag K and C in use now (they lag a switch by the rate limit)."""
        internal = context.get_discrete_state(self._internal).get_value()
        return internal[: self._n].copy(), internal[self._n : 2 * self._n].copy()

    def GetModeBlend(self, context) -> float:
        """w in [0, 1]: 0 assistive (eq. 26), 1 active (eq. 27), between during a change."""
        s = float(context.get_discrete_state(self._internal).GetAtIndex(2 * self._n))
        return s * s * (3 - 2 * s)

    def GetLimitCount(self, context) -> int:
        """Steps in which at least one joint command saturated at its limit."""
        return int(context.get_discrete_state(self._status).GetAtIndex(0))

    def GetBrakeCount(self, context) -> int:
        """Steps in which at least one joint command was braked approaching its limit (soft
        limits, ``limit_deceleration``)."""
        return int(context.get_discrete_state(self._status).GetAtIndex(4))

    def GetFaultCount(self, context) -> int:
        """Steps held on a non-finite input."""
        return int(context.get_discrete_state(self._status).GetAtIndex(1))

    def IsFaulted(self, context) -> bool:
        """True when the last sample was non-finite (the command is held)."""
        return bool(context.get_discrete_state(self._status).GetAtIndex(2))

    def GetRejectedInputCount(self, context) -> int:
        """Steps in which a gains or mode input was ignored (non-finite or non-positive)."""
        return int(context.get_discrete_state(self._status).GetAtIndex(3))
