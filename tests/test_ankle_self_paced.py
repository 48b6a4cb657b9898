"""Across papers: paper 000's self-paced gate on paper 001's 3-PRS with the injured foot,
through its real builder, shortened."""

import numpy as np
import pytest

from rehab_drake.common.config import ConfigError
from rehab_drake.diagrams.ankle_self_paced import (
    AnkleGmr,
    LoadAnkleSelfPacedScenario,
    MeasureAnkleSelfPaced,
    RunAnkleSelfPaced,
    WriteAnkleSelfPacedFigure,
)


@pytest.fixture(scope="module")
def run():
    scenario = LoadAnkleSelfPacedScenario(data="n_demonstrations: 3\nstage3_duration: 12.0")
    r = RunAnkleSelfPaced(scenario)
    return scenario, r, AnkleGmr(r), MeasureAnkleSelfPaced(r, scenario)


def test_healthy_never_reverses_and_the_injured_ankle_turns_the_exercise_back(run, tmp_path):
    scenario, r, gmr, m = run
    z_lim = scenario.gate.z_lim
    # the GMR follows the healthy demonstrations (its mean within 0.5 N m of theirs)
    mu, _ = gmr.predict(r["demo_phase"][0])
    assert np.abs(mu - r["demo_force"].mean(axis=0)).max() < 0.5
    assert 15.0 < m.healthy_peak_moment < 20.0  # dorsiflexion to 0.3 rad, measured 17.3
    # a healthy foot through the gate: never slowed, never reversed, reaches the end
    assert m.healthy_min_nu == pytest.approx(1.0) and m.healthy_peak_z < z_lim
    assert m.healthy_finished
    # the injured ankle (Table 1's reduced ranges) pushes the force out of the band: the gate
    # reverses the exercise, which never gets far into the range
    assert m.reversals >= 1 and m.peak_z > z_lim
    assert m.furthest_phase > 0.6  # the healthy peak sits at phase 0.37
    first = int(np.flatnonzero(r["nu"] < 0)[0])
    assert np.max(r["z"][: first + 1]) > z_lim  # the reversal follows a z-score over z_lim
    assert not r.has_nan()
    assert WriteAnkleSelfPacedFigure(r, gmr, tmp_path / "f.png").stat().st_size > 20_000


def test_bad_scenarios_name_the_field():
    for text, match in (
        ("amplitude: [0.0, 0.3]", "amplitude must be 3 numbers"),
        ("n_demonstrations: 1", "n_demonstrations"),
        ("moment_spread: 0.9", "moment_spread"),
        ("gate: {time_step: 0.02}", "gate.time_step"),
    ):
        with pytest.raises(ConfigError, match=match):
            LoadAnkleSelfPacedScenario(data=text)
