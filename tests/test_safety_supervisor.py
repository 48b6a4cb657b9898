"""The safety supervisor alone: one test per reason code, the hold, the soft rest, the reset."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from rehab_drake.systems.safety_supervisor import (
    BODY_REGION_LIMITS,
    SafetySupervisor,
    SafetySupervisorParams,
    StopReason,
)

H = 0.01


class Bench:
    """A supervisor on fixed inputs, advanced by hand: a 2-entry command with velocity, a
    3-vector force (its norm), a 3-entry sample that varies by default."""

    def __init__(self, rest=None, **params):
        params.setdefault("rate_limit", 1.0)
        params.setdefault("sensor_range", 500.0)
        self.sup = SafetySupervisor(
            SafetySupervisorParams(**params),
            lower=[-1.0, -1.0],
            upper=[1.0, 1.0],
            force_size=3,
            sample_size=3,
            with_velocity=True,
            rest=rest,
        )
        self.sim = Simulator(self.sup)
        self.ctx = self.sim.get_mutable_context()
        self.k = 0
        self.set(force=[10.0, 0, 0], command=[0.0, 0.0], velocity=[0.0, 0.0], button=0.0, reset=0.0)
        self.varying = True
        self.sample = None
        self.sim.Initialize()

    def set(self, **values):
        for name, value in values.items():
            port = {"velocity": "command_velocity"}.get(name, name)
            self.sup.GetInputPort(port).FixValue(self.ctx, np.atleast_1d(np.asarray(value, float)))

    def step(self, n=1, **values):
        """Sets ``values``, then advances n steps, the sample changing each step unless
        ``sample`` was set."""
        self.set(**values)
        outs = []
        for _ in range(n):
            sample = self.sample if self.sample is not None else [0.1 * math.sin(self.k), 0.0, 1.0]
            self.set(sample=sample)
            self.k += 1
            self.sim.AdvanceTo(self.k * H)
            outs.append(self.out())
        return np.array(outs)

    def out(self):
        return self.sup.GetOutputPort("safe_command").Eval(self.ctx).copy()

    @property
    def reason(self):
        return StopReason(int(self.sup.GetOutputPort("reason").Eval(self.ctx)[0]))


def test_body_region_limits_are_iso_ts_15066():
    assert BODY_REGION_LIMITS == {
        "lower_leg": 130.0,
        "thigh_knee": 220.0,
        "hand": 140.0,
        "forearm_wrist": 160.0,
        "upper_arm": 150.0,
    }
    p = SafetySupervisorParams(region="hand")
    assert p.limit == 140.0 and p.stop_force == pytest.approx(112.0)
    assert SafetySupervisorParams(force_limit=50.0).limit == 50.0
    for field, value, text in (
        ("region", "elbow", "region must be one of"),
        ("stop_fraction", 1.5, "stop_fraction must be in (0, 1]"),
        ("force_limit", -1.0, "force_limit must be"),
        ("stale_time", 0.001, "stale_time must be in"),
        ("rate_limit", 0.0, "rate_limit must be"),
        ("rest_time", math.inf, "rest_time must be"),
    ):
        with pytest.raises(ValueError, match=text.replace("(", r"\(").replace("]", r"\]")):
            SafetySupervisorParams(**{field: value})
    with pytest.raises(ValueError, match="lower must be below upper"):
        SafetySupervisor(SafetySupervisorParams(), [0.0], [0.0], 1, 1)
    with pytest.raises(ValueError, match="rest must lie"):
        SafetySupervisor(SafetySupervisorParams(), [0.0], [1.0], 1, 1, rest=[2.0])


def test_passes_the_command_through_unchanged_while_safe():
    b = Bench()
    outs = b.step(5, command=[0.123456789, -0.5], velocity=[0.3, -0.2])
    assert np.array_equal(outs[-1], [0.123456789, -0.5, 0.3, -0.2])
    assert b.reason == StopReason.NONE and not b.sup.IsStopped(b.ctx)


@pytest.mark.parametrize(
    "reason, change",
    [
        (StopReason.EMERGENCY_BUTTON, dict(button=1.0)),
        (StopReason.SENSOR_NON_FINITE, dict(sample=[np.nan, 0.0, 1.0])),
        (StopReason.SENSOR_SATURATED, dict(sample=[600.0, 0.0, 1.0])),
        (StopReason.SENSOR_STALE, dict(sample=[0.2, 0.0, 1.0])),
        (StopReason.FORCE_LIMIT, dict(force=[0.0, 150.0, 150.0])),  # 212 N > 0.8 * 220
        (StopReason.COMMAND_NON_FINITE, dict(command=[np.nan, 0.0])),
        (StopReason.COMMAND_NON_FINITE, dict(velocity=[0.0, np.inf])),  # a finite pose, its rate not
        (StopReason.WORKSPACE, dict(command=[0.0, 1.2])),
        (StopReason.COMMAND_RATE, dict(command=[0.05, 0.0])),  # 5 m/s > 1 m/s
    ],
)
def test_each_reason_latches_a_hold_without_a_step(reason, change):
    b = Bench()
    before = b.step(3)[-1]
    sample = change.pop("sample", None)
    if sample is not None:
        b.sample = sample
    outs = b.step(20, **change)
    assert b.reason == reason and b.sup.IsStopped(b.ctx)
    # never sent: the output holds the last safe command (the pose), velocity 0
    assert np.all(np.isfinite(outs)) and np.all(np.abs(outs[:, :2]) <= 1.0)
    assert np.array_equal(outs[-1], [*before[:2], 0.0, 0.0])
    assert np.abs(np.diff(outs[:, :2], axis=0)).max() <= 1e-12  # held: no motion, no step
    # latched: the condition going away does not clear it
    b.sample = None
    b.step(5, button=0.0, force=[10.0, 0, 0], command=[0.0, 0.0])
    assert b.reason == reason
    if reason == StopReason.SENSOR_STALE:
        # a sensor is stale after stale_time (0.1 s) of identical samples, not before
        assert 0.1 < b.sup.GetStopTime(b.ctx) - 0.03 <= 0.1 + 1.5 * H


@pytest.mark.parametrize("entry", [500.0, -500.0])
def test_a_sample_exactly_at_the_sensor_range_is_saturated(entry):
    """SENSOR_SATURATED is "at or beyond sensor_range" (|entry| >= range): a saturated sensor
    reads exactly its range (500 here), of either sign, and latches the stop at the first
    update; a reading just inside it does not."""
    b = Bench()
    b.step(3)
    b.sample = [entry, 0.0, 1.0]
    b.step(1)
    assert b.reason == StopReason.SENSOR_SATURATED and b.sup.IsStopped(b.ctx)
    inside = Bench()
    inside.step(3)
    inside.sample = [np.nextafter(entry, 0.0), 0.0, 1.0]
    inside.step(1)
    assert inside.reason == StopReason.NONE and not inside.sup.IsStopped(inside.ctx)


def test_the_unsafe_command_is_held_at_once_and_latched_at_the_next_step():
    b = Bench()
    b.step(2)
    b.set(command=[np.nan, 0.0])
    assert np.array_equal(b.out(), [0.0, 0.0, 0.0, 0.0])  # held before the update sees it
    b.step(1)
    assert b.reason == StopReason.COMMAND_NON_FINITE and b.sup.GetBlockedCount(b.ctx) == 1


def test_reset_blends_back_without_a_step_and_the_soft_rest_is_smooth():
    b = Bench(rest=[0.5, -0.5], rest_time=0.5)
    b.step(3, command=[0.2, 0.1])
    outs = b.step(80, button=1.0)  # 0.8 s: the ramp to rest (0.5 s) ends
    assert b.reason == StopReason.EMERGENCY_BUTTON
    assert np.allclose(outs[-1], [0.5, -0.5, 0.0, 0.0])
    # quintic: no step, the largest change per step 1.875 |rest - pose| h / rest_time
    assert np.abs(np.diff(outs[:, :2], axis=0)).max() <= 1.875 * 0.6 * H / 0.5 + 1e-9
    # the velocity is the ramp's derivative
    assert np.allclose(np.diff(outs[:, 0]) / H, 0.5 * (outs[1:, 2] + outs[:-1, 2]), atol=0.02)
    b.step(2, button=0.0)
    assert b.reason == StopReason.EMERGENCY_BUTTON  # released, still latched
    outs = b.step(80, reset=1.0)
    assert b.reason == StopReason.NONE and b.sup.GetResetCount(b.ctx) == 1
    assert np.abs(np.diff(outs[:, :2], axis=0)).max() <= 1.875 * 0.6 * H / 0.5 + 1e-9
    assert np.array_equal(outs[-1], [0.2, 0.1, 0.0, 0.0])  # the live command again, exactly
    assert not b.sup.IsStopped(b.ctx)
    # a second stop needs no new reset edge to latch
    b.step(3, button=1.0)
    assert b.reason == StopReason.EMERGENCY_BUTTON and b.sup.GetStopCount(b.ctx) == 2


def test_reset_while_the_fault_persists_latches_again():
    b = Bench()
    b.step(2)
    b.step(3, force=[0.0, 0.0, 200.0])
    assert b.reason == StopReason.FORCE_LIMIT
    b.step(3, reset=1.0)
    assert b.reason == StopReason.FORCE_LIMIT and b.sup.GetResetCount(b.ctx) == 1


@pytest.mark.parametrize(
    "press, reset, expected",
    [
        (None, None, [(0.0, 0, 0), (5.0, 0, 0)]),
        (1.0, None, [(0.99, 0, 0), (1.0, 1, 0), (5.0, 1, 0)]),
        (0.0, None, [(0.0, 1, 0), (5.0, 1, 0)]),
        (1.0, 2.0, [(0.99, 0, 0), (1.5, 1, 0), (1.96, 0, 0), (2.0, 0, 1), (5.0, 0, 1)]),
        (0.0, 2.0, [(0.0, 1, 0), (1.96, 0, 0), (2.0, 0, 1)]),
    ],
)
def test_scripted_buttons_press_hold_release_before_the_reset(press, reset, expected):
    from pydrake.systems.framework import DiagramBuilder

    from rehab_drake.systems.safety_supervisor import AddSafetyButtons

    b = DiagramBuilder()
    sup = b.AddSystem(SafetySupervisor(SafetySupervisorParams(), [-1.0], [1.0], force_size=1, sample_size=1))
    button, reset_source = AddSafetyButtons(b, sup, press, reset)
    diagram = b.Build()
    context = diagram.CreateDefaultContext()
    for t, pressed, resetting in expected:
        context.SetTime(t)
        assert button.get_output_port().Eval(button.GetMyContextFromRoot(context))[0] == pressed, t
        assert (
            reset_source.get_output_port().Eval(reset_source.GetMyContextFromRoot(context))[0] == resetting
        ), t
    with pytest.raises(ValueError, match="reset_time must come more than 0.05 s after press_time"):
        AddSafetyButtons(DiagramBuilder(), sup, 1.0, 1.02)
