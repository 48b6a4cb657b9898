"""The H-MAN path experiment's side of the protective stop: what lies between the
SafetySupervisor (``rehab_drake.systems.safety_supervisor``) and an impedance controller that
tracks a moving reference (``HmanStopLayer``), and the handle's workspace it checks.

HmanStopLayer sits on the controller's side of the seam (``diagram.py`` says why: it carries
out, inside paper 003's loop, the stop the station's supervisor decides on). It stays here,
the experiment's own, rather than in ``rehab_drake.systems``: it is written against this
experiment's loop, not a published controller's ports. Its ``live`` input is the vector the
experiment's controller assembles (``MakeHmanController``: [R, e, e_dot, u1], e against the
learned X_d); it recomputes that controller's feed-forward (``FeedForward``: u1 = M_d Xdd +
B_d Xdot - f, eq. 14 on the learned path); its hold moves the damping -(K_d + D) e_dot of
AdaptiveImpedanceController's law into u1; and it turns the reference's frame with the
controller's own PathFrame. No other experiment runs that loop: the others' supervisors
stop a joint command, which SafetySupervisor holds itself (its ``safe_command``) or
SoftEmergencyStop brings to rest. A second experiment running paper 003's controller would
be the time to move it, with the loop's assembly, to ``rehab_drake.systems``."""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from rehab_drake.common.validation import check_int, check_positive, check_time_step, check_vector
from rehab_drake.systems import (
    PathFrame,
    SafetySupervisor,
    SafetySupervisorParams,
)

__all__ = ["HmanStopLayer", "HmanWorkspace", "StopProfile"]

#: Modes of the supervisor's ``status[0]``.
_RUNNING, _STOPPED, _RESUMING = 0.0, 1.0, 2.0
#: Layout of HmanStopLayer's state: the reference the stop starts from ("origin": time,
#: X (2), V (2), A (2), frame angle, frame rate, measured force to fade (2)), the same for
#: a stop latched while resuming ("next"), the last good force sample (2), the force peak
#: since the supervisor's last check, a non-finite flag, and the mode the last update saw.
_ORIGIN, _NEXT = 0, 11
_GOOD, _PEAK, _BAD, _MODE = 22, 24, 25, 26
_STATE_SIZE = 27


def HmanWorkspace(plant, robot, joint_names, margin: float):
    """(lower, upper): the handle's table, the H-MAN's x and y joint limits (m, world x and
    y: the identity Jacobian) less ``margin`` m: where the supervisor lets the reference go."""
    joints = [plant.GetJointByName(name, robot) for name in joint_names]
    lower = np.array([j.position_lower_limits()[0] for j in joints]) + margin
    upper = np.array([j.position_upper_limits()[0] for j in joints]) - margin
    if not np.all(lower < upper):
        raise ValueError(f"workspace_margin ({margin} m) leaves no workspace: lower {lower}, upper {upper}")
    return lower, upper


