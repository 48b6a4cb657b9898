"""The demo diagram (RDMP + GMR gate + synthetic limb), its figures and the CLI."""

import numpy as np
import pytest

from rehab_drake.cli import main
from rehab_drake.common.results import Results
from rehab_drake.diagrams.knee_self_paced.metrics import CountExceedances, CountReversals, TransitionTimes
from rehab_drake.diagrams.synthetic_self_paced import (
    LoadSyntheticSelfPacedScenario,
    RunSyntheticSelfPaced,
    SyntheticSelfPacedScenario,
)


@pytest.fixture(scope="module")
def run():
    return RunSyntheticSelfPaced(SyntheticSelfPacedScenario())


def test_the_impaired_limb_crosses_the_band_twice_and_turns_the_exercise_back(run):
    r = run
    z_lim = r.meta["z_lim"]
    assert CountExceedances(r.z, z_lim) == 2
    assert CountReversals(r.nu) == 2
    assert r.z.max() > 2 * z_lim
    assert np.all(np.abs(r.nu) <= 1)
    falls, rises = TransitionTimes(r.time, r.nu)
    assert falls and rises and max(falls) < 1.0 and min(rises) > 3 * max(falls)
    # the phase goes back (rises) after each reversal, then forward again
    dphase = np.diff(r.phase)
    assert (dphase > 0).any() and (dphase < 0).any()
    assert not r.has_nan()


def test_a_healthy_limb_never_reverses():
    scenario = LoadSyntheticSelfPacedScenario(data="force: {impairment_progress: null}\nduration: 22.0\n")
    r = RunSyntheticSelfPaced(scenario)
    assert np.abs(r.z).max() < scenario.gate.z_lim
    assert r.nu.min() == 1.0
    assert r.phase[-1] == pytest.approx(np.exp(-2.0))


def test_results_round_trip(run, tmp_path):
    r = run
    path = r.save(tmp_path / "r.npz")
    back = Results.load(path)
    assert set(back) == set(r)
    np.testing.assert_array_equal(back.nu, r.nu)
    assert back.meta["z_lim"] == r.meta["z_lim"]
    with pytest.raises(ValueError, match="identifiers"):
        back["not a name"] = 1


def test_scenario_yaml_rejects_unknown_fields_and_bad_values():
    with pytest.raises(ValueError, match="unknown field speed"):
        LoadSyntheticSelfPacedScenario(data="speed: 2\n")
    with pytest.raises(ValueError, match="z_lim"):
        LoadSyntheticSelfPacedScenario(data="gate: {z_lim: -1}\n")
    s = LoadSyntheticSelfPacedScenario(data="gate: {z_lim: 4.0}\n")
    assert s.gate.z_lim == 4.0 and s.gate.c1 == 0.05  # the rest keeps its defaults


def test_cli_demo_writes_figures_and_results(tmp_path, capsys):
    assert main(["simulate", "synthetic-self-paced", "--out", str(tmp_path)]) == 0
    out = tmp_path / "synthetic_self_paced"
    for name in ("results.npz", "fig6_demonstrations.png", "fig7_stage3_force.png", "fig8_stage3_motion.png"):
        assert (out / name).stat().st_size > 10_000 or name == "results.npz"
    text = capsys.readouterr().out
    assert "reversals: 2" in text


def test_cli_help(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    assert "demo" in capsys.readouterr().out
