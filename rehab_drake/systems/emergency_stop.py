"""The soft emergency stop of paper 001 (sections 4.7 and 5.2.3): a DMP with f = 0 (eq. 9)."""

import dataclasses as dc
import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from rehab_drake.common.validation import check_positive, check_time_step, check_vector
from rehab_drake.systems.dmp import transformation_step

__all__ = ["SoftEmergencyStop", "SoftEmergencyStopParams"]


@dc.dataclass(frozen=True)
class SoftEmergencyStopParams:
    """Parameters of SoftEmergencyStop.

    Paper 001 gives the structure (a linear DMP, eq. 9 with f_q = 0, to the rest pose and
    back; a 10 ms controller) and the rest pose (heave 0.3 m, roll = pitch = 0, passed to
    the system in joint space), but no gains or times; the values below are choices.

    Attributes:
        alpha_z: gain of eq. 9 (> 0); beta_z = alpha_z / 4 (critically damped, section 4.2).
            25, as ``PhaseStoppingDmpParams``.
        tau: temporal factor of the stop DMP in s (> 0). With alpha_z = 25, 3 s gives the
            DMP a double pole at alpha_z / (2 tau) = 4.2 /s.
        alpha_g: goal filter, tau g' = alpha_g (g_target - g) (> 0): the DMP's goal moves to
            the rest pose (or back) with the time constant tau / alpha_g (0.4 s by default)
            instead of jumping, so the command's acceleration is continuous and its jerk
            bounded (the goal filter of Ijspeert et al. 2013, section 2.1.4).
        handback_time: time in s (> 0) over which the exercise's relative velocity ramps
            from 0 to 1 (a quintic smoothstep) once the command is back at the pose it left.
        arrive_tol: distance (joint units, > 0) from the pose left at which the return counts
            as arrived; the remainder fades out during the hand-back.
        arrive_tol_velocity: speed (joint units per s, > 0) below which the return counts as
            arrived.
        time_step: sample time in s, in (0, 0.1] (10 ms in paper 001).
    """

    alpha_z: float = 25.0
    tau: float = 3.0
    alpha_g: float = 7.5
    handback_time: float = 1.0
    arrive_tol: float = 1e-5
    arrive_tol_velocity: float = 1e-4
    time_step: float = 0.01

    def __post_init__(self):
        check_positive("alpha_z", self.alpha_z)
        check_positive("tau", self.tau, "s")
        check_positive("alpha_g", self.alpha_g)
        check_positive("handback_time", self.handback_time, "s")
        check_positive("arrive_tol", self.arrive_tol)
        check_positive("arrive_tol_velocity", self.arrive_tol_velocity)
        check_time_step("time_step", self.time_step)

    @property
    def beta_z(self) -> float:
        """alpha_z / 4: eq. 9 critically damped (section 4.2)."""
        return self.alpha_z / 4.0


