"""Sensor faults injected between a sensor and its consumers (issue 12): NaN, dropout, stuck
value, spike, saturation at the sensor's range, bias drift and noise burst, each with an
onset, a duration and a magnitude from the scenario. Off by default and free when off:
``AddSensorFaults`` with no faults adds nothing and returns the sensor's port."""

import dataclasses as dc
import math
import typing

import numpy as np
from pydrake.systems.framework import LeafSystem

from rehab_drake.common.validation import (
    check_choice,
    check_finite,
    check_int,
    check_non_negative,
    check_positive,
    check_time_step,
)

__all__ = ["FAULT_TYPES", "AddSensorFaults", "FaultRow", "SensorFault", "SensorFaultInjector"]

#: The fault types and what ``magnitude`` means for each (in the signal's units).
FAULT_TYPES = {
    "nan": "the sample reads NaN (magnitude unused)",
    "dropout": "the sample stops updating: it holds the last value before the onset (magnitude unused)",
    "stuck": "the sample is stuck at the value magnitude",
    "spike": "magnitude is added to the sample",
    "saturation": "the sample is clipped to [-magnitude, magnitude], the sensor's range (> 0)",
    "bias_drift": "a bias growing at magnitude per second from the onset is added",
    "noise_burst": "white Gaussian noise of standard deviation magnitude (>= 0) is added",
}

#: Onsets and window ends within this of a sample time count as on it (Drake's periodic
#: event times are k * period up to rounding).
_TIME_TOLERANCE = 1e-9


@dc.dataclass(frozen=True)
class SensorFault:
    """One injected fault.

    Attributes:
        type: one of FAULT_TYPES ("nan", "dropout", "stuck", "spike", "saturation",
            "bias_drift", "noise_burst").
        onset: when the fault begins, s (>= 0).
        duration: how long it lasts, s (> 0; ``.inf`` in YAML, the default: to the end).
        magnitude: the fault's size in the signal's units (see FAULT_TYPES): the stuck
            value, the spike, the range (> 0 for "saturation"), the drift rate (units/s) or
            the noise's standard deviation (>= 0).
        channels: the entries of the signal it acts on (indices >= 0); empty: all of them.
    """

    type: str = "nan"
    onset: float = 0.0
    duration: float = math.inf
    magnitude: float = 0.0
    channels: typing.Tuple[int, ...] = ()

    def __post_init__(self):
        check_choice("type", self.type, tuple(FAULT_TYPES))
        check_non_negative("onset", self.onset, "s")
        if not (
            isinstance(self.duration, (int, float)) and self.duration > 0 and not math.isnan(self.duration)
        ):
            raise ValueError(f"duration must be > 0 s (.inf: to the end), got {self.duration!r}")
        check_finite("magnitude", self.magnitude)
        if self.type == "saturation":
            check_positive("magnitude", self.magnitude)
        if self.type == "noise_burst":
            check_non_negative("magnitude", self.magnitude)
        channels = tuple(check_int(f"channels[{i}]", c, 0) for i, c in enumerate(self.channels))
        object.__setattr__(self, "channels", channels)

    @property
    def end(self) -> float:
        """onset + duration, s (inf for a fault that lasts to the end)."""
        return self.onset + self.duration

    def active(self, t: float) -> bool:
        """True at time ``t`` inside [onset, onset + duration)."""
        return self.onset - _TIME_TOLERANCE <= t < self.end - _TIME_TOLERANCE


