"""The self-paced knee extension of paper 000, end to end (issue: the default job).

The module runs the real default scenario once through the command line's own path
(``rehab-drake simulate knee-self-paced``): five healthy demonstrations, the GMR, a sixth
healthy run through the gate and 60 s of the impaired leg, with the recording; and from the
same run, the realistic patient of stage 3 (section V, Fig. 7): three attempts that leave
the band, each further than the last, then the exercise runs to its end.
"""

import dataclasses as dc
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_standalone_recording
from pydrake.visualization import VisualizationConfig

from rehab_drake.cli import main
from rehab_drake.common.config import ConfigError, ConfigToYaml
from rehab_drake.common.results import Results
from rehab_drake.diagrams.knee_self_paced import (
    KneeSelfPacedScenario,
    LoadKneeSelfPacedScenario,
    MakeKneeSelfPacedDiagram,
    MeasureKneeSelfPaced,
    RunKneeSelfPaced,
)
from rehab_drake.diagrams.knee_self_paced.metrics import CountReversals
from rehab_drake.limbs.leg import LegPassiveTorques


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    assert main(["simulate", "knee-self-paced", "--out", str(out), "--quiet"]) == 0
    folder = out / "knee_self_paced"
    r = Results.load(folder / "results.npz")
    return folder, r, MeasureKneeSelfPaced(r)


def test_stage1_tracks_the_reference_and_the_demonstrations_differ(run):
    _, r, m = run
    assert r.demo_force.shape[0] == 5
    assert max(m.tracking_rms) < 2e-3 and max(m.tracking_max) < 2e-3  # m
    assert m.demo_spread > 0.1  # N: the trials' tone differs
    # each trial has its own sensor noise: sample-to-sample changes differ between trials
    jitter = np.diff(r.demo_wrench[:, 200:400, 3], axis=1)
    assert np.abs(jitter[0] - jitter[1]).std() > 0.3
    # the force norm grows along the extension as in the lab's demonstrations (1 -> 18 N)
    mean = r.demo_force.mean(axis=0)
    assert mean[50:150].mean() < 3.0 and 10.0 < mean[-200:].mean() < 25.0


def test_a_healthy_run_through_the_gate_never_reverses(run):
    _, r, m = run
    assert m.check_max_abs_z < r.meta["z_lim"]
    assert m.check_reversals == 0 and r.check_nu.min() == 1.0
    assert r.check_phase[-1] == pytest.approx(r.meta["x_f"])


def test_stage3_the_impaired_leg_drives_reversals(run):
    _, r, m = run
    z_lim = r.meta["z_lim"]
    assert (
        m.reversals >= 2
        and m.exceedances >= m.reversals
        and m.forward_passes in (m.reversals, m.reversals + 1)
    )
    assert m.attempts >= m.reversals and len(m.attempt_limits_deg) == m.attempts
    assert "np.float64" not in repr(m) and "peak_z" in str(m)
    assert m.peak_z > 1.5 * z_lim
    assert m.fall_times and max(m.fall_times) < 1.2  # nu 1 -> -1 within about a second
    assert m.rise_times and min(m.rise_times) > 3 * max(m.fall_times)
    assert m.phase_went_back
    # the force is inside the band until the knee reaches its limit (the first attempt)
    first = np.argmax(r.z > z_lim)
    assert r.time[first] > 5.0 and np.abs(r.z[100:first]).max() < z_lim
    # the patient relaxes with each attempt (the default scenario, paper 000's three
    # attempts), and the exercise completes only after them
    assert m.completed and m.completion_time > r.time[first]
    assert list(m.attempt_limits_deg) == sorted(m.attempt_limits_deg, reverse=True)


def test_the_knee_is_not_pushed_past_its_limit_by_more_than_the_margin(run):
    _, r, m = run
    assert m.knee_min_deg < m.knee_limit_deg  # the limb did reach its limit (attempts)
    assert m.knee_overshoot_deg <= r.meta["knee_margin_deg"]


def test_loop_closure_and_no_nan(run):
    _, r, m = run
    assert m.max_gap <= 1e-5
    assert m.nan_signals == ()


