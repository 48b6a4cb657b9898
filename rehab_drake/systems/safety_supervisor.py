"""A protective-stop supervisor in the spirit of IEC 80601-2-78 (issue 12): the limb's
interaction force against a body-region limit of ISO/TS 15066, the command against the
workspace and its rate, and the force sensor's freshness; a latched stop with a reason code,
holding the pose or coming softly to rest, and a reset."""

import dataclasses as dc
import enum
import math
import typing

import numpy as np
from pydrake.systems.framework import LeafSystem

from rehab_drake.common.validation import (
    check_choice,
    check_in_range,
    check_int,
    check_positive,
    check_time_step,
    check_vector,
)

__all__ = [
    "BODY_REGION_LIMITS",
    "AddSafetyButtons",
    "AddSafetyStatusDisplay",
    "AddWrenchSupervisor",
    "SafetyStatusDisplay",
    "SafetySupervisor",
    "SafetySupervisorParams",
    "StopReason",
]

#: Quasi-static contact force limits of ISO/TS 15066 (Table A.2), N, by body region.
BODY_REGION_LIMITS = {
    "lower_leg": 130.0,
    "thigh_knee": 220.0,
    "hand": 140.0,
    "forearm_wrist": 160.0,
    "upper_arm": 150.0,
}


class StopReason(enum.IntEnum):
    """The supervisor's reason codes (the ``reason`` output; 0 while no stop is latched).
    The checks run in this order each step; the first that fails is latched."""

    NONE = 0
    EMERGENCY_BUTTON = 1  #: the ``button`` input pressed (>= 0.5) or not finite
    SENSOR_NON_FINITE = 2  #: the sensor's sample (or the force) holds NaN or infinity
    SENSOR_SATURATED = 3  #: a sample entry at or beyond ``sensor_range``
    SENSOR_STALE = 4  #: the sample unchanged for longer than ``stale_time`` (stuck, dropout)
    FORCE_LIMIT = 5  #: the force above ``stop_fraction`` of the region's limit
    COMMAND_NON_FINITE = 6  #: the command (or its velocity) holds NaN or infinity
    WORKSPACE = 7  #: the command outside [lower, upper]
    COMMAND_RATE = 8  #: the command moved faster than ``rate_limit``

    @property
    def label(self) -> str:
        """The lowercase name (``force_limit``), as the fault matrix reports it."""
        return self.name.lower()


#: Modes (``status[0]``).
_RUNNING, _STOPPED, _RESUMING = 0.0, 1.0, 2.0
#: Layout of the ``status`` output (and state group).
_STATUS_FIELDS = (
    "mode",
    "reason",
    "event_time",
    "force",
    "stops",
    "blocked",
    "resets",
    "changed_at",
    "reset_in",
    "clock",
)