class SensorFaultInjector(LeafSystem):
    """Passes a sampled signal through, with the faults of a list applied in their windows.

    .. pydrake_system::

        name: SensorFaultInjector
        input_ports:
        - clean
        output_ports:
        - faulty

    ``faulty`` is ``clean`` (the same numbers) outside every fault's window [onset, onset +
    duration); inside, on the fault's channels (all when it names none):

    - "nan": NaN;
    - "dropout": the last value before the onset, held (the sample stops updating);
    - "stuck": the constant ``magnitude``;
    - "spike": ``clean + magnitude``;
    - "saturation": ``clean`` clipped to [-magnitude, magnitude];
    - "bias_drift": ``clean + magnitude (t - onset)``;
    - "noise_burst": ``clean + magnitude n``, n unit Gaussian, drawn from (``seed``, the
      fault's index, the sample index round(t / time_step)): the same sequence on every run
      and however often the output is evaluated.

    Faults apply in list order, so a later one acts on an earlier one's output. The output
    is direct feedthrough (it adds no delay to the sensor). Every ``time_step`` a discrete
    update records the sample's time t_k (the windows are tested at it, so the output has
    no time dependence of its own and a fault acts on whole samples) and keeps the input of
    the step just ended unless that step lay in a dropout window, so a dropout holds the
    last sample delivered before the onset; put the injector's ``time_step`` equal to the
    sensor's, offset 0.

    Args:
        size: the signal's length (>= 1).
        faults: a sequence of SensorFault; channels must be < size.
        time_step: the sensor's sampling period, s, in (0, 0.1].
        seed: the noise bursts' seed (>= 0).
    """

    def __init__(self, size: int, faults, time_step: float = 0.01, seed: int = 0):
        super().__init__()
        size = check_int("size", size, 1)
        check_time_step("time_step", time_step)
        self._seed = check_int("seed", seed, 0)
        self._h = float(time_step)
        faults = tuple(faults)
        for k, f in enumerate(faults):
            if not isinstance(f, SensorFault):
                raise ValueError(f"faults[{k}] must be a SensorFault, got {f!r}")
            bad = [c for c in f.channels if c >= size]
            if bad:
                raise ValueError(f"faults[{k}].channels must be in [0, {size - 1}], got {list(f.channels)}")
        self._faults = faults
        self._channels = [np.array(f.channels or range(size), dtype=int) for f in faults]
        self._clean = self.DeclareVectorInputPort("clean", size)
        self._held = int(self.DeclareDiscreteState(size))
        # [t_k of the sample being passed, any fault active at t_k]
        self._clock = int(self.DeclareDiscreteState(2))
        self.DeclareVectorOutputPort(
            "faulty",
            size,
            self._calc,
            prerequisites_of_calc={self.input_port_ticket(self._clean.get_index()), self.xd_ticket()},
        )
        self._has_dropout = any(f.type == "dropout" for f in faults)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._h, offset_sec=0.0, update=self._update)

    @property
    def faults(self) -> tuple:
        return self._faults

    def _update(self, context, discrete_state):
        t = context.get_time()
        active = any(f.active(t) for f in self._faults)
        discrete_state.set_value(self._clock, [t, 1.0 if active else 0.0])
        if not self._has_dropout:
            return
        before = context.get_discrete_state(self._clock).GetAtIndex(0)  # the input's sample time
        held = discrete_state.get_mutable_vector(self._held).get_mutable_value()
        clean = self._clean.Eval(context)
        frozen = np.zeros(len(clean), bool)
        for f, ch in zip(self._faults, self._channels, strict=True):
            if f.type == "dropout" and f.active(before):
                frozen[ch] = True
        held[~frozen] = clean[~frozen]

    def _calc(self, context, output):
        t, active = context.get_discrete_state(self._clock).get_value().tolist()
        if not active:  # idle: the sample as it is
            output.SetFromVector(self._clean.Eval(context))
            return
        y = self._clean.Eval(context).copy()
        for k, (f, ch) in enumerate(zip(self._faults, self._channels, strict=True)):
            if not f.active(t):
                continue
            kind, m = f.type, f.magnitude
            if kind == "nan":
                y[ch] = np.nan
            elif kind == "dropout":
                y[ch] = context.get_discrete_state(self._held).get_value()[ch]
            elif kind == "stuck":
                y[ch] = m
            elif kind == "spike":
                y[ch] += m
            elif kind == "saturation":
                y[ch] = np.clip(y[ch], -m, m)
            elif kind == "bias_drift":
                y[ch] += m * max(t - f.onset, 0.0)
            elif kind == "noise_burst":
                rng = np.random.default_rng([self._seed, k, int(round(t / self._h))])
                y[ch] += m * rng.standard_normal(len(ch))
        output.SetFromVector(y)

    def ActiveFaults(self, t: float) -> list:
        """The faults active at time ``t``."""
        return [f for f in self._faults if f.active(t)]


def AddSensorFaults(
    builder, port, faults, time_step: float = 0.01, seed: int = 0, name: str = "sensor_faults"
):
    """Puts a SensorFaultInjector with ``faults`` on the output ``port`` and returns its
    ``faulty`` port, to connect the sensor's consumers to. With no faults it adds nothing
    and returns ``port`` itself: faults off cost nothing."""
    faults = tuple(faults or ())
    if not faults:
        return port
    injector = builder.AddNamedSystem(name, SensorFaultInjector(port.size(), faults, time_step, seed))
    builder.Connect(port, injector.get_input_port())
    return injector.get_output_port()


def FaultRow(fault_type: str, onset: float, table: dict) -> tuple:
    """The faults of one row of a fault matrix (an experiment's ``FaultHooks.fault``):
    ``table`` maps each fault type to the keyword arguments of its SensorFault, onset apart
    (a dict), or of several injected together (a tuple of dicts: a noise burst on the forces
    and another on the moments). ValueError naming the table's types for any other."""
    if fault_type not in table:
        raise ValueError(f"fault type must be one of {', '.join(table)}, got {fault_type!r}")
    specs = table[fault_type]
    specs = (specs,) if isinstance(specs, dict) else tuple(specs)
    return tuple(SensorFault(type=fault_type, onset=float(onset), **kwargs) for kwargs in specs)
