"""The command line: experiments from the registry, scenario overrides, one-line errors."""

import pytest

from rehab_drake.cli import main
from rehab_drake.common.config import ConfigError, ConfigToYaml, LoadConfig
from rehab_drake.common.results import Results
from rehab_drake.diagrams.registry import DEFAULT_EXPERIMENT, Experiment, Experiments, GetExperiment
from rehab_drake.systems import GateParams


def test_registry_finds_every_experiment_folder():
    experiments = Experiments()
    assert {"ankle-ilc", "ankle-self-paced", "hman-path", "knee-self-paced", "synthetic-self-paced"} <= set(
        experiments
    )
    assert DEFAULT_EXPERIMENT in experiments
    for name, e in experiments.items():
        assert e.name == name and e.scenario_file.is_file()
        # each packaged YAML loads and equals its scenario's defaults
        scenario = e.load_scenario()
        assert ConfigToYaml(scenario) == ConfigToYaml(type(scenario)())
    with pytest.raises(
        ValueError,
        match="unknown experiment .nope.; known: " + ", ".join(experiments),
    ):
        GetExperiment("nope")
    with pytest.raises(ValueError, match="lowercase words"):
        Experiment("Knee_Self", "", experiments[DEFAULT_EXPERIMENT].scenario_file, *[None] * 5, folder="x")


def _one_line_error(capsys, argv, *fragments):
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("rehab-drake: error: ")
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    assert "Traceback" not in captured.err and captured.out == ""


def test_bad_input_prints_one_line_and_exits_2(capsys, tmp_path):
    sim = ["simulate", "synthetic-self-paced", "--out", str(tmp_path)]
    _one_line_error(capsys, ["simulate", "nope"], "invalid choice: 'nope'", "knee-self-paced")
    _one_line_error(
        capsys, [*sim, "--scenario-text", "gate: {c_1: 0.1}"], "unknown field gate.c_1", "gate.c1?"
    )
    _one_line_error(capsys, [*sim, "--scenario-text", "gate: {z_lim: -1}"], "gate.z_lim must be", "> 0")
    _one_line_error(capsys, [*sim, "--scenario-text", "duration: abc"], "duration must be a number")
    _one_line_error(capsys, [*sim, "--scenario-text", "gate: [1"], "malformed YAML", "line 1")
    _one_line_error(capsys, [*sim, "--scenario", str(tmp_path / "missing.yaml")], "scenario file not found")
    _one_line_error(capsys, ["show", "hman", "--duration", "inf"], "--duration", "(0, 3600]")
    _one_line_error(capsys, ["show", "hman", "--duration", "-1"], "--duration")
    _one_line_error(capsys, ["show", "robot9"], "invalid choice: 'robot9'")
    assert not any(tmp_path.iterdir())  # nothing written on bad input


def test_debug_shows_the_traceback(tmp_path):
    with pytest.raises(ConfigError, match="gate.z_lim"):
        main(["--debug", "simulate", "synthetic-self-paced", "--scenario-text", "gate: {z_lim: -1}"])


def test_file_then_text_override(tmp_path, capsys):
    """--scenario FILE first, --scenario-text over it; an empty file means no overrides."""
    empty = tmp_path / "empty.yaml"
    empty.write_text("# nothing here\n")
    assert main(["simulate", "synthetic-self-paced", "--scenario", str(empty), "--print-scenario"]) == 0
    text = capsys.readouterr().out
    default = GetExperiment("synthetic-self-paced").load_scenario()
    assert text == ConfigToYaml(default)
    short = tmp_path / "short.yaml"
    short.write_text("duration: 7.0\ngate: {z_lim: 4.0}\n")
    argv = ["simulate", "synthetic-self-paced", "--scenario", str(short), "--scenario-text", "duration: 6.0"]
    assert main([*argv, "--print-scenario"]) == 0
    loaded = LoadConfig(type(default), data=capsys.readouterr().out)
    assert loaded.duration == 6.0 and loaded.gate.z_lim == 4.0 and loaded.gate.c1 == default.gate.c1
    assert main([*argv, "--out", str(tmp_path)]) == 0
    r = Results.load(tmp_path / "synthetic_self_paced" / "results.npz")
    assert r.time[-1] == pytest.approx(6.0, abs=0.011)
    assert "simulated 6.0 s" in capsys.readouterr().out


def test_parameter_errors_name_their_section():
    with pytest.raises(ConfigError, match=r"^unknown field c_1 \(did you mean c1\?\)"):
        LoadConfig(GateParams, data="c_1: 0.1")
    with pytest.raises(ConfigError, match=r"^z_lim must be"):
        LoadConfig(GateParams, data="z_lim: 0")
    with pytest.raises(ConfigError, match=r"one_sided must be true or false"):
        LoadConfig(GateParams, data="one_sided: 3")
    # YAML 1.2 floats, as Drake's own parser reads them
    assert LoadConfig(GateParams, data="z_lim: 5e0\nc1: 1.0e-2").c1 == 0.01