@dc.dataclass(frozen=True)
class SafetySupervisorParams:
    """Parameters of SafetySupervisor (and, with ``enabled``, of a scenario's ``safety``).

    Attributes:
        enabled: whether a builder puts the supervisor in its diagram (the system itself
            ignores it); off for a paper's bare reproduction.
        region: the body region the force acts on, a key of BODY_REGION_LIMITS
            (ISO/TS 15066 quasi-static limits: lower_leg 130 N, thigh_knee 220 N, hand
            140 N, forearm_wrist 160 N, upper_arm 150 N).
        force_limit: the limit in N (> 0), or None for the region's.
        stop_fraction: the stop triggers above this fraction of the limit, in (0, 1]. 0.8:
            the force still rises while the robot comes to a hold (one control step and the
            drives' lag), and the margin keeps it under the limit itself.
        rate_limit: the largest |change| of any command entry per second (command units/s,
            > 0), or None for no rate check.
        stale_time: s (> 0) a sample may stay exactly unchanged (every entry) before the
            sensor counts as stale (stuck, or its samples stopped), or None for no check; use
            it for a sensor whose reading always varies (a real one's noise).
        sensor_range: |entry| at or beyond which a sample counts as saturated (sensor
            units, > 0), or None for no check.
        rest_time: s (> 0) of the quintic ramp to the rest command (when one is given) and
            of the blend back to the live command after a reset.
        time_step: the supervisor's period, s, in (0, 0.1]: the controller's.
    """

    enabled: bool = True
    region: str = "thigh_knee"
    force_limit: typing.Optional[float] = None
    stop_fraction: float = 0.8
    rate_limit: typing.Optional[float] = None
    stale_time: typing.Optional[float] = 0.1
    sensor_range: typing.Optional[float] = None
    rest_time: float = 2.0
    time_step: float = 0.01

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise ValueError(f"enabled must be true or false, got {self.enabled!r}")
        check_choice("region", self.region, tuple(BODY_REGION_LIMITS))
        if self.force_limit is not None:
            check_positive("force_limit", self.force_limit, "N")
        check_in_range("stop_fraction", self.stop_fraction, 0.0, 1.0, lo_open=True)
        if self.rate_limit is not None:
            check_positive("rate_limit", self.rate_limit, "per s")
        check_time_step("time_step", self.time_step)
        if self.stale_time is not None:
            check_in_range("stale_time", self.stale_time, self.time_step, 3600.0, "s")
        if self.sensor_range is not None:
            check_positive("sensor_range", self.sensor_range)
        check_positive("rest_time", self.rest_time, "s")

    @property
    def limit(self) -> float:
        """The force limit in N: ``force_limit`` or the region's ISO/TS 15066 value."""
        return BODY_REGION_LIMITS[self.region] if self.force_limit is None else float(self.force_limit)

    @property
    def stop_force(self) -> float:
        """The force above which the stop triggers, N."""
        return self.stop_fraction * self.limit