def test_figures_and_recording_are_written(run):
    folder, _, _ = run
    for name in ("fig5_tracking", "fig6_demonstrations", "fig7_stage3_force", "fig8_stage3_motion"):
        png = (folder / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 30_000
    html = (folder / "stage3_recording.html").read_text(encoding="utf-8")
    assert_standalone_recording(
        html, ["lower_limb_pr4/platform", "leg/shank", "/force_arrow", "/force_arrow/shaft"]
    )


def test_a_shortened_scenario_file_runs_through_the_same_path(tmp_path, capsys):
    """The CLI with --scenario FILE, shortened; its summary and its progress lines."""
    scenario = tmp_path / "short.yaml"
    scenario.write_text(
        "n_demonstrations: 2\nhealthy_check: false\nstage3_duration: 2.0\nn_basis: 400\n"
        "path: {duration: 8.0, hold: 0.5, ramp: 1.0}\n"
    )
    assert (
        main(
            [
                "simulate",
                "knee-self-paced",
                "--scenario",
                str(scenario),
                "--out",
                str(tmp_path),
                "--no-record",
            ]
        )
        == 0
    )
    r = Results.load(tmp_path / "knee_self_paced" / "results.npz")
    assert r.demo_force.shape == (2, 801)
    assert r.time[-1] == pytest.approx(2.0, abs=0.011)
    assert not (tmp_path / "knee_self_paced" / "stage3_recording.html").exists()
    captured = capsys.readouterr()
    assert "2 healthy demonstrations" in captured.out and "loop-closure gap" in captured.out
    # progress on stderr, not a terminal here: one line per finished stage
    assert "stage 1: demonstration 2" in captured.err and "stage 3: impaired leg" in captured.err
    assert "\r" not in captured.err


def test_scenario_defaults_are_the_papers_and_yaml_is_strict():
    s = LoadKneeSelfPacedScenario()
    # the packaged YAML and the dataclass agree, so a user file overrides either the same way
    assert ConfigToYaml(s) == ConfigToYaml(KneeSelfPacedScenario())
    assert (s.gate.z_lim, s.gate.c1, s.gate.c2, s.gate.c3, s.gate.c4) == (5.0, 0.05, 0.01, 0.005, 0.001)
    assert (s.rdmp.K, s.rdmp.D, s.rdmp.alpha_x, s.n_basis) == (1.0, 2.0, 2.0, 1000)
    assert (s.n_demonstrations, s.n_components, s.path.dt, s.path.duration) == (5, 8, 0.01, 21.51)
    assert s.path.start == (-0.18, 0.9) and s.path.end == (0.0, 0.9)
    assert s.leg.l_eq == (s.leg.foot_length, s.leg.foot_width, s.leg.shank_length)
    # a field left out keeps its default
    assert LoadKneeSelfPacedScenario(data="stage3_duration: 5.0\n").gate == s.gate
    with pytest.raises(ConfigError, match="unknown field speed"):
        LoadKneeSelfPacedScenario(data="speed: 1.0\n")
    with pytest.raises(ConfigError, match=r"gate\.z_lim must be"):
        LoadKneeSelfPacedScenario(data="gate: {z_lim: 0.0}\n")
    # Drake's own configs, loaded field by field
    s5 = LoadKneeSelfPacedScenario(data="plant_config: {time_step: 0.005}\n")
    assert s5.plant_config.time_step == 0.005
    assert s5.plant_config.discrete_contact_approximation == "similar"
    with pytest.raises(ConfigError, match=r"plant_config\.time_step \(0\.003\) must divide"):
        LoadKneeSelfPacedScenario(data="plant_config: {time_step: 0.003}\n")
    with pytest.raises(ConfigError, match=r"plant_config\.discrete_contact_approximation must be one of"):
        LoadKneeSelfPacedScenario(data="plant_config: {discrete_contact_approximation: tamsi}\n")
    with pytest.raises(
        ConfigError,
        match=r"unknown field plant_config\.time_stepp \(did you mean plant_config\.time_step\?\)",
    ):
        LoadKneeSelfPacedScenario(data="plant_config: {time_stepp: 0.01}\n")
    with pytest.raises(ValueError, match=r"visualization\.publish_period"):
        KneeSelfPacedScenario(visualization=VisualizationConfig(publish_period=0.0))
    for field, value in (
        ("stage3_duration", float("inf")),
        ("random_seed", -1),
        ("knee_margin_deg", -1.0),
        ("n_basis", 5000),
        ("n_components", 0),
    ):
        with pytest.raises(ValueError, match=field):
            KneeSelfPacedScenario(**{field: value})


def test_fig6_draws_every_gaussian_above_the_demonstrations(run):
    from matplotlib.patches import Polygon

    from rehab_drake.diagrams.knee_self_paced.figures import PlotFig6Demonstrations
    from rehab_drake.learning import fit_gmr

    _, r, _ = run
    gmr = fit_gmr(r.demo_phase, r.demo_force, n_components=8, random_state=7)
    fig = PlotFig6Demonstrations(
        r.demo_time, r.demo_phase[0], r.demo_force, gmr, 5.0, alpha_x=2.0, tau=float(r.meta["tau"])
    )
    ax = fig.axes[0]
    ellipses = [p for p in ax.patches if isinstance(p, Polygon)]
    assert len(ellipses) == 8
    assert min(p.get_zorder() for p in ellipses) > max(line.get_zorder() for line in ax.lines[:5])
    # each ellipse sits over the demonstrations' time span
    for p in ellipses:
        x = p.get_xy()[:, 0]
        assert 0.0 <= x.mean() <= r.demo_time[-1]


def test_builder_rejects_bad_stages():
    s = LoadKneeSelfPacedScenario()
    with pytest.raises(ValueError, match="stage"):
        MakeKneeSelfPacedDiagram(s, "rehearsal", rdmp_model=None)
    with pytest.raises(ValueError, match="gmr"):
        MakeKneeSelfPacedDiagram(s, "reproduction", rdmp_model=None)


# -- the realistic patient of stage 3 (paper 000, section V, Fig. 7), the default ------------
IDENTICAL_ATTEMPTS = (
    Path(__file__).resolve().parents[1] / "rehab_drake/diagrams/knee_self_paced/knee_identical_attempts.yaml"
)
#: Stage 3 of the short runs: the first two attempts (the second ends near 24 s).
SHORT_STAGE3 = 26.0


def _scenario(**changes):
    """The default scenario, without the healthy check (stage 3 does not use it)."""
    scenario = LoadKneeSelfPacedScenario()
    return dc.replace(scenario, healthy_check=False, **changes)


def _attempts(leg, knee, every):
    """The attempts in a logged knee flexion (rad), found as the leg's system defines them
    (LegParams), looking at every ``every``-th sample as the system does: (start, end)
    sample indices and each attempt's limit (rad)."""
    limit0, exit_margin = np.deg2rad(leg.knee_rom_limit_deg), np.deg2rad(leg.attempt_exit_deg)
    found, start, n = [], None, 0
    limit = limit0
    for i in range(0, len(knee), every):
        if start is None and knee[i] < limit:
            start, n = i, n + 1
        elif start is not None and knee[i] > limit + exit_margin:
            found.append((start, i, limit))
            start = None
            limit = limit0 - leg.attempt_variation(n)[0]
    if start is not None:
        found.append((start, len(knee), limit))
    return found


@pytest.fixture(scope="module")
def runs(run):
    """The default run (the command line's, ``run``: its stage 3 is the same with or without
    the healthy check, whose trial has its own seed), the same scenario with a shorter stage
    3 and another patient's."""
    scenario = _scenario()
    full = run[1]
    again = RunKneeSelfPaced(dc.replace(scenario, stage3_duration=SHORT_STAGE3))
    other_leg = dc.replace(scenario.leg, patient_seed=scenario.leg.patient_seed + 1)
    other = RunKneeSelfPaced(dc.replace(scenario, leg=other_leg, stage3_duration=SHORT_STAGE3))
    return scenario, full, again, other


def test_the_identical_patient_is_an_override_of_the_default():
    default = LoadKneeSelfPacedScenario()
    identical = LoadKneeSelfPacedScenario(filename=IDENTICAL_ATTEMPTS)
    assert default.leg.attempts_vary and not identical.leg.attempts_vary
    assert ConfigToYaml(dc.replace(identical, leg=default.leg)) == ConfigToYaml(default)
    assert dc.replace(identical.leg, attempts_vary=True) == default.leg


def test_three_attempts_each_further_then_the_exercise_ends(runs):
    scenario, r, _, _ = runs
    assert not r.has_nan()
    assert CountReversals(r.nu) == 3
    every = LegPassiveTorques.ATTEMPT_STEPS * scenario.plant_config.time_step / scenario.rdmp.time_step
    found = _attempts(scenario.leg, r.leg[:, 1], int(round(every)))
    assert len(found) == 3
    least = []
    reversals = np.flatnonzero((r.nu[:-1] >= 0) & (r.nu[1:] < 0)) + 1
    for start, end, limit in found:
        knee = r.leg[start:end, 1]
        least.append(knee.min())
        # the knee was in its range and never pushed past the attempt's limit by more
        # than the scenario's margin
        assert knee.min() < limit
        assert np.rad2deg(limit - knee.min()) <= scenario.knee_margin_deg
        # the robot turned back during the attempt: one reversal in it
        assert np.sum((reversals >= start) & (reversals < end)) == 1
    # each attempt differs from the last: the knee extends further each time (relaxing)
    assert np.all(np.diff(np.rad2deg(least)) < -2.0)
    # the phase reaches its end x_f, and stays there, inside the run
    x_f = r.meta["x_f"]
    done = np.flatnonzero(r.phase <= x_f + 1e-9)
    assert done.size and r.time[done[0]] < scenario.stage3_duration - 2.0
    assert np.all(r.phase[done[0] :] <= x_f + 1e-6)


def test_the_same_seed_repeats_the_run_and_another_differs(runs):
    _, full, again, other = runs
    n = len(again.time)
    assert again.time[-1] == pytest.approx(SHORT_STAGE3)
    for key in ("demo_force", "demo_leg"):
        np.testing.assert_array_equal(again[key], full[key])
    for key in ("phase", "nu", "z", "leg", "wrench"):
        np.testing.assert_array_equal(again[key], full[key][:n])
    assert CountReversals(again.nu) == 2
    # another patient seed: another patient and other attempts
    assert not np.allclose(other.demo_force, full.demo_force)
    assert not np.allclose(other.leg, full.leg[:n])
    assert not np.allclose(other.phase, full.phase[:n])
