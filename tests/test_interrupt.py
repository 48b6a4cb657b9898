"""Every experiment's run survives an interrupt (``registry.RunToFiles``): a real
``rehab-drake simulate`` process, killed with SIGINT or SIGTERM once its simulation is
under way, saves what it logged as ``results[_tag].partial.npz`` beside an earlier complete
result (never over it), says where, and exits 128 + the signal; a bad ``--out`` fails
before any simulation.

The child is started by Python (not a shell's background job, which would ignore SIGINT)
and killed by its pid; the test waits for the run's first progress line ("under way"),
so the signal arrives mid-simulation, not while Python imports."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rehab_drake.common.results import Results

#: Each experiment, a scenario that runs long enough to be interrupted, the signal sent
#: (SIGINT and SIGTERM alternate over the experiments) and the files its results go to
#: under --out.
RUNS = [
    ("knee-self-paced", "stage3_duration: 600.0", signal.SIGINT, "knee_self_paced/results"),
    ("ankle-ilc", "dmp: {repetitions: 40}", signal.SIGTERM, "ankle_ilc/results"),
    ("ankle-self-paced", "stage3_duration: 600.0", signal.SIGINT, "ankle_self_paced/results"),
    ("ets-marse-vdc", "experiment: comparison", signal.SIGTERM, "ets_marse/results_comparison"),
    ("hman-path", "cycles: 400", signal.SIGINT, "hman_path/results_assistive_adaptive"),
    ("synthetic-self-paced", "duration: 3000.0", signal.SIGTERM, "synthetic_self_paced/results"),
]


def _Start(experiment, text, out):
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
    command = [sys.executable, "-m", "rehab_drake.cli", "simulate", experiment, "--out", str(out)]
    command += ["--no-record", "--scenario-text", text]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _WaitUnderWay(process, timeout=120.0):
    """Reads the child's stderr until its first progress line; returns what it read."""
    seen, start = [], time.monotonic()
    while time.monotonic() - start < timeout:
        line = process.stderr.readline()
        if not line:
            break
        seen.append(line)
        if "under way" in line:
            return seen
    process.kill()
    raise AssertionError(f"the run never reported progress: {''.join(seen)}")


@pytest.mark.parametrize(("experiment", "text", "signum", "stem"), RUNS, ids=lambda v: getattr(v, "name", v))
def test_an_interrupted_run_saves_its_partial_results_beside_the_complete_ones(
    tmp_path, experiment, text, signum, stem
):
    complete, partial = tmp_path / f"{stem}.npz", tmp_path / f"{stem}.partial.npz"
    earlier = Results({"time": np.arange(3.0)}, meta={"earlier": True}).save(complete)
    before = earlier.read_bytes()
    process = _Start(experiment, text, tmp_path)
    _WaitUnderWay(process)
    time.sleep(1.0)  # well inside the simulation
    process.send_signal(signum)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 128 + signum, err
    assert f"partial results in {partial}" in err
    assert complete.read_bytes() == before  # the earlier complete result is untouched
    r = Results.load(partial)
    assert r.incomplete and r.meta["error"].split(":")[0] in ("KeyboardInterrupt", "Terminated")
    times = [v for k, v in r.items() if k == "time" or k.endswith("time")]
    assert any(len(t) > 10 for t in times), sorted(r)  # logged samples, not an empty file


def test_a_complete_run_removes_an_earlier_partial_result(tmp_path):
    folder = tmp_path / "synthetic_self_paced"
    stale = Results({"time": np.arange(2.0)}, meta={"incomplete": True}).save(folder / "results.partial.npz")
    process = _Start("synthetic-self-paced", "duration: 2.0", tmp_path)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 0, err
    assert not stale.exists() and not Results.load(folder / "results.npz").incomplete


@pytest.mark.parametrize("command", ["simulate", "faults", "sweep"])
def test_a_bad_out_fails_in_one_line_before_any_simulation(tmp_path, command):
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    start = time.monotonic()
    result = subprocess.run(
        [sys.executable, "-m", "rehab_drake.cli", command, "ankle-self-paced", "--out", str(a_file)],
        capture_output=True,
        text=True,
        env=dict(os.environ, MPLBACKEND="Agg"),
        timeout=60,
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1
    assert result.stderr.startswith("rehab-drake: error: --out must be a folder")
    assert time.monotonic() - start < 2.0  # checked before the experiments are even imported
    assert Path(a_file).read_text() == "not a folder"


def test_a_second_interrupt_waits_for_the_partial_results_to_be_saved(tmp_path):
    """Ctrl-C twice in quick succession (an impatient user): the second one, whether it
    comes while the logs are collected and saved (then it is noted and waits) or after,
    neither cuts the save short nor kills the process on its way out."""
    process = _Start("ankle-ilc", "dmp: {repetitions: 40}", tmp_path)
    _WaitUnderWay(process)
    time.sleep(3.0)  # a few thousand samples: their collection (the pose of each) takes a while
    process.send_signal(signal.SIGINT)
    time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert err.strip().endswith("results.partial.npz"), err
    r = Results.load(tmp_path / "ankle_ilc" / "results.partial.npz")
    assert r.incomplete and len(r["time"]) > 10


def test_an_interrupted_fault_matrix_keeps_its_finished_rows(tmp_path):
    """``rehab-drake faults`` writes each finished row to ``<experiment>.partial.json`` as it
    comes: Ctrl-C after two rows leaves them, and says where."""
    import json

    env = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
    command = [sys.executable, "-m", "rehab_drake.cli", "faults", "hman-path", "--out", str(tmp_path)]
    process = subprocess.Popen(
        [*command, "--scenario-text", "cycles: 4"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    finished = 0
    while finished < 2:
        line = process.stderr.readline()
        assert line, "the matrix ended before two rows"
        finished += line.strip().startswith("done:")
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    partial = tmp_path / "faults" / "hman-path.partial.json"
    assert process.returncode == 130 and f"partial results in {partial}" in err, err
    rows = json.loads(partial.read_text())
    assert (
        len(rows) >= 2
        and rows[0]["fault"] == "none"
        and not (tmp_path / "faults" / "hman-path.json").exists()
    )