def _smoothstep(s: float):
    """Quintic 0 -> 1 on [0, 1] (zero first and second derivatives at both ends) and its
    derivative."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s), 30.0 * s * s * (1.0 - s) ** 2


class SafetySupervisor(LeafSystem):
    """A latched protective stop between a controller's command and the robot.

    .. pydrake_system::

        name: SafetySupervisor
        input_ports:
        - force
        - command
        - command_velocity (with_velocity)
        - sample
        - button
        - reset
        output_ports:
        - safe_command
        - stopped
        - reason
        - status

    Inputs: ``force``, the limb's interaction force (any vector: its Euclidean norm over
    ``force_indices``, all entries by default, is compared, so one index compares one
    component's magnitude); ``command``, the controller's command (n: joint or task
    coordinates) and, ``with_velocity``, its rate ``command_velocity`` (n); ``sample``, the
    force sensor's raw sample (m) whose freshness is watched; ``button``, an emergency
    button (>= 0.5 pressed); ``reset`` (a rising edge through 0.5 clears a stop).

    ``safe_command`` (n, or 2n [position; velocity] ``with_velocity``) is the command itself,
    the same numbers, while no stop is latched and the command lies in the step's window:
    finite (its velocity too), in [lower, upper], and (with ``rate_limit``) within
    h rate_limit of the command sent over the previous step. A command outside the window
    is never sent: the previous one is held (velocity 0) for that step, and the next update
    latches the stop. So the output is direct feedthrough (no delay added to the loop)
    and no non-finite or out-of-range command reaches the plant.

    Every ``time_step`` h the update reads the inputs (the values of the step just ended)
    and, running, checks in StopReason's order: the button, the sample's finiteness (and the
    force's), its range (``sensor_range``), its freshness (unchanged for longer than
    ``stale_time``), the force against ``stop_fraction`` times the region's limit, then the
    command the step sent against the window. The first failure latches the stop with its
    reason (``reason``, StopReason's integer codes; ``stopped`` = 1). Stopped, the output
    holds the last command sent (velocity 0): the pose is kept, no step in the position;
    with a ``rest`` command it moves from there to ``rest`` along a quintic over
    ``rest_time`` (zero velocity and acceleration at both ends), e.g. the rest pose of paper
    001's soft stop. A rising ``reset`` (an edge after the stop; it is read only while
    stopped) clears the latch and blends from where the output stands to the live command
    over ``rest_time`` (the same quintic), without a step;
    if a check still fails, the stop latches again at the next update. The checks run in
    every mode except the command's while stopped.

    ``status`` (state, for logging) is [mode (0 running, 1 stopped, 2 resuming), reason,
    time of the last stop or reset (s), force seen (N), stops, blocked commands, resets,
    time the sample last changed (s), last reset input, the ramps' clock (the next update's
    time, s)] (``STATUS_FIELDS``), then the supervisor's memory: the window [lower (n),
    upper (n)] of the next command, the last command sent (n or 2n) and the last sample
    (m); ``status_size`` entries in all (one state group: one read and one write a step).
    ``stopped`` (1 while a stop is latched) and ``reason`` are computed from it.

    Choices: holding rather than decelerating (a deceleration continues toward the force or
    the limit that tripped the stop); a stale sample is one whose every entry is exactly
    unchanged (a working sensor's noise always changes some), which catches a stuck sensor
    and a dropout alike. Float only (logic).

    Args:
        params: see SafetySupervisorParams.
        lower, upper: (n,) command limits (the workspace or joint limits), lower < upper;
            -inf/inf allowed.
        force_size: length of ``force``; force_indices: the entries whose norm is compared
            (empty: all).
        sample_size: length of ``sample``.
        with_velocity: take and output the command's velocity too.
        rest: (n,) the rest command to come to on a stop (within the limits), or None to
            hold.
        initial_command: (n,) what the output holds before the first update should the
            first command fail; None: the middle of the finite limits (0 where unbounded).
    """

    def __init__(
        self,
        params: SafetySupervisorParams,
        lower,
        upper,
        force_size: int,
        sample_size: int,
        force_indices=(),
        with_velocity: bool = False,
        rest=None,
        initial_command=None,
    ):
        super().__init__()
        if not isinstance(params, SafetySupervisorParams):
            raise ValueError(f"params must be a SafetySupervisorParams, got {type(params)}")
        self._params = params
        lower = np.asarray(lower, float).ravel()
        upper = np.asarray(upper, float).ravel()
        n = lower.size
        if n < 1 or upper.shape != lower.shape:
            raise ValueError(
                f"lower and upper must have the same length >= 1, got {lower.size} and {upper.size}"
            )
        if np.any(np.isnan(lower)) or np.any(np.isnan(upper)) or not np.all(lower < upper):
            raise ValueError(f"lower must be below upper entry by entry, got lower {lower}, upper {upper}")
        force_size = check_int("force_size", force_size, 1)
        sample_size = check_int("sample_size", sample_size, 1)
        force_indices = tuple(
            check_int(f"force_indices[{i}]", k, 0, force_size - 1) for i, k in enumerate(force_indices)
        )
        self._force_indices = force_indices or tuple(range(force_size))
        if rest is not None:
            rest = np.asarray(check_vector("rest", rest, n), float)
            if np.any(rest < lower) or np.any(rest > upper):
                raise ValueError(f"rest must lie in [lower, upper], got {rest}")
        self._rest = rest
        if initial_command is None:
            initial_command = np.where(np.isfinite(lower) & np.isfinite(upper), 0.5 * (lower + upper), 0.0)
            initial_command = np.clip(initial_command, lower, upper)
        else:
            initial_command = np.asarray(check_vector("initial_command", initial_command, n), float)
        self._n = n
        self._with_velocity = bool(with_velocity)
        self._lower, self._upper = lower, upper
        self._lower_l, self._upper_l = lower.tolist(), upper.tolist()
        self._h = params.time_step
        self._step = math.inf if params.rate_limit is None else params.time_step * params.rate_limit
        self._stop_force = params.stop_force
        self._stale = math.inf if params.stale_time is None else params.stale_time
        self._range = math.inf if params.sensor_range is None else params.sensor_range
        self._rest_time = params.rest_time
        n_out = 2 * n if with_velocity else n
        self._zeros = [0.0] * (n_out - n)

        self._force = self.DeclareVectorInputPort("force", force_size)
        self._command = self.DeclareVectorInputPort("command", n)
        self._velocity = self.DeclareVectorInputPort("command_velocity", n) if with_velocity else None
        self._sample = self.DeclareVectorInputPort("sample", sample_size)
        self._button = self.DeclareVectorInputPort("button", 1)
        self._reset = self.DeclareVectorInputPort("reset", 1)
        # one state group (one read and one write per step): the status fields, then the
        # window [lower (n), upper (n)] the next command must lie in, the anchor (n_out:
        # the last command sent, and the ramps' start) and the last sample (m)
        k = len(_STATUS_FIELDS)
        self._w0, self._a0, self._s0 = k, k + 2 * n, k + 2 * n + n_out
        self._end = self._s0 + sample_size
        initial = np.zeros(self._end)
        initial[self._w0 : self._a0] = np.concatenate([lower, upper])
        initial[self._a0 : self._a0 + n] = initial_command
        self._limits_l = np.concatenate([lower, upper]).tolist()
        status_index = self.DeclareDiscreteState(initial)
        self._status = int(status_index)
        self._out = self.DeclareVectorOutputPort(
            "safe_command",
            n_out,
            self._calc_command,
            prerequisites_of_calc={
                self.input_port_ticket(self._command.get_index()),
                *(() if self._velocity is None else (self.input_port_ticket(self._velocity.get_index()),)),
                self.xd_ticket(),
            },
        )
        self.DeclareVectorOutputPort(
            "stopped", 1, lambda c, o: o.SetAtIndex(0, float(self.IsStopped(c))), {self.xd_ticket()}
        )
        self.DeclareVectorOutputPort(
            "reason", 1, lambda c, o: o.SetAtIndex(0, float(self._status_of(c)[1])), {self.xd_ticket()}
        )
        self.DeclareStateOutputPort("status", status_index)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._h, offset_sec=0.0, update=self._update)

    @property
    def params(self) -> SafetySupervisorParams:
        return self._params

    @property
    def rest(self):
        return None if self._rest is None else self._rest.copy()

    @property
    def status_size(self) -> int:
        """Length of the ``status`` output."""
        return self._end

    # -- the command -----------------------------------------------------------------------
    def _in_window(self, state, q) -> bool:
        """``q`` (a list) inside the window of ``state`` (the group as a list)."""
        w0 = self._w0
        return self._in_window_of(state[w0 : w0 + 2 * self._n], q)

    def _in_window_of(self, window, q) -> bool:
        """``q`` (a list) inside ``window`` ([lower (n), upper (n)], a list)."""
        n = self._n
        for v, lo, hi in zip(q, window[:n], window[n:], strict=True):
            if not lo <= v <= hi:  # NaN fails too
                return False
        return True

    def _calc_command(self, context, output):
        state = context.get_discrete_state(self._status).get_value()
        q = self._command.Eval(context)
        mode = state[0]
        if mode == _RUNNING:
            # (lists and Python's sum on these few entries: a numpy reduction or concatenate
            # costs a microsecond each, at every control step)
            w0, n = self._w0, self._n
            if self._in_window_of(state[w0 : w0 + 2 * n].tolist(), q.tolist()):
                if self._velocity is None:
                    output.SetFromVector(q)
                    return
                v = self._velocity.Eval(context)
                if math.isfinite(sum(v.tolist())):
                    out = output.get_mutable_value()
                    out[:n] = q
                    out[n:] = v
                    return
            output.SetFromVector(self._held(state))
            return
        output.SetFromVector(self._ramp(context, state, mode, q))

    def _held(self, state):
        a0 = self._a0
        held = np.array(state[a0 : self._s0], dtype=float)
        held[self._n :] = 0.0  # the last command sent, at rest
        return held

    def _ramp(self, context, state, mode, q):
        n, a0 = self._n, self._a0
        anchor = np.asarray(state[a0 : a0 + n], dtype=float)
        s, ds = _smoothstep((state[9] - state[2]) / self._rest_time)
        ds /= self._rest_time
        out = np.zeros(2 * n if self._with_velocity else n)
        if mode == _STOPPED:
            if self._rest is None:
                out[:n] = anchor
            else:
                out[:n] = anchor + s * (self._rest - anchor)
                if self._with_velocity:
                    out[n:] = ds * (self._rest - anchor)
            return out
        # resuming: blend to the live command, unless it is outside the limits (held then)
        if not (np.all(q >= self._lower) and np.all(q <= self._upper)):
            out[:n] = anchor
            return out
        out[:n] = anchor + s * (q - anchor)
        if self._with_velocity:
            v = self._velocity.Eval(context)
            out[n:] = ds * (q - anchor) + (s * v if math.isfinite(v.sum()) else 0.0)
        return out

    # -- the update ------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        t = context.get_time()
        state = context.get_discrete_state(self._status).get_value().tolist()
        mode = state[0]
        n, w0, a0, s0 = self._n, self._w0, self._a0, self._s0
        sample = self._sample.Eval(context).tolist()
        # freshness bookkeeping, every mode
        if sample != state[s0:]:
            state[7] = t
            state[s0:] = sample
        reason = 0
        button = self._button.Eval(context)[0]
        force_values = self._force.Eval(context).tolist()
        force = math.sqrt(sum(force_values[i] * force_values[i] for i in self._force_indices))
        state[3] = force
        if not button < 0.5:  # pressed, or NaN
            reason = StopReason.EMERGENCY_BUTTON
        elif not (math.isfinite(sum(sample)) and math.isfinite(force)):
            reason = StopReason.SENSOR_NON_FINITE
        elif self._range != math.inf and max(abs(v) for v in sample) >= self._range:
            reason = StopReason.SENSOR_SATURATED
        elif t - state[7] > self._stale + 1e-9:
            reason = StopReason.SENSOR_STALE
        elif force > self._stop_force:
            reason = StopReason.FORCE_LIMIT
        rising = False
        if mode == _STOPPED:  # the reset is read only while stopped (its edge after the stop)
            reset = self._reset.Eval(context)[0]
            rising = reset >= 0.5 and not state[8] >= 0.5
            state[8] = reset
        if mode == _RUNNING:
            q = self._command.Eval(context).tolist()
            finite_rate = self._velocity is None or math.isfinite(sum(self._velocity.Eval(context).tolist()))
            if finite_rate and self._in_window(state, q):  # sent as it was: the usual path
                sent = q + self._zeros  # (the ramps start from the position; held at rest)
            else:
                sent = self._held(state).tolist()
                if not reason:
                    reason = self._command_reason(q) if finite_rate else StopReason.COMMAND_NON_FINITE
                state[5] += 1
        elif mode == _RESUMING:
            q = self._command.Eval(context).tolist()
            sent = self._out.Eval(context).tolist()
            if not reason and not self._in_limits(q):
                reason = self._command_reason(q)
                state[5] += 1
            elif (
                not reason
                and self._velocity is not None
                and not math.isfinite(self._velocity.Eval(context).sum())
            ):
                reason = StopReason.COMMAND_NON_FINITE
                state[5] += 1
        else:
            sent = None
        if mode != _STOPPED:
            if reason:
                state[0], state[1], state[2], state[4] = _STOPPED, float(reason), t, state[4] + 1
                state[a0:s0] = sent
                state[8] = self._reset.Eval(context)[0]  # a reset needs an edge after this
            elif mode == _RESUMING and t - state[2] >= self._rest_time - 1e-9:
                state[0] = _RUNNING
            if state[0] == _RUNNING:
                state[a0:s0] = sent
                if self._step != math.inf:
                    step, lim = self._step, self._limits_l
                    state[w0 : w0 + n] = [max(lo, v - step) for v, lo in zip(sent[:n], lim[:n], strict=True)]
                    state[w0 + n : a0] = [min(hi, v + step) for v, hi in zip(sent[:n], lim[n:], strict=True)]
        elif rising:
            state[0], state[1], state[2], state[6] = _RESUMING, 0.0, t, state[6] + 1
            state[a0:s0] = self._out.Eval(context).tolist()
            # the window's rate part restarts from the resumed output
            state[w0:a0] = self._limits_l
        # the ramps' clock: when the plant reads the output this update sets (the next
        # sample), so the output needs no time dependence (cheaper caching downstream)
        state[9] = t + self._h
        discrete_state.set_value(self._status, np.array(state))  # (an array converts faster)

    def _in_limits(self, q) -> bool:
        return all(lo <= v <= hi for v, lo, hi in zip(q, self._lower_l, self._upper_l, strict=True))

    def _command_reason(self, q) -> StopReason:
        """Why the command ``q`` (outside the window) was not sent."""
        if not math.isfinite(sum(q)):
            return StopReason.COMMAND_NON_FINITE
        if not self._in_limits(q):
            return StopReason.WORKSPACE
        return StopReason.COMMAND_RATE

    # -- context access --------------------------------------------------------------------
    def _status_of(self, context):
        return context.get_discrete_state(self._status).get_value()

    def IsStopped(self, context) -> bool:
        """True while a protective stop is latched."""
        return bool(self._status_of(context)[0] == _STOPPED)

    def GetReason(self, context) -> StopReason:
        """The latched reason (StopReason.NONE when running)."""
        return StopReason(int(self._status_of(context)[1]))

    def GetStopTime(self, context) -> float:
        """When the last stop (or reset) happened, s."""
        return float(self._status_of(context)[2])

    def GetStopCount(self, context) -> int:
        """Protective stops latched so far."""
        return int(self._status_of(context)[4])

    def GetBlockedCount(self, context) -> int:
        """Commands held back because they lay outside the step's window."""
        return int(self._status_of(context)[5])

    def GetResetCount(self, context) -> int:
        """Resets that cleared a stop."""
        return int(self._status_of(context)[6])


#: ``status`` field names, in order (for logs).
SafetySupervisor.STATUS_FIELDS = _STATUS_FIELDS


class SafetyStatusDisplay(LeafSystem):
    """Shows a SafetySupervisor's state in Meshcat (live and in a recording).

    .. pydrake_system::

        name: SafetyStatusDisplay
        input_ports:
        - status
        output_ports: []

    A sphere at ``p_W``: green while running, amber while resuming after a reset, and red
    on a protective stop, the red one at ``/safety/protective stop: <reason>`` so the
    meshcat controls name the reason. It draws only when the state changes (and at
    initialization), at the recording's time, every ``publish_period``.

    Args:
        meshcat: where to draw.
        status_size: the supervisor's ``status_size``.
        p_W: the light's position, world frame, m.
        publish_period: s between checks.
        radius: the sphere's radius, m.
    """

    def __init__(
        self,
        meshcat,
        status_size: int,
        p_W=(0.0, 0.0, 1.5),
        publish_period: float = 1 / 30,
        radius: float = 0.03,
    ):
        super().__init__()
        from pydrake.geometry import Rgba, Sphere
        from pydrake.math import RigidTransform

        check_positive("publish_period", publish_period, "s")
        check_positive("radius", radius, "m")
        p_W = check_vector("p_W", p_W, 3, unit="m")
        self._meshcat = meshcat
        self._status = self.DeclareVectorInputPort("status", check_int("status_size", status_size, 10))
        self._paths = {"running": "/safety/running", "resuming": "/safety/resuming after reset"}
        for reason in StopReason:
            if reason:
                self._paths[reason.label] = f"/safety/protective stop: {reason.label}"
        colours = {"running": Rgba(0.1, 0.75, 0.2, 1.0), "resuming": Rgba(0.95, 0.65, 0.1, 1.0)}
        for key, path in self._paths.items():
            meshcat.SetObject(path, Sphere(radius), colours.get(key, Rgba(0.9, 0.1, 0.1, 1.0)))
            meshcat.SetTransform(path, RigidTransform(p_W))
            meshcat.SetProperty(path, "visible", key == "running")
        self._shown = "running"
        self.DeclareInitializationPublishEvent(self._draw)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._draw)

    def _key(self, status) -> str:
        mode = status[0]
        if mode == _STOPPED:
            return StopReason(int(status[1])).label
        return "resuming" if mode == _RESUMING else "running"

    def _draw(self, context):
        key = self._key(self._status.Eval(context))
        if key == self._shown:
            return
        t = context.get_time()
        self._meshcat.SetProperty(self._paths[self._shown], "visible", False, t)
        self._meshcat.SetProperty(self._paths[key], "visible", True, t)
        self._shown = key