def _Quintic(u: float):
    """s(u) = 10 u^3 - 15 u^4 + 6 u^5 on [0, 1] (held outside) and its first two derivatives."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    return (
        u**3 * (10.0 - 15.0 * u + 6.0 * u * u),
        30.0 * u * u * (1.0 - u) ** 2,
        60.0 * u * (1.0 - u) * (1.0 - 2.0 * u),
    )


class StopProfile:
    """The reference's soft stop from its state at the stop, (X_s, V_s, A_s), over T s:

        X(t) = X_s + V_s T G(u) + A_s T^2 H(u),   u = (t - t_s) / T,

    G' = 1 - s(u) (s the quintic smoothstep: the velocity fades from V_s to 0 with zero
    slope at both ends) and H' = u (1 - u)^2 (the acceleration starts at A_s and the
    velocity it adds returns to 0): position, velocity and acceleration are continuous at
    the stop and the reference is at rest from t_s + T on, V_s T / 2 + A_s T^2 / 12 from
    X_s. The path frame's angle comes to rest the same way (its rate fades as G')."""

    @staticmethod
    def G(u: float):
        """(G, G', G'') at u (G(1) = 1/2, held beyond)."""
        if u >= 1.0:
            return 0.5, 0.0, 0.0
        s, ds, _ = _Quintic(u)
        return u - u**4 * (2.5 - 3.0 * u + u * u), 1.0 - s, -ds

    @staticmethod
    def H(u: float):
        """(H, H', H'') at u (H(1) = 1/12, held beyond)."""
        if u >= 1.0:
            return 1.0 / 12.0, 0.0, 0.0
        return (
            u * u * (0.5 - 2.0 * u / 3.0 + 0.25 * u * u),
            u * (1.0 - u) ** 2,
            (1.0 - u) * (1.0 - 3.0 * u),
        )


class HmanStopLayer(LeafSystem):
    """Guards the measured force and carries out the SafetySupervisor's stop for an
    impedance controller that tracks a moving reference (paper 003's scheme on the H-MAN).

    .. pydrake_system::

        name: HmanStopLayer
        input_ports:
        - sensed_force
        - status
        - desired_state
        - desired_acceleration
        - live
        - handle_state
        - damping
        output_ports:
        - guarded_force
        - supervised_force
        - controller_inputs
        - reference

    Inputs: ``sensed_force`` the measured human force f_h (2, N, world; possibly with
    injected faults); the supervisor's ``status`` (its mode and the window the next command
    must lie in, as SafetySupervisor documents them); the live reference ``desired_state``
    [X_d; Xdot_d] (4) and ``desired_acceleration`` Xdd_d (2); ``live`` the controller's
    inputs as the paper's loop computes them [R (4, row-major [m; n]), e (2), e_dot (2),
    u1 (2)]; ``handle_state`` [X; Xdot] (4); the controller's adapted ``damping`` D (4,
    row-major, task frame).

    Outputs:

    - ``guarded_force`` [f for the feed-forward (2), f for the learner (2)]: the sample
      itself while it is good (finite, |f| below the supervisor's stop force); otherwise the
      last good sample for the feed-forward (so a NaN never reaches the controller, whose
      own safe state, zero force, would step the force) and NaN for the learner (which
      rejects the sample: its memory is left unchanged). While a stop is latched or the
      robot resumes after a reset the learner gets NaN too: it does not learn from the
      user's force against a hold.
    - ``supervised_force`` (1): the largest |f| over the control samples since the
      supervisor's last check (NaN if one was not finite), so a supervisor that checks every
      ``safety.time_step`` (10 ms) still sees every sample the consumers used.
    - ``controller_inputs`` [R (4), e (2), e_dot (2), u1 (2)] and ``reference`` [X_r, V_r]
      (4), the reference tracked (what the disturbance of eq. 12 and the logs read): while
      the supervisor runs and lets the command through, ``live`` and ``desired_state`` as
      they are (the same numbers: the paper's loop unchanged); on a stop (latched, or a
      command outside the supervisor's window, which it holds back and stops on at its next
      check) the errors against StopProfile's reference, which starts from the position,
      velocity and acceleration of the last sample's reference, in a frame whose rotation
      comes to rest likewise; after a reset the quintic blend from the stopped reference to
      the live one over ``rest_time`` (the supervisor's). ``reference`` reads no input that
      depends on the plant's state, so the plant's update, which reads it through eq. 12
      before the controllers update, does not make the layer compute the controller's
      inputs twice a step.

    Choices. The hold: the robot is held by its impedance around a point that comes to rest
    within ``stop_time`` s along the reference's own motion, rather than the supervisor's
    hold of the last command at zero velocity: at 0.63 m/s that hold asks K_d v = 63 N in
    one step (clamped at 50 N), a jolt to the user's hand. The profile keeps the force
    continuous: measured across an emergency stop (3 cycles, 1 ms samples), 0.3 N per step
    at most, where the running loop's median is 0.06 N and its 99th percentile 6 N. During
    the stop the feed-forward's -f_h fades out with the quintic (and fades in over the
    resume): the measurement is not trusted after a stop, so the hold does not act on it.
    The adaptive gains do not learn from a stopped interval: during a stop the controller
    gets e_dot = 0 (eq. 20's K_dot = theta_k e_dot e^T and D_dot = theta_d e_dot e_dot^T
    vanish: K and D are held) and the damping -(K_d + D) e_dot it would have applied is
    added to u1 in the world frame instead, the same force; they adapt again from the
    reset. A stop's reference stays inside the workspace [lower, upper]: if the profile's
    path would leave it, its time is halved until it does not, and the result is clipped to
    it. A fault whose samples look like a force (a dropout's or a stuck reading's value, a
    bias, noise below the stop force, a clipped reading) passes to the learner and u1 until
    the supervisor stops on it (stale, over the stop force, or the reference the learner
    then makes leaving the window). Float only.

    Args:
        params: the supervisor's parameters (stop force, rest_time, its period).
        path_frame: the controller's PathFrame (its turning rate at the stop time).
        lower, upper: (2,) the workspace, m.
        stop_time: T of StopProfile, s (> 0).
        time_step: the control period, s; the supervisor's period must be a whole number of it.
        model_mass, model_damping: M_d, B_d of the feed-forward (kg, N s/m).
        kd: K_d of the controller (2, task frame, N s/m).
        status_size: the supervisor's ``status_size``.
    """

    def __init__(
        self,
        params: SafetySupervisorParams,
        path_frame: PathFrame,
        lower,
        upper,
        stop_time: float,
        time_step: float,
        model_mass: float,
        model_damping: float,
        kd,
        status_size: int,
    ):
        super().__init__()
        if not isinstance(params, SafetySupervisorParams):
            raise ValueError(f"params must be a SafetySupervisorParams, got {type(params)}")
        if not isinstance(path_frame, PathFrame):
            raise ValueError(f"path_frame must be a PathFrame, got {type(path_frame)}")
        self._frame = path_frame
        self._lower = np.asarray(check_vector("lower", lower, 2), float)
        self._upper = np.asarray(check_vector("upper", upper, 2), float)
        if not np.all(self._lower < self._upper):
            raise ValueError(f"lower must be below upper, got {self._lower}, {self._upper}")
        self._T = check_positive("stop_time", stop_time, "s")
        self._h = check_time_step("time_step", time_step)
        ratio = params.time_step / self._h
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"the supervisor's period ({params.time_step}) must be a whole number of time_step"
            )
        self._check_every = int(round(ratio))
        self._stop_force = params.stop_force
        self._range = math.inf if params.sensor_range is None else params.sensor_range
        self._rest_time = params.rest_time
        self._m, self._b = float(model_mass), float(model_damping)
        self._kd = tuple(float(v) for v in check_vector("kd", kd, 2))
        status_size = check_int("status_size", status_size, 10)
        self._w0 = len(SafetySupervisor.STATUS_FIELDS)  # the window [lower (2), upper (2)]

        self._sensed = self.DeclareVectorInputPort("sensed_force", 2)
        self._status = self.DeclareVectorInputPort("status", status_size)
        self._desired = self.DeclareVectorInputPort("desired_state", 4)
        self._accel = self.DeclareVectorInputPort("desired_acceleration", 2)
        self._live = self.DeclareVectorInputPort("live", 10)
        self._state_in = self.DeclareVectorInputPort("handle_state", 4)
        self._damping = self.DeclareVectorInputPort("damping", 4)
        initial = np.zeros(_STATE_SIZE)
        X0 = path_frame.CalcFrameVector(path_frame.path.start_time())
        initial[_ORIGIN + 7] = math.atan2(X0[5], X0[4])
        initial[_ORIGIN + 1 : _ORIGIN + 3] = X0[:2]
        initial[_NEXT : _NEXT + 11] = initial[_ORIGIN : _ORIGIN + 11]
        self._state = int(self.DeclareDiscreteState(initial))
        ticket = self.input_port_ticket
        xd = self.xd_ticket()
        self.DeclareVectorOutputPort(
            "guarded_force",
            4,
            self._calc_guarded,
            prerequisites_of_calc={ticket(self._sensed.get_index()), ticket(self._status.get_index()), xd},
        )
        self.DeclareVectorOutputPort(
            "supervised_force",
            1,
            self._calc_supervised,
            prerequisites_of_calc={ticket(self._sensed.get_index()), xd},
        )
        self.DeclareVectorOutputPort(
            "reference",
            4,
            self._calc_reference,
            prerequisites_of_calc={
                self.time_ticket(),
                xd,
                *(ticket(p.get_index()) for p in (self._status, self._desired, self._accel)),
            },
        )
        self.DeclareVectorOutputPort(
            "controller_inputs",
            10,
            self._calc_controller_inputs,
            prerequisites_of_calc={
                self.time_ticket(),
                xd,
                *(
                    ticket(p.get_index())
                    for p in (
                        self._status,
                        self._desired,
                        self._accel,
                        self._live,
                        self._state_in,
                        self._damping,
                        self._sensed,
                    )
                ),
            },
        )
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._h, offset_sec=0.0, update=self._update)

    # -- the force --------------------------------------------------------------------------
    def _good(self, f) -> bool:
        f0, f1 = f
        if not (math.isfinite(f0) and math.isfinite(f1)):
            return False
        return math.hypot(f0, f1) <= self._stop_force and max(abs(f0), abs(f1)) < self._range

    def _calc_guarded(self, context, output):
        f = self._sensed.Eval(context).tolist()
        mode = self._status.Eval(context)[0]
        if self._good(f):
            if mode == _RUNNING:
                output.SetFromVector(f + f)
                return
            output.SetFromVector(f + [math.nan, math.nan])
            return
        good = context.get_discrete_state(self._state).get_value()[_GOOD : _GOOD + 2].tolist()
        output.SetFromVector(good + [math.nan, math.nan])

    def _calc_supervised(self, context, output):
        state = context.get_discrete_state(self._state).get_value()
        f0, f1 = self._sensed.Eval(context).tolist()
        norm = math.hypot(f0, f1)
        if state[_BAD] or not math.isfinite(norm):
            output.SetAtIndex(0, math.nan)
        else:
            output.SetAtIndex(0, max(norm, state[_PEAK]))

    # -- the reference ----------------------------------------------------------------------
    def _blocked(self, status, desired) -> bool:
        """The command ``desired`` outside the supervisor's window (which it does not send)."""
        w0 = self._w0
        lo0, lo1, hi0, hi1 = status[w0 : w0 + 4].tolist()
        return not (lo0 <= desired[0] <= hi0 and lo1 <= desired[1] <= hi1)

    def _stop_reference(self, origin, t: float):
        """(X, V, A, angle, frame rate, force to fade) of the stop that started from
        ``origin`` (the state's 11 values), at t."""
        t_s, Xs, Vs, As = origin[0], np.array(origin[1:3]), np.array(origin[3:5]), np.array(origin[5:7])
        alpha, w = origin[7], origin[8]
        if math.isnan(w):  # a stop from running: the path frame at t_s
            frame = self._frame.CalcFrameVector(t_s)
            alpha, w = math.atan2(frame[5], frame[4]), frame[8]
        T = self._T
        for _ in range(8):  # shorter until the stop's path stays in the workspace
            ok = True
            for u in (0.25, 0.5, 0.75, 1.0):
                p = Xs + Vs * T * StopProfile.G(u)[0] + As * T * T * StopProfile.H(u)[0]
                if np.any(p < self._lower) or np.any(p > self._upper):
                    ok = False
                    break
            if ok:
                break
            T *= 0.5
        u = (t - t_s) / T
        G, dG, ddG = StopProfile.G(u)
        H, dH, ddH = StopProfile.H(u)
        X = Xs + Vs * (T * G) + As * (T * T * H)
        V = Vs * dG + As * (T * dH)
        A = Vs * (ddG / T) + As * ddH
        X = np.clip(X, self._lower, self._upper)
        fade = 1.0 - _Quintic(u)[0]
        return X, V, A, alpha + w * T * G, w * dG, np.array(origin[9:11]) * fade

    def _resume_reference(self, context, origin, status, t: float):
        """The blend from the stop (``origin``) to the live reference after a reset."""
        Xo, Vo, Ao, alpha_o, w_o, f_o = self._stop_reference(origin, t)
        d = self._desired.Eval(context)
        Xd, Vd, Ad = d[:2], d[2:], self._accel.Eval(context)
        # the angle from the stopped frame to the live one, continuous in t: its value at
        # the reset, then the live frame's turn since (unwrapped about its rate) less the
        # stopped frame's
        t_r = status[2]
        live, at_reset = self._frame.CalcFrameVector(t), self._frame.CalcFrameVector(t_r)
        alpha_r, w_l = math.atan2(at_reset[5], at_reset[4]), live[8]
        turn = w_l * (t - t_r)
        turn += math.remainder(math.atan2(live[5], live[4]) - alpha_r - turn, 2.0 * math.pi)
        alpha_or = self._stop_reference(origin, t_r)[3]
        phi = math.remainder(alpha_r - alpha_or, 2.0 * math.pi) + turn - (alpha_o - alpha_or)
        Tr = self._rest_time
        s, ds, dds = _Quintic((t - t_r) / Tr)
        ds, dds = ds / Tr, dds / (Tr * Tr)
        X = Xo + s * (Xd - Xo)
        V = Vo + s * (Vd - Vo) + ds * (Xd - Xo)
        A = Ao + s * (Ad - Ao) + 2.0 * ds * (Vd - Vo) + dds * (Xd - Xo)
        alpha = alpha_o + s * phi
        w = w_o + s * (w_l - w_o) + ds * phi
        return np.clip(X, self._lower, self._upper), V, A, alpha, w, (f_o, s)

    def _force(self, context, fade) -> np.ndarray:
        """The measured force u1 cancels: (f_o, s) -> f_o + s (guarded f - f_o)."""
        f_o, s = fade
        if s == 0.0:
            return f_o
        return f_o + s * (self.GetOutputPort("guarded_force").Eval(context)[:2] - f_o)

    def _law(self, context, X, V, A, alpha, w, f, frozen: bool):
        """The controller's inputs tracking X, V (A for the feed-forward) in the frame of
        ``alpha`` turning at ``w``; ``frozen``: e_dot = 0 and the damping moved to u1."""
        x = self._state_in.Eval(context)
        m0, m1 = math.cos(alpha), math.sin(alpha)
        n0, n1 = -m1, m0
        d0, d1 = x[0] - X[0], x[1] - X[1]
        e_t, e_n = m0 * d0 + m1 * d1, n0 * d0 + n1 * d1
        v0, v1 = x[2] - V[0], x[3] - V[1]
        r_t, r_n = w * e_n + m0 * v0 + m1 * v1, -w * e_t + n0 * v0 + n1 * v1
        u1 = self._m * A + self._b * V - self._force(context, f)
        if frozen:
            D = self._damping.Eval(context)
            kd0, kd1 = self._kd
            t0 = -((kd0 + D[0]) * r_t + D[1] * r_n)
            t1 = -(D[2] * r_t + (kd1 + D[3]) * r_n)
            u1 = u1 + np.array([m0 * t0 + n0 * t1, m1 * t0 + n1 * t1])
            r_t = r_n = 0.0
        return [m0, m1, n0, n1, e_t, e_n, r_t, r_n, u1[0], u1[1], X[0], X[1], V[0], V[1]]

    def _reference(self, context, state, status, t: float):
        """(X, V, A, alpha, w, f, frozen) the controller tracks off the live loop."""
        mode = status[0]
        if mode == _RESUMING:
            return (*self._resume_reference(context, state[_ORIGIN : _ORIGIN + 11], status, t), False)
        # a stop; latched while resuming: from where the resume stood
        origin = _NEXT if (mode == _STOPPED and state[_MODE] == _RESUMING) else _ORIGIN
        X, V, A, alpha, w, f = self._stop_reference(state[origin : origin + 11], t)
        return X, V, A, alpha, w, (f, 0.0), True

    def _calc_controller_inputs(self, context, output):
        status = self._status.Eval(context)
        if status[0] == _RUNNING and not self._blocked(status, self._desired.Eval(context)):
            output.SetFromVector(self._live.Eval(context))
            return
        state = context.get_discrete_state(self._state).get_value()
        ref = self._reference(context, state, status, context.get_time())
        output.SetFromVector(self._law(context, *ref)[:10])

    def _calc_reference(self, context, output):
        status = self._status.Eval(context)
        desired = self._desired.Eval(context)
        if status[0] == _RUNNING and not self._blocked(status, desired):
            output.SetFromVector(desired)
            return
        state = context.get_discrete_state(self._state).get_value()
        X, V = self._reference(context, state, status, context.get_time())[:2]
        output.SetFromVector(np.concatenate([X, V]))

    # -- the update -------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        t = context.get_time()
        # ``discrete_state`` comes in holding the current state: written in place
        x = discrete_state.get_mutable_vector(self._state).get_mutable_value()
        status = self._status.Eval(context)
        mode = float(status[0])
        f = self._sensed.Eval(context).tolist()
        f0, f1 = f
        finite = math.isfinite(f0) and math.isfinite(f1)
        if finite and self._good(f):
            x[_GOOD], x[_GOOD + 1] = f0, f1
        # the peak the supervisor reads at its checks (it has just read this sample at one)
        if int(round(t / self._h)) % self._check_every == 0:
            x[_PEAK] = x[_BAD] = 0.0
        elif not finite:
            x[_BAD] = 1.0
        else:
            x[_PEAK] = max(x[_PEAK], math.hypot(f0, f1))
        if mode == _RUNNING:
            d = self._desired.Eval(context).tolist()
            if not self._blocked(status, d):  # the stop's origin: this sample's reference
                a0, a1 = self._accel.Eval(context).tolist()
                x[_ORIGIN : _ORIGIN + 11] = (t, *d, a0, a1, 0.0, math.nan, x[_GOOD], x[_GOOD + 1])
        elif mode == _RESUMING:
            X, V, A, alpha, w, fade = self._resume_reference(
                context, x[_ORIGIN : _ORIGIN + 11].copy(), status, t
            )
            fo = self._force(context, fade)
            x[_NEXT : _NEXT + 11] = (t, X[0], X[1], V[0], V[1], A[0], A[1], alpha, w, fo[0], fo[1])
        elif mode == _STOPPED and x[_MODE] == _RESUMING:
            x[_ORIGIN : _ORIGIN + 11] = x[_NEXT : _NEXT + 11].copy()
        x[_MODE] = mode
