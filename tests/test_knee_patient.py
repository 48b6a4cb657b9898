"""The realistic patient of stage 3 (paper 000, section V, Fig. 7), the knee experiment's
default, through the real builder and runner: three attempts that leave the band, each
further than the last, then the exercise runs to its end."""

import dataclasses as dc
from pathlib import Path

import numpy as np
import pytest

from rehab_drake.common.config import ConfigToYaml
from rehab_drake.diagrams.knee_self_paced import LoadKneeSelfPacedScenario, RunKneeSelfPaced
from rehab_drake.diagrams.knee_self_paced.metrics import CountReversals
from rehab_drake.limbs.leg import LegPassiveTorques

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
def runs():
    scenario = _scenario()
    full = RunKneeSelfPaced(scenario)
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