def AddSafetyStatusDisplay(
    builder, meshcat, supervisor: SafetySupervisor, p_W, publish_period: float, radius: float
) -> "SafetyStatusDisplay":
    """Shows ``supervisor``'s state in ``meshcat`` as a SafetyStatusDisplay light at ``p_W``
    (world, m; ``radius`` m), updated every ``publish_period`` s: the system, named
    "safety_display", fed by the supervisor's ``status``."""
    display = builder.AddNamedSystem(
        "safety_display",
        SafetyStatusDisplay(meshcat, supervisor.status_size, p_W, publish_period, radius=radius),
    )
    builder.Connect(supervisor.GetOutputPort("status"), display.get_input_port())
    return display


def AddSafetyButtons(
    builder,
    supervisor: SafetySupervisor,
    press_time: typing.Optional[float] = None,
    reset_time: typing.Optional[float] = None,
    button_name: str = "emergency_button",
):
    """Drives ``supervisor``'s ``button`` and ``reset`` inputs from C++ sources (a test's or
    a fault matrix's scripted operator): the button (named ``button_name``) pressed from
    ``press_time`` s on (<= 0: from the start; None: never) and held, or, with a
    ``reset_time``, released 0.05 s before it (a reset is read only on its rising edge once
    the button is up); the reset ("safety_reset") pressed at ``reset_time`` (None: never).
    Returns (button, reset), the two source systems."""
    from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    def Steps(name, times, values):
        if times is None:
            return builder.AddNamedSystem(name, ConstantVectorSource(values))
        return builder.AddNamedSystem(
            name, TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, [values]))
        )

    if press_time is not None and reset_time is not None and not reset_time > press_time + 0.05:
        raise ValueError(
            f"reset_time must come more than 0.05 s after press_time, got {reset_time} and {press_time}"
        )
    if press_time is None:
        times, values = None, [0.0]
    elif reset_time is None:
        t = float(press_time)
        times, values = (None, [1.0]) if t <= 0.0 else ([0.0, t, t + 1.0], [0.0, 1.0, 1.0])
    else:
        t, release = float(press_time), float(reset_time) - 0.05
        if t <= 0.0:
            times, values = [0.0, release, release + 1.0], [1.0, 0.0, 0.0]
        else:
            times, values = [0.0, t, release, release + 1.0], [0.0, 1.0, 0.0, 0.0]
    button = Steps(button_name, times, values)
    if reset_time is None:
        reset = Steps("safety_reset", None, [0.0])
    else:
        reset = Steps("safety_reset", [0.0, float(reset_time), float(reset_time) + 1.0], [0.0, 1.0, 1.0])
    builder.Connect(button.get_output_port(), supervisor.GetInputPort("button"))
    builder.Connect(reset.get_output_port(), supervisor.GetInputPort("reset"))
    return button, reset


