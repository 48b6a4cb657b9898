"""The one set of checks every parameter class and builder uses.

Each check returns the value it accepted (as float, int or tuple) and otherwise raises a
ValueError that names the parameter, the value it got and the allowed range, e.g.
``time_step must be in (0, 0.1] s, got 0.5``. ``name`` may be dotted (``gate.c1``) so the
message says where the value sits in a scenario.
"""

import math
import numbers

__all__ = [
    "SAP_APPROXIMATIONS",
    "check_choice",
    "check_fault_channels",
    "check_finite",
    "check_in_range",
    "check_int",
    "check_non_negative",
    "check_plant_config",
    "check_positive",
    "check_time_step",
    "check_vector",
    "check_visualization_config",
]


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def _as_float(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return float(value)


def check_finite(name: str, value, unit: str = "") -> float:
    """``value`` as a float; it must be finite."""
    v = _as_float(name, value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number{_unit(unit)}, got {value}")
    return v


def check_in_range(
    name: str,
    value,
    lo: float = -math.inf,
    hi: float = math.inf,
    unit: str = "",
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """``value`` as a finite float in [lo, hi] (an open end with ``lo_open``/``hi_open``)."""
    v = _as_float(name, value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        left = "(" if lo_open or lo == -math.inf else "["
        right = ")" if hi_open or hi == math.inf else "]"
        raise ValueError(f"{name} must be in {left}{lo:g}, {hi:g}{right}{_unit(unit)}, got {value}")
    return v


def check_positive(name: str, value, unit: str = "") -> float:
    """``value`` as a finite float > 0."""
    v = _as_float(name, value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a finite value > 0{_unit(unit)}, got {value}")
    return v


def check_non_negative(name: str, value, unit: str = "") -> float:
    """``value`` as a finite float >= 0."""
    v = _as_float(name, value)
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"{name} must be a finite value >= 0{_unit(unit)}, got {value}")
    return v


def check_time_step(name: str, value, max_step: float = 0.1) -> float:
    """A sampling period or plant step in (0, max_step] s."""
    return check_in_range(name, value, 0.0, max_step, "s", lo_open=True)


def check_int(name: str, value, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int (a whole float such as 5.0 from YAML is accepted) in [lo, hi]."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if isinstance(value, numbers.Integral):
        v = int(value)
    elif isinstance(value, numbers.Real) and math.isfinite(value) and float(value).is_integer():
        v = int(value)
    else:
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        if hi is None:
            raise ValueError(f"{name} must be an integer >= {lo}, got {value}")
        if lo is None:
            raise ValueError(f"{name} must be an integer <= {hi}, got {value}")
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value}")
    return v


def check_vector(
    name: str,
    values,
    size: int | None = None,
    lo: float = -math.inf,
    hi: float = math.inf,
    unit: str = "",
    lo_open: bool = False,
) -> tuple:
    """``values`` as a tuple of finite floats in [lo, hi] (``lo_open``: (lo, hi]), of
    length ``size`` when given."""
    try:
        items = list(values)
    except TypeError:
        raise ValueError(f"{name} must be a list of numbers, got {values!r}") from None
    if size is not None and len(items) != size:
        raise ValueError(f"{name} must have {size} entries, got {len(items)}: {values!r}")
    if not items:
        raise ValueError(f"{name} must not be empty")
    return tuple(
        check_in_range(f"{name}[{i}]", v, lo, hi, unit, lo_open=lo_open) for i, v in enumerate(items)
    )


def check_choice(name: str, value, choices) -> object:
    """``value``, which must be one of ``choices``."""
    if value not in tuple(choices):
        allowed = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


#: The discrete solvers that take the robots' closed-chain constraints and make the plant's
#: PD implicit (TAMSI refuses both).
SAP_APPROXIMATIONS = ("sap", "similar", "lagged")


def check_plant_config(name: str, config, max_step: float = 0.01):
    """A ``MultibodyPlantConfig`` for the robots here: discrete, time_step in (0, max_step]
    s, a SAP-based discrete approximation. Returns ``config``."""
    check_time_step(f"{name}.time_step", config.time_step, max_step)
    check_choice(
        f"{name}.discrete_contact_approximation", config.discrete_contact_approximation, SAP_APPROXIMATIONS
    )
    return config


def check_visualization_config(name: str, config):
    """A ``VisualizationConfig`` whose publish period (the recording's frame period) is in
    (0, 1] s. Returns ``config``."""
    check_in_range(f"{name}.publish_period", config.publish_period, 0.0, 1.0, "s", lo_open=True)
    return config


def check_fault_channels(name: str, faults, size: int, signal: str = "the wrench") -> tuple:
    """``faults`` (SensorFaults) as a tuple; every fault's channels must index ``signal``, a
    vector of ``size`` entries: ValueError naming ``<name>[k].channels`` and the range."""
    faults = tuple(faults)
    for k, fault in enumerate(faults):
        if any(not 0 <= c < size for c in fault.channels):
            raise ValueError(
                f"{name}[{k}].channels must index {signal}, in [0, {size - 1}], got {list(fault.channels)}"
            )
    return faults
