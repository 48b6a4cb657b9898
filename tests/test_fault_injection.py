"""The sensor fault injector alone: each fault type on a sampled ramp, off costs nothing."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource, VectorLogSink, ZeroOrderHold
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.common.config import LoadConfig
from rehab_drake.systems.fault_injection import FAULT_TYPES, AddSensorFaults, SensorFault

H = 0.01


def _Run(faults, duration=1.0):
    """A 2-channel sampled ramp [t, -2 t] (10 ms) through AddSensorFaults; returns (t, clean,
    faulty) as logged every 10 ms."""
    b = DiagramBuilder()
    ramp = PiecewisePolynomial.FirstOrderHold([0.0, 10.0], np.array([[0.0, 10.0], [0.0, -20.0]]))
    source = b.AddSystem(TrajectorySource(ramp))
    hold = b.AddSystem(ZeroOrderHold(H, 2))
    b.Connect(source.get_output_port(), hold.get_input_port())
    port = AddSensorFaults(b, hold.get_output_port(), faults, H, seed=3)
    logs = []
    for p in (hold.get_output_port(), port):
        log = b.AddSystem(VectorLogSink(2, H))
        b.Connect(p, log.get_input_port())
        logs.append(log)
    diagram = b.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(duration)
    ctx = sim.get_context()
    clean, faulty = (log.FindLog(ctx) for log in logs)
    return clean.sample_times(), clean.data().T, faulty.data().T


def _window(t, onset, duration):
    return (t >= onset - 1e-9) & (t < onset + duration - 1e-9)


def test_no_faults_adds_nothing():
    b = DiagramBuilder()
    hold = b.AddSystem(ZeroOrderHold(H, 2))
    before = b.GetSystems()
    assert AddSensorFaults(b, hold.get_output_port(), []) is hold.get_output_port()
    assert b.GetSystems() == before


@pytest.mark.parametrize("kind", list(FAULT_TYPES))
def test_each_fault_acts_in_its_window_only(kind):
    onset, duration = 0.3, 0.2
    magnitude = {"stuck": 7.0, "spike": 5.0, "saturation": 0.35, "bias_drift": 10.0, "noise_burst": 1.0}
    fault = SensorFault(
        type=kind, onset=onset, duration=duration, magnitude=magnitude.get(kind, 0.0), channels=(0,)
    )
    t, clean, faulty = _Run([fault])
    # the fault acts on the samples taken in its window; channel 0 is the sample's own time
    inside = _window(clean[:, 0], onset, duration)
    assert inside.sum() == 20
    # outside the window, and on the other channel always, the same numbers
    assert np.array_equal(faulty[~inside], clean[~inside]) and np.array_equal(faulty[:, 1], clean[:, 1])
    x, y = clean[inside, 0], faulty[inside, 0]
    if kind == "nan":
        assert np.all(np.isnan(y))
    elif kind == "dropout":  # the last sample delivered before the onset, held
        assert np.all(y == clean[np.flatnonzero(inside)[0] - 1, 0])
    elif kind == "stuck":
        assert np.all(y == 7.0)
    elif kind == "spike":
        assert np.allclose(y - x, 5.0)
    elif kind == "saturation":
        assert np.array_equal(y, np.clip(x, -0.35, 0.35)) and np.any(x > 0.35)
    elif kind == "bias_drift":
        assert np.allclose(y - x, 10.0 * (x - onset))
    elif kind == "noise_burst":
        noise = y - x
        assert 0.5 < noise.std() < 1.6 and np.all(noise != 0)
        assert np.array_equal(_Run([fault])[2], faulty)  # seeded: the same every run


def test_faults_validate_and_load_from_yaml():
    fault = LoadConfig(
        SensorFault, data="type: spike\nonset: 1.0\nduration: .inf\nmagnitude: 3\nchannels: [5]"
    )
    assert fault == SensorFault("spike", 1.0, math.inf, 3.0, (5,)) and fault.active(1e6)
    # in a scenario's list, an item's unwritten fields take SensorFault's defaults
    from rehab_drake.diagrams.knee_self_paced import LoadKneeSelfPacedScenario

    scenario = LoadKneeSelfPacedScenario(
        data="faults: [{type: nan, onset: 3.0, duration: 0.5}, {type: stuck}]"
    )
    assert scenario.faults == (SensorFault("nan", 3.0, 0.5), SensorFault("stuck"))
    assert LoadKneeSelfPacedScenario(data="safety: {stale_time: null}").safety.stale_time is None
    for kwargs, text in (
        (dict(type="glitch"), "type must be one of"),
        (dict(onset=-1.0), "onset must be"),
        (dict(duration=0.0), "duration must be > 0"),
        (dict(type="saturation", magnitude=0.0), "magnitude must be"),
        (dict(type="noise_burst", magnitude=-1.0), "magnitude must be"),
        (dict(channels=(-1,)), "channels"),
    ):
        with pytest.raises(ValueError, match=text):
            SensorFault(**kwargs)
    b = DiagramBuilder()
    hold = b.AddSystem(ZeroOrderHold(H, 2))
    with pytest.raises(ValueError, match=r"channels must be in \[0, 1\]"):
        AddSensorFaults(b, hold.get_output_port(), [SensorFault(channels=(2,))])