def AddWrenchSupervisor(
    builder,
    params: SafetySupervisorParams,
    lower,
    upper,
    wrench,
    position,
    velocity,
    emergency_button_time: typing.Optional[float] = None,
    rest=None,
    button_name: str = "emergency_button",
) -> SafetySupervisor:
    """A SafetySupervisor (``safety_supervisor``) on a joint command (the ``position`` and
    ``velocity`` output ports), kept within [``lower``, ``upper``], watching a force/torque
    sensor's ``wrench`` (SpatialForce order: its force part's norm against the region's
    limit, the whole sample's finiteness, range and freshness), with the scripted buttons
    (``AddSafetyButtons``: pressed at ``emergency_button_time`` s, named ``button_name``).
    With ``rest`` (joint space) a stop brings the command there, and the supervisor holds
    it before its first update; without, a stop holds the command where it was. Returns
    the supervisor, whose ``safe_command`` is [q; q_dot]."""
    kwargs = {} if rest is None else dict(rest=rest, initial_command=rest)
    supervisor = builder.AddNamedSystem(
        "safety_supervisor",
        SafetySupervisor(
            params,
            lower,
            upper,
            force_size=6,
            sample_size=6,
            force_indices=(3, 4, 5),
            with_velocity=True,
            **kwargs,
        ),
    )
    builder.Connect(wrench, supervisor.GetInputPort("force"))
    builder.Connect(wrench, supervisor.GetInputPort("sample"))
    builder.Connect(position, supervisor.GetInputPort("command"))
    builder.Connect(velocity, supervisor.GetInputPort("command_velocity"))
    AddSafetyButtons(builder, supervisor, emergency_button_time, button_name=button_name)
    return supervisor