def _smoothstep(s: float) -> float:
    """Quintic 0 -> 1 on [0, 1] with zero first and second derivatives at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


class SoftEmergencyStop(LeafSystem):
    """Brings the joint command softly to a rest pose while a button is pressed, and back.

    .. pydrake_system::

        name: SoftEmergencyStop
        input_ports:
        - button
        - exercise_position
        output_ports:
        - position
        - velocity
        - relative_velocity
        - mode

    Paper 001, section 4.7 (Fig. 6's emergency block) and section 5.2.3: while the button is
    pressed the exercise stops and a DMP, eq. 9 with f_q = 0, moves the platform smoothly to
    a rest pose; when it is released the same DMP brings the platform back to the pose it
    left and the exercise continues from where it stopped. Every ``time_step`` h the system
    reads ``button`` (>= 0.5 is pressed) and ``exercise_position`` (the exercise's command,
    e.g. ``PhaseStoppingDmp``'s ``position``) and is in one of these modes (``mode``):

    - 0, follow: ``position`` is the exercise's command (sampled: one step behind it), and
      ``relative_velocity`` nu = 1.
    - 1, to rest: nu = 0, so the exercise's phase is held (connect nu to the exercise's
      relative velocity; see below). The stop DMP, tau z' = alpha_z (beta_z (g - y) - z),
      tau y' = z (eqs. 9-10, f_q = 0, alpha_z = 4 beta_z), starts from the command's
      position, velocity (z = tau v) and acceleration (through its initial goal), so neither
      jumps at the press, and its goal g relaxes to the rest pose, tau g' = alpha_g (rest - g).
      Each step is the exact one of ``transformation_step`` (the same as PhaseStoppingDmp's)
      with u = alpha_z beta_z g linear over the step.
    - 2, back: on release the DMP's goal relaxes instead toward the exercise's (held)
      command, from wherever the DMP is, so the return starts without a jump too; it arrives
      when within ``arrive_tol`` of it and slower than ``arrive_tol_velocity``.
    - 3, hand back: nu ramps from 0 to 1 over ``handback_time`` (quintic smoothstep, nu' = 0
      at both ends) so the exercise accelerates from rest without a jump, and ``position`` =
      the exercise's command plus the remainder left at arrival, faded out by the same ramp;
      then mode 0. A press during the return or the hand-back goes to mode 1 from the
      command's current position, velocity and acceleration.
    - 4, fault hold: a non-finite ``button``, or a non-finite ``exercise_position`` while it
      is needed (modes 0, 2 and 3), holds the last command (velocity 0, nu = 0) and is
      counted (``GetFaultCount``). The next finite sample goes to rest (button pressed) or
      returns smoothly to the exercise's command (released), so recovery makes no jump. In
      mode 1 a non-finite exercise command is counted but the travel to rest goes on, also
      once the button is released: the return starts at the first finite command (a return
      toward a NaN target would send NaN on).

    Connecting the exercise: ``relative_velocity`` goes to the exercise's relative velocity
    (``ReversibleDmp``'s input; with an exercise that slows its own phase, multiply the two).
    ``PhaseStoppingDmp`` reads eq. 15's epsilon instead of nu: feed it
    epsilon = (1 / nu - 1) / alpha_px, and a large finite value (1e300) at nu = 0, which
    gives it nu = 1 / (1 + alpha_px epsilon) = 0 to within rounding (a non-finite epsilon
    would count as its fault). Holding the last command at a fault stops the command at
    once (its velocity jumps to 0): a fault is not a smooth event.

    A button pressed from t = 0 works: nu is 0 until the first update, which takes the
    exercise's first command as the starting pose (at rest) and goes to the rest pose. A
    button never released keeps the command at rest.

    Choices where the paper is unclear: the goal filter (a DMP whose goal jumps to the rest
    pose has a step in acceleration, so an unbounded jerk as h -> 0); holding the exercise by
    a relative velocity nu (paper 000's eq. 9, as ``ReversibleDmp`` reads it; paper 001's
    eq. 15 slows the phase by the same factor) rather than by freezing its output, and
    ramping nu at the hand-back; joint space throughout (for the 3-PRS the rest pose heave
    0.3 m, roll = pitch = 0 is q = 0 through ``Ankle3PrsKinematics.inverse``).

    Outputs are state, so the system never forms an algebraic loop (``position`` lags the
    exercise by one step). ``velocity`` is z / tau in modes 1-2 and the backward difference
    of ``position`` otherwise. The rest pose is a numeric parameter (``SetRestPose``). The
    system is float-only (its modes are logic).

    Args:
        rest_position: (n,) the rest pose in joint space.
        params: see SoftEmergencyStopParams.
        initial_position: (n,) the command before the first update; None takes the rest
            pose. The first update replaces it with the exercise's first command.

    References:
        Abu-Dakka et al., "Passive Exercise Adaptation for Ankle Rehabilitation Based on
        Learning Control Framework", Sensors 20(21), 2020 (paper 001), eqs. 9-10, section 4.7
        and section 5.2.3 (Figs. 14-15). Ijspeert et al., "Dynamical movement primitives",
        Neural Computation 25, 2013 (goal filter).
    """

    FOLLOW, TO_REST, BACK, HAND_BACK, FAULT = 0, 1, 2, 3, 4

    def __init__(
        self,
        rest_position,
        params: SoftEmergencyStopParams = SoftEmergencyStopParams(),
        initial_position=None,
    ):
        super().__init__()
        if not isinstance(params, SoftEmergencyStopParams):
            raise ValueError(f"params must be a SoftEmergencyStopParams, got {type(params)}")
        rest = np.array(check_vector("rest_position", rest_position))
        n = rest.size
        start = (
            rest.copy()
            if initial_position is None
            else np.array(check_vector("initial_position", initial_position, n))
        )
        self._n, self._params, self._h = n, params, params.time_step
        self._phi, self._g0, self._g1 = transformation_step(
            params.alpha_z, params.beta_z, params.tau, params.time_step
        )
        self._g0_list, self._g1_list = self._g0.tolist(), self._g1.tolist()
        self._goal_decay = math.exp(-params.alpha_g * params.time_step / params.tau)
        self._rest_index = self.DeclareNumericParameter(BasicVector(rest))
        self._button = self.DeclareVectorInputPort("button", 1)
        self._command = self.DeclareVectorInputPort("exercise_position", n)
        groups = [
            self.DeclareDiscreteState(start),
            self.DeclareDiscreteState(n),
            self.DeclareDiscreteState(np.array([0.0])),  # nu = 0 until the first update
            self.DeclareDiscreteState(np.array([float(self.FOLLOW)])),
            # [z (n), g (n), acceleration (n), remainder (n), ramp sigma, faults, started]
            self.DeclareDiscreteState(np.zeros(4 * n + 3)),
        ]
        for name, group in zip(
            ("position", "velocity", "relative_velocity", "mode"), groups[:4], strict=True
        ):
            self.DeclareStateOutputPort(name, group)
        self._position, self._velocity, self._nu, self._mode, self._internal = (int(g) for g in groups)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=params.time_step, offset_sec=0.0, update=self._update
        )

    # -- facts -----------------------------------------------------------------------------
    @property
    def params(self) -> SoftEmergencyStopParams:
        return self._params

    @property
    def n_dof(self) -> int:
        return self._n

    # -- helpers ---------------------------------------------------------------------------
    # The n-vectors here are a few entries (3 on the ankle), so the step works on plain
    # floats and lists: in pydrake each numpy call on a 3-vector costs about a microsecond, a
    # dozen times the float arithmetic. The operations are those of the vector form, element
    # by element in the same order, so the results are the same to the bit. The one numpy
    # call left, Phi [y; z], is a matrix product that numpy rounds with fused multiply-adds,
    # which plain floats cannot reproduce.
    def _dmp_start(self, y, v, a):
        """(z, g) that give the stop DMP the command's velocity v and acceleration a at y:
        z = tau v, and eq. 9's y'' = alpha_z (beta_z (g - y) - z) / tau^2 = a (lists)."""
        p = self._params
        tau, tau2 = p.tau, p.tau**2
        z = [tau * vj for vj in v]
        g = [yj + (tau2 * aj / p.alpha_z + zj) / p.beta_z for yj, aj, zj in zip(y, a, z, strict=True)]
        return z, g

    def _dmp_step(self, y, z, g, target):
        """One exact step of eqs. 9-10 with f_q = 0 while the goal relaxes toward ``target``.
        Returns (y, z, g, velocity, acceleration) after the step, as lists."""
        p = self._params
        decay, tau, tau2 = self._goal_decay, p.tau, p.tau**2
        alpha_z, beta_z = p.alpha_z, p.beta_z
        k = alpha_z * beta_z
        (a0, a1), (b0, b1) = self._g0_list, self._g1_list
        free = (self._phi @ np.array((y, z))).tolist()  # Phi [y; z]
        y_new, z_new, g_new, acc = [], [], [], []
        for j in range(self._n):
            gj, tj = g[j], target[j]
            gn = tj + (gj - tj) * decay  # the goal filter, exact over the step
            u0, u1 = k * gj, k * gn
            du = u1 - u0
            yn = free[0][j] + a0 * u0 + b0 * du  # eqs. 9-10 with u = alpha_z beta_z g
            zn = free[1][j] + a1 * u0 + b1 * du
            y_new.append(yn)
            z_new.append(zn)
            g_new.append(gn)
            acc.append(alpha_z * (beta_z * (gn - yn) - zn) / tau2)
        return y_new, z_new, g_new, [zj / tau for zj in z_new], acc

    # -- the step --------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        n, h, p = self._n, self._h, self._params
        states = context.get_discrete_state()
        y = states.get_value(self._position).tolist()
        v = states.get_value(self._velocity).tolist()
        (mode_old,) = states.get_value(self._mode).tolist()
        mode = int(round(mode_old))
        internal = states.get_value(self._internal).tolist()
        z, g, a, rem = internal[:n], internal[n : 2 * n], internal[2 * n : 3 * n], internal[3 * n : 4 * n]
        sigma, faults, started = internal[4 * n :]
        b = float(self._button.Eval(context)[0])
        q = self._command.Eval(context).tolist()
        q_ok = all(math.isfinite(qj) for qj in q)
        zeros = [0.0] * n

        if not math.isfinite(b) or (not q_ok and (mode != self.TO_REST or not started)):
            faults += 1.0  # hold the last command; the exercise is held too
            mode, v, a, z, g, nu = self.FAULT, zeros, zeros, zeros, y, 0.0
        else:
            if not q_ok:
                faults += 1.0  # counted; the travel to rest does not need the command
            if not started:  # the first command is the starting pose, at rest
                y, v, a, started = q, zeros, zeros, 1.0
            pressed = b >= 0.5
            if pressed and mode != self.TO_REST:
                if mode != self.BACK:  # the DMP takes over from the command as it moves
                    z, g = self._dmp_start(y, v, a)
                mode = self.TO_REST
            elif not pressed and mode in (self.TO_REST, self.FAULT) and q_ok:
                # (released with a non-finite exercise command: the travel to rest goes on
                # until the command to return to is finite)
                if mode == self.FAULT:
                    z, g = zeros, y
                mode = self.BACK
            if mode in (self.TO_REST, self.BACK):
                if mode == self.TO_REST:
                    target = context.get_numeric_parameter(self._rest_index).get_value().tolist()
                else:
                    target = q
                y_new, z, g, v_new, a = self._dmp_step(y, z, g, target)
                nu = 0.0
                if mode == self.BACK and (  # all(<=) is np.max(..) <=, False on a NaN as well
                    all(abs(yj - qj) <= p.arrive_tol for yj, qj in zip(y_new, q, strict=True))
                    and all(abs(vj) <= p.arrive_tol_velocity for vj in v_new)
                ):
                    mode, rem, sigma = self.HAND_BACK, [yj - qj for yj, qj in zip(y_new, q, strict=True)], 0.0
            else:
                if mode == self.HAND_BACK:
                    sigma = min(sigma + h / p.handback_time, 1.0)
                    s = _smoothstep(sigma)
                    y_new = [qj + (1.0 - s) * rj for qj, rj in zip(q, rem, strict=True)]
                    nu = s
                    if sigma >= 1.0:
                        mode, rem = self.FOLLOW, zeros
                else:
                    y_new, nu = q, 1.0
                v_new = [(yn - yj) / h for yn, yj in zip(y_new, y, strict=True)]
                a = [(vn - vj) / h for vn, vj in zip(v_new, v, strict=True)]
            y, v = y_new, v_new
        discrete_state.set_value(self._position, np.array(y))
        discrete_state.set_value(self._velocity, np.array(v))
        discrete_state.get_mutable_value(self._nu)[0] = nu
        if mode != mode_old:  # the update starts from the current state (Drake's DiscreteValues)
            discrete_state.get_mutable_value(self._mode)[0] = float(mode)
        discrete_state.set_value(self._internal, np.array([*z, *g, *a, *rem, sigma, faults, started]))

    # -- context access --------------------------------------------------------------------
    def SetState(self, context, position):
        """Starts at ``position`` (n,), at rest, following the exercise (mode 0), faults
        cleared; the first update then takes the exercise's command as its starting pose
        (nu = 0 until then, so a button pressed at t = 0 holds the exercise from its start)."""
        y = np.array(check_vector("position", position, self._n))
        context.SetDiscreteState(self._position, y)
        context.SetDiscreteState(self._velocity, np.zeros(self._n))
        context.SetDiscreteState(self._nu, [0.0])
        context.SetDiscreteState(self._mode, [float(self.FOLLOW)])
        context.SetDiscreteState(self._internal, np.zeros(4 * self._n + 3))

    def SetRestPose(self, context, rest_position):
        """Changes the rest pose (n,) in joint space in ``context``."""
        rest = check_vector("rest_position", rest_position, self._n)
        context.get_mutable_numeric_parameter(self._rest_index).SetFromVector(np.array(rest))

    def GetRestPose(self, context) -> np.ndarray:
        """The rest pose (n,) in ``context``."""
        return context.get_numeric_parameter(self._rest_index).get_value().copy()

    def GetMode(self, context) -> int:
        """0 follow, 1 to rest, 2 back, 3 hand back, 4 fault hold."""
        return int(round(context.get_discrete_state(self._mode).GetAtIndex(0)))

    def GetFaultCount(self, context) -> int:
        """Number of steps with a non-finite button or exercise command."""
        return int(context.get_discrete_state(self._internal).get_value()[4 * self._n + 1])
