"""The H-MAN path experiment's protective stop (the fault matrix's rows are
``test_fault_matrices``'): the default runs unchanged by the idle safety layer, the soft stop
and the reset, and bad safety inputs."""

import numpy as np
import pytest

from rehab_drake.common.config import ConfigError
from rehab_drake.diagrams.hman_path import LoadHmanPathScenario, RunHmanPath
from rehab_drake.diagrams.hman_path.safety import StopProfile


@pytest.mark.parametrize(
    "mode, controller",
    [("zero", "adaptive"), ("assistive", "adaptive"), ("resistive", "adaptive"), ("assistive", "fixed")],
)
def test_the_idle_supervisor_leaves_the_run_unchanged(mode, controller):
    """With no stop the supervised loop gives the paper's loop's numbers, bitwise (measured
    too on the 20-cycle runs of every mode and controller)."""
    runs = {}
    for on in (True, False):
        scenario = LoadHmanPathScenario(
            data=f"mode: {mode}\ncontroller: {controller}\ncycles: 3\nsafety: {{enabled: {str(on).lower()}}}"
        )
        runs[on] = RunHmanPath(scenario)
    on, off = runs[True], runs[False]
    assert "safety" not in off and "X_ref" not in off
    for name in off.keys():
        np.testing.assert_array_equal(on[name], off[name], err_msg=name)
    assert np.all(on["safety"][:, 0] == 0.0) and on.meta["safety_stops"] == 0
    assert on.meta["safety_blocked"] == 0
    np.testing.assert_array_equal(on["X_ref"], on["X_d"])  # the reference sent is X_d itself


def test_the_stop_brings_the_reference_softly_to_rest_and_a_reset_resumes():
    """An emergency stop at 1.203 s, a reset at 1.8 s (the button released 0.05 s before),
    every 1 ms logged: the force never steps, the reference comes to rest inside the
    workspace, the gains and the memory are held, and the resume joins the live loop."""
    scenario = LoadHmanPathScenario(data="cycles: 4\nlog_period: 0.001")
    r = RunHmanPath(scenario, emergency_button_time=1.203, reset_time=1.8)
    t, status, Xr = r["time"], r["safety"], r["X_ref"]
    stopped = np.flatnonzero(status[:, 0] == 1.0)
    t_stop = t[stopped[0]]
    assert 1.203 < t_stop <= 1.22 and status[stopped[0], 1] == 1.0  # emergency_button
    u = np.clip(r["u"], -50.0, 50.0)
    step = np.abs(np.diff(u, axis=0)).max(axis=1)
    running = step[(t[1:] > 0.1) & (t[1:] < 1.19)]
    during = step[(t[1:] >= 1.19) & (t[1:] < 1.8)]
    # measured: 0.30 N per step at most from the stop on; the running loop's median 0.06,
    # its 99th percentile 6 N (its own wrap at 1 s: 100 N)
    assert during.max() < 1.0 and during.max() < np.percentile(running, 99)
    rest = (t > t_stop + scenario.stop_time + 0.01) & (t < 1.8)
    assert np.all(Xr[rest, 2:] == 0.0) and np.ptp(Xr[rest, :2], axis=0).max() == 0.0
    assert np.all(Xr[:, :2] >= r["command_lower"]) and np.all(Xr[:, :2] <= r["command_upper"])
    # the stop's travel: V T / 2 along the motion (0.63 m/s, 0.25 s: 8 cm), then held
    k = np.searchsorted(t, t_stop)
    assert 0.05 < np.linalg.norm(Xr[rest][0, :2] - Xr[k - 1, :2]) < 0.11
    held = (t > t_stop + 0.002) & (t < 1.8)
    np.testing.assert_array_equal(r["K"][held], np.broadcast_to(r["K"][held][0], r["K"][held].shape))
    np.testing.assert_array_equal(r["D"][held], np.broadcast_to(r["D"][held][0], r["D"][held].shape))
    # the learner gets no sample while stopped or resuming (counted as rejected)
    assert r.meta["learner_faults"] >= round((1.8 + 2.0 - t_stop) / scenario.time_step) - 5
    assert np.max(np.linalg.norm(r["f_h"], axis=1)) < 0.5 * 140.0
    # the resume: no step (up to the loop's own wrap at 3 s) and the live loop from 3.8 s
    assert r.meta["safety_resets"] == 1 and r.meta["safety_stops"] == 1
    assert step[(t[1:] >= 1.8) & (t[1:] < 2.95)].max() < 3.0
    live = t > 1.8 + scenario.safety.rest_time + 0.02
    np.testing.assert_array_equal(Xr[live], r["X_d"][live])


NAN = "type: nan, onset: 1.0, duration: 0.5, magnitude: 0.0"


@pytest.mark.parametrize(
    "data, field",
    [
        ("workspace_margin: 0.2", "workspace_margin"),
        ("stop_time: 0.0", "stop_time"),
        ("safety: {time_step: 0.0015}", "safety.time_step"),
        ("safety: {region: foot}", "region"),
        (f"faults: [{{{NAN}, channels: [2]}}]", r"faults\[0\].channels"),
        (f"faults: [{{{NAN}, channels: []}}]\nsafety: {{enabled: false}}", "safety.enabled"),
    ],
)
def test_bad_safety_fields_name_the_field(data, field):
    with pytest.raises(ConfigError, match=field):
        LoadHmanPathScenario(data=data)


def test_the_stop_profile_is_continuous_and_comes_to_rest():
    """G' = 1 - s, H' = u (1 - u)^2: at u = 0 the velocity and acceleration carry on, at
    u = 1 both are 0; the travel V T / 2 + A T^2 / 12."""
    assert StopProfile.G(0.0) == (0.0, 1.0, 0.0) and StopProfile.H(0.0) == (0.0, 0.0, 1.0)
    assert StopProfile.G(1.0) == (0.5, 0.0, 0.0) and StopProfile.H(1.0) == (1.0 / 12.0, 0.0, 0.0)
    for f in (StopProfile.G, StopProfile.H):
        u = np.linspace(0.0, 1.0, 2001)
        v = np.array([f(x) for x in u])
        inner = slice(1, -1)  # central differences
        np.testing.assert_allclose(np.gradient(v[:, 0], u)[inner], v[inner, 1], atol=2e-6)
        np.testing.assert_allclose(np.gradient(v[:, 1], u)[inner], v[inner, 2], atol=2e-5)
        assert abs(f(1.0 - 1e-9)[0] - f(1.0)[0]) < 1e-8 and abs(f(1.0 - 1e-9)[1]) < 1e-8