def test_help_names_each_tour_length_and_the_default_job(capsys):
    from rehab_drake.diagrams.showcase import SHOWCASES

    with pytest.raises(SystemExit):
        main(["show", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name, tour in SHOWCASES.items():
        assert f"{name} ({tour.length:g} s)" in text
    with pytest.raises(SystemExit):
        main(["--help"])
    assert f"the default job: {DEFAULT_EXPERIMENT}" in " ".join(capsys.readouterr().out.split())


def test_the_tone_model_is_refused_for_a_sweep_without_leg_patients(capsys, tmp_path):
    """--tone-model sets the knee's leg patients only: for another experiment it is an error
    naming what that sweep draws, not an option silently ignored."""
    out = ["--out", str(tmp_path), "--workers", "0", "--quiet"]
    _one_line_error(
        capsys, ["sweep", "ankle-ilc", "--tone-model", "riener_edrich", *out], "--tone-model", "foot patients"
    )
    _one_line_error(capsys, ["sweep", "hman-path", "--tone-model", "linear", *out], "human_arm patients")
    assert not any(tmp_path.iterdir())  # refused before anything ran


def test_values_with_no_sane_use_are_refused_with_one_line(capsys, tmp_path):
    """Counts and durations have upper bounds, named in the error; a directory or a YAML list
    given as the scenario says so."""
    listing = tmp_path / "list.yaml"
    listing.write_text("- a\n- b\n")
    out = ["--out", str(tmp_path)]
    knee = ["simulate", "knee-self-paced", *out]
    _one_line_error(
        capsys, [*knee, "--scenario-text", "n_demonstrations: 1000000"], "n_demonstrations", "[2, 50]"
    )
    _one_line_error(
        capsys,
        ["simulate", "ankle-ilc", *out, "--scenario-text", "dmp: {repetitions: 100000}"],
        "repetitions",
    )
    _one_line_error(capsys, [*knee, "--scenario", str(tmp_path)], "is a directory")
    _one_line_error(capsys, [*knee, "--scenario", str(listing)], "must be a mapping of fields", "list.yaml")
    _one_line_error(capsys, [*knee, "--scenario-text", "[1, 2]"], "the override text must be a mapping")


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (
            ["sweep", "knee-self-paced", "--patients", "1000000000"],
            "--patients: must be a whole number in [1, 10000]",
        ),
        (["sweep", "knee-self-paced", "--patients", "-3"], "--patients"),
        (["show", "hman", "--duration", "1e9"], "--duration: must be a number of seconds in (0, 3600]"),
        (["show", "hman", "--duration", "nan"], "--duration"),
    ],
)
def test_a_bad_count_or_duration_fails_in_milliseconds(tmp_path, argv, fragment):
    """Checked before the experiments are imported: one line, exit 2, well under 2 s."""
    import os
    import subprocess
    import sys
    import time

    start = time.monotonic()
    result = subprocess.run(
        [sys.executable, "-m", "rehab_drake.cli", *argv, "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        env=dict(os.environ, MPLBACKEND="Agg"),
        timeout=60,
    )
    assert time.monotonic() - start < 2.0
    assert result.returncode == 2 and result.stderr.count("\n") == 1 and fragment in result.stderr, (
        result.stderr
    )


def test_the_sweeps_cluster_listens_on_loopback_only(monkeypatch, tmp_path):
    """The LocalCluster a sweep starts binds its scheduler, workers and dashboard to 127.0.0.1."""
    import dask.distributed

    from rehab_drake.population import RunSweep

    seen = {}

    class Refused(Exception):
        pass

    def FakeCluster(**kwargs):
        seen.update(kwargs)
        raise Refused

    monkeypatch.setattr(dask.distributed, "LocalCluster", FakeCluster)
    with pytest.raises(Refused):
        RunSweep("synthetic-self-paced", patients=1, grid=[], seed=0, workers=2, out=tmp_path, progress=False)
    assert seen["host"] == "127.0.0.1" and seen["dashboard_address"].startswith("127.0.0.1:")


def test_the_last_out_is_the_one_checked(tmp_path, capsys):
    """As argparse takes the last ``--out``, so does the early check."""
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    argv = [
        "simulate",
        "synthetic-self-paced",
        "--out",
        str(a_file),
        "--out",
        str(tmp_path),
        "--print-scenario",
    ]
    assert main(argv) == 0 and "duration" in capsys.readouterr().out
