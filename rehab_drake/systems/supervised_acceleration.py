"""A feedforward acceleration as a SafetySupervisor's supervised command's: passed through
while it runs, zero while it holds a stop, blended back in after a reset."""

import numpy as np
from pydrake.systems.framework import LeafSystem

from rehab_drake.systems.safety_supervisor import SafetySupervisor

__all__ = ["SupervisedAcceleration"]


def _Quintic(s: float) -> float:
    """10 s^3 - 15 s^4 + 6 s^5 on [0, 1] (clipped): the supervisor's ramp shape."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


class SupervisedAcceleration(LeafSystem):
    """A planner's joint acceleration as the supervised command's: passed through while the
    SafetySupervisor runs, zero while it holds a stop.

    .. pydrake_system::

        name: SupervisedAcceleration
        input_ports:
        - acceleration
        - safety_status
        output_ports:
        - acceleration

    ``safety_status`` is the supervisor's ``status`` (SafetySupervisor.STATUS_FIELDS first:
    mode, reason, event time, ..., the ramps' clock). Running (mode 0), ``acceleration`` is
    the input itself, the same numbers, so the supervisor costs the inner loop nothing; stopped
    (mode 1) it is zero, the acceleration of the held pose (the supervisor holds the position
    with zero velocity: feeding the planned acceleration forward would push the robot off the
    hold); resuming after a reset (mode 2) it is w(t) times the input, w the supervisor's
    quintic blend weight from the hold to the live command over ``rest_time`` (the blend's own
    terms, of order |command - hold| / rest_time^2, are left out: they vanish at both ends).
    Direct feedthrough of both inputs (the status is state), no state of its own.

    Any experiment whose inner loop takes a feedforward acceleration beside a supervised
    joint command (paper 002's VDC and computed torque on the ETS-MARSE) puts it beside the
    supervisor.

    Args:
        size: the number of joints.
        status_size: the supervisor's ``status_size``.
        rest_time: the supervisor's ``params.rest_time``, s.
    """

    def __init__(self, size: int, status_size: int, rest_time: float):
        super().__init__()
        self._n = int(size)
        self._rest_time = float(rest_time)
        fields = SafetySupervisor.STATUS_FIELDS
        self._mode, self._event, self._clock = (fields.index(k) for k in ("mode", "event_time", "clock"))
        self._acceleration = self.DeclareVectorInputPort("acceleration", self._n)
        self._status = self.DeclareVectorInputPort("safety_status", int(status_size))
        self._zeros = np.zeros(self._n)
        self.DeclareVectorOutputPort("acceleration", self._n, self._calc)

    def _calc(self, context, output):
        status = self._status.Eval(context)
        mode = status[self._mode]
        if mode == 0.0:
            output.SetFromVector(self._acceleration.Eval(context))
        elif mode == 1.0:
            output.SetFromVector(self._zeros)
        else:
            w = _Quintic((status[self._clock] - status[self._event]) / self._rest_time)
            output.SetFromVector(w * self._acceleration.Eval(context))
