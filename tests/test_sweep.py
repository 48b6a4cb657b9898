"""Population sweeps of the knee experiment: serial and on a LocalCluster of 2 processes,
failures recorded, reruns skipped, the table and figures written, bad input named; of the
ankle experiments, whose patients are feet; and of the arm experiments, ets-marse-vdc (the
arm's mass) and hman-path (the user's arm)."""

import dataclasses

import pandas as pd
import pytest

from rehab_drake.cli import main
from rehab_drake.population import (
    BuildTasks,
    ParseGrid,
    PatientKind,
    Population,
    RunSweep,
    RunTask,
    TaskScenario,
)

#: A short knee run (about 2.5 s): 2 demonstrations of an 8 s path, the check, 3 s of stage 3.
SHORT = (
    "n_demonstrations: 2\nstage3_duration: 3.0\nn_basis: 400\npath: {duration: 8.0, hold: 0.5, ramp: 1.0}\n"
)
#: n_components = 5000 loads (>= 1) but the GMR fit raises: more Gaussians than samples.
GRID = ["n_components=8,5000"]
VOLATILE = ["run_wall_s", "wall_s"]


def test_grid_specs_parse_and_bad_ones_are_named():
    axis = ParseGrid("gate.z_lim=3:8:6")
    assert axis.field == "gate.z_lim" and axis.values == (3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
    assert ParseGrid("gate.c1=0.02,0.05").values == (0.02, 0.05)
    for bad in ("gate.z_lim=3:8", "gate.z_lim", "gate.z_lim=3:8:0", "gate.z_lim=a:8:2", "=1:2:2"):
        with pytest.raises(ValueError, match="bad --grid"):
            ParseGrid(bad)
    with pytest.raises(ValueError, match="gate.zlim"):
        BuildTasks("knee-self-paced", 1, [ParseGrid("gate.zlim=3:8:2")])


def test_tasks_are_plain_text_and_a_seed():
    tasks = BuildTasks("knee-self-paced", 2, [ParseGrid("gate.z_lim=4:6:3")], seed=5, base=SHORT)
    assert len(tasks) == 6 and len({t.key for t in tasks}) == 6
    assert all(isinstance(t.text, str) and isinstance(t.seed, int) for t in tasks)
    assert "z_lim: 6.0" in tasks[2].text and "patient_seed" in tasks[2].text
    again = BuildTasks("knee-self-paced", 2, [ParseGrid("gate.z_lim=4:6:3")], seed=5, base=SHORT)
    assert [t.key for t in again] == [t.key for t in tasks]


def test_a_run_that_raises_is_a_failed_row():
    task = BuildTasks("knee-self-paced", 1, [ParseGrid("n_components=5000")], base=SHORT)[0]
    row = RunTask(task)
    assert row["status"] == "failed" and "n_components" in row["error"] and row["key"] == task.key


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    serial_out = tmp_path_factory.mktemp("serial")
    cluster_out = tmp_path_factory.mktemp("cluster")
    common = dict(patients=4, grid=GRID, seed=1, base=SHORT, progress=False)
    serial = RunSweep("knee-self-paced", workers=0, out=serial_out, figures=False, **common)
    cluster = RunSweep("knee-self-paced", workers=2, out=cluster_out, **common)
    return serial, cluster, cluster_out, common


def test_serial_and_a_local_cluster_of_two_give_the_same_table(sweeps):
    serial, cluster, _, _ = sweeps
    a, b = (s.table.drop(columns=VOLATILE) for s in (serial, cluster))
    assert len(a) == 8 and list(a.columns) == list(b.columns)
    pd.testing.assert_frame_equal(a, b)


def test_failures_are_recorded_and_the_others_complete(sweeps):
    _, cluster, out, _ = sweeps
    table = pd.read_parquet(out / "metrics.parquet")
    assert len(table) == 8 and table.key.is_unique
    failed = table[table.status == "failed"]
    assert len(failed) == 4 and set(failed.n_components) == {5000}
    assert failed.error.str.contains("n_components").all()
    ok = table[table.status == "ok"]
    assert len(ok) == 4 and (ok.check_reversals >= 0).all() and ok.peak_z.notna().all()
    assert cluster.failed == 4 and cluster.ran == 8
    csv = pd.read_csv(out / "metrics.csv")
    assert len(csv) == 8 and {"patient.height", "n_components", "reversals"} <= set(csv.columns)
    for name in ("metrics_vs_n_components.png", "gate_study.png"):
        assert (out / name).stat().st_size > 10_000


def test_a_rerun_does_no_work_and_retry_runs_only_the_failed(sweeps):
    _, _, out, common = sweeps
    again = RunSweep("knee-self-paced", workers=0, out=out, figures=False, **common)
    assert again.ran == 0 and again.skipped == 8 and len(again.table) == 8
    retried = RunSweep(
        "knee-self-paced", workers=0, out=out, figures=False, retry_failed=True, **{**common, "patients": 1}
    )
    assert retried.ran == 1 and retried.failed == 1 and len(retried.table) == 8


def test_the_command_line_names_a_bad_grid_and_a_bad_engine(capsys):
    assert main(["sweep", "knee-self-paced", "--grid", "gate.z_lim=3:8"]) == 2
    err = capsys.readouterr().err
    assert "bad --grid 'gate.z_lim=3:8'" in err and err.count("\n") == 1
    assert main(["sweep", "knee-self-paced", "--grid", "gate.zlim=3:8:2", "--workers", "0"]) == 2
    assert "unknown field gate.zlim (did you mean gate.z_lim?)" in capsys.readouterr().err
    assert main(["sweep", "knee-self-paced", "--workers", "2", "--scheduler", "tcp://x:1"]) == 2
    assert "not allowed with" in capsys.readouterr().err


def test_a_killed_workers_task_is_retried_and_counted_once(tmp_path):
    """A worker process killed (SIGKILL) while it runs a task: Dask's nanny restarts it,
    the scheduler reschedules the task, and the table holds every run once, all ok."""
    import os
    import signal
    import threading
    import time

    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    killed = {}
    try:
        with Client(cluster) as client:
            pids = client.run(os.getpid)

            def kill_one_mid_task():
                deadline = time.monotonic() + 120.0
                while time.monotonic() < deadline and not killed:
                    busy = [w for w, keys in client.processing().items() if keys and w in pids]
                    if busy:
                        time.sleep(0.5)  # inside the run, not at its start
                        keys = client.processing().get(busy[0])
                        if keys:
                            killed.update(address=busy[0], pid=pids[busy[0]], keys=keys)
                            os.kill(pids[busy[0]], signal.SIGKILL)
                            return
                    time.sleep(0.05)

            killer = threading.Thread(target=kill_one_mid_task, daemon=True)
            killer.start()
            result = RunSweep(
                "knee-self-paced",
                patients=4,
                seed=1,
                base=SHORT,
                scheduler=cluster.scheduler_address,
                out=tmp_path,
                progress=False,
                figures=False,
            )
            killer.join(timeout=5.0)
            after = client.run(os.getpid)
    finally:
        cluster.close()
    assert killed, "no worker was busy to kill"
    assert killed["pid"] not in after.values()  # the worker really died (and was replaced)
    table = result.table
    assert result.ran == 4 and result.failed == 0 and len(table) == 4 and table.key.is_unique
    assert (table.status == "ok").all()
    # the task that was running on the killed worker is in the table, once
    assert any(k in {f"run-{key}" for key in table.key} for k in killed["keys"])


def test_results_are_saved_when_asked_and_a_missing_file_reruns_its_run(tmp_path):
    from rehab_drake.common.results import Results

    common = dict(patients=2, seed=3, base=SHORT, workers=0, out=tmp_path, progress=False, figures=False)
    first = RunSweep("knee-self-paced", save_results=True, **common)
    table = first.table
    assert first.ran == 2 and (table.status == "ok").all()
    paths = list(table.results_path)
    assert all(p.endswith(f"{k}.npz") for p, k in zip(paths, table.key, strict=True))
    r = Results.load(paths[0])
    assert len(r.time) > 100 and "nu" in r  # the run's own logs
    again = RunSweep("knee-self-paced", save_results=True, **common)
    assert again.ran == 0
    (tmp_path / "runs" / f"{table.key.iloc[1]}.npz").unlink()
    third = RunSweep("knee-self-paced", save_results=True, **common)
    assert third.ran == 1 and (tmp_path / "runs" / f"{table.key.iloc[1]}.npz").exists()
    assert RunSweep("knee-self-paced", **common).ran == 0  # without the option: nothing to redo


#: A short ankle-ilc run (about 3 s): one repetition of the exercise.
ANKLE_ILC_SHORT = "dmp: {repetitions: 1}\n"
#: A short ankle-self-paced run (about 4 s): 2 healthy demonstrations, 3 s of stage 3.
ANKLE_SELF_PACED_SHORT = "n_demonstrations: 2\nn_components: 8\nstage3_duration: 3.0\n"


def test_each_experiment_gets_the_patients_of_its_limb():
    from rehab_drake.diagrams.registry import Experiments

    kinds = {name: PatientKind(e.load_scenario()) for name, e in Experiments().items()}
    assert kinds["knee-self-paced"] == "leg"
    assert kinds["ankle-ilc"] == kinds["ankle-self-paced"] == "foot"
    assert kinds["ets-marse-vdc"] == "arm_mass" and kinds["hman-path"] == "human_arm"
    assert kinds["synthetic-self-paced"] is None
    plain = BuildTasks("synthetic-self-paced", 2)  # no patient: seeds of the same scenario
    assert not any(k.startswith("patient.") for k in plain[0].fields) and plain[0].text == plain[1].text
    assert plain[0].seed != plain[1].seed


def test_arm_tasks_carry_the_population_arms():
    population = Population(seed=4)
    cases = {"ets-marse-vdc": population.ArmMassPatient, "hman-path": population.HumanArmPatient}
    for experiment, draw in cases.items():
        tasks = BuildTasks(experiment, 3, population=population)
        assert len({t.key for t in tasks}) == 3 and len({t.text for t in tasks}) == 3
        for task in tasks:
            patient = draw(task.index)
            assert task.fields == patient.Fields()
            scenario = TaskScenario(task)
            if experiment == "ets-marse-vdc":
                assert (scenario.arm.body_mass, scenario.arm.scale) == (patient.mass, patient.arm_scale)
            else:
                assert scenario.human.stiffness_y == patient.stiffness_y
                assert scenario.period == pytest.approx(patient.period, abs=1e-12)


def test_ankle_tasks_carry_the_population_feet():
    population = Population(seed=4)
    tasks = BuildTasks(
        "ankle-self-paced",
        3,
        [ParseGrid("gate.z_lim=4,6")],
        base=ANKLE_SELF_PACED_SHORT,
        population=population,
    )
    assert len(tasks) == 6 and len({t.key for t in tasks}) == 6
    for task in tasks:
        patient = population.FootPatient(task.index)
        assert task.fields == {**patient.Fields(), "gate.z_lim": task.fields["gate.z_lim"]}
        scenario = TaskScenario(task)
        assert scenario.foot.body_mass == patient.mass and scenario.stage3_duration == 3.0
        assert scenario.foot.dorsiflexion_moment == patient.dorsiflexion_moment
    feet = {TaskScenario(t).foot for t in tasks}
    assert len(feet) == 3  # one foot per patient, shared by its grid points


def test_a_short_ankle_ilc_sweep_runs_distinct_feet(tmp_path):
    """Patients 0-2 of seed 0: the first injured, the others healthy (recorded draws)."""
    result = RunSweep(
        "ankle-ilc", patients=3, seed=0, base=ANKLE_ILC_SHORT, workers=0, out=tmp_path, progress=False
    )
    table = result.table
    assert result.ran == 3 and result.failed == 0 and (table.status == "ok").all()
    assert list(table["patient.injured"]) == [True, False, False]
    patient_columns = [c for c in table.columns if c.startswith("patient.") and c != "patient.index"]
    assert {"patient.mass", "patient.dorsiflexion_moment", "patient.injured_range_fraction"} <= set(
        patient_columns
    )
    assert len(table[patient_columns].drop_duplicates()) == 3
    assert table["patient.mass"].nunique() == 3 and table["patient.eversion_moment"].nunique() == 3
    assert (table.repetitions == 1).all() and table.last_peak_force_2.notna().all()
    # the feet make the runs differ: the injured ankle (dorsiflexion range 25.0 deg x 0.526)
    # resists the exercise's 0.2 rad dorsiflexion far more (measured 16.8 N m against 4.3, 3.2)
    assert table.last_peak_force_2.nunique() == 3
    assert table.last_peak_force_2.iloc[0] > 2.0 * table.last_peak_force_2.iloc[1:].max()
    assert (tmp_path / "metrics_vs_patient_injured_range_fraction.png").stat().st_size > 10_000


def test_an_ankle_self_paced_run_is_a_row_of_plain_metrics(tmp_path):
    from rehab_drake.common.results import Results

    task = BuildTasks("ankle-self-paced", 1, base=ANKLE_SELF_PACED_SHORT)[0]
    row = RunTask(dataclasses.replace(task, results_dir=str(tmp_path)))
    assert row["status"] == "ok", row["error"]
    assert row["patient.injured"] and row["patient.injured_range_fraction"] < 1.0
    for name in ("reversals", "peak_z", "check_reversals", "healthy_finished", "max_force_N", "safety_stops"):
        assert isinstance(row[name], (bool, int, float)), name
    assert row["check_reversals"] == 0 and row["healthy_finished"] and row["safety_stops"] == 0
    assert 0.0 < row["max_force_N"] < 104.0 and row["injured_peak_moment"] > 0.0
    assert len(Results.load(row["results_path"]).time) == 301  # stage 3: 0 to 3 s at 100 Hz


#: A short hman-path run (about 1 s): 3 cycles of the circle.
HMAN_SHORT = "cycles: 3\n"
#: A short ets-marse-vdc run (about 1.6 s): the first 3 s of the passive square (Fig. 10).
ETS_SHORT = "duration: 3.0\n"


def test_a_short_hman_path_sweep_runs_distinct_users(tmp_path):
    """Patients 0-2 of seed 0: each run's robot at its user's period (recorded draws: 0.974,
    1.017, 0.969 s), its user's stiffness the run's."""
    from rehab_drake.common.results import Results

    result = RunSweep(
        "hman-path", patients=3, base=HMAN_SHORT, workers=0, out=tmp_path, progress=False, save_results=True
    )
    table = result.table
    assert result.ran == 3 and result.failed == 0 and (table.status == "ok").all()
    assert list(table["patient.period"]) == [0.974, 1.017, 0.969]
    for column in ("patient.stiffness_x", "patient.stiffness_y", "patient.phase", "patient.mass"):
        assert table[column].nunique() == 3, column
    for _, row in table.iterrows():
        r = Results.load(row.results_path)
        assert r.meta["period"] == pytest.approx(row["patient.period"], abs=1e-12)
        end = 3 * row["patient.period"]  # 3 cycles at its speed, logged every 10 ms
        assert end - 0.02 < r.time[-1] <= end + 1e-9
    # the users make the runs differ (measured: K_tt 0.0030, 0.0025, 0.0028 N/m)
    assert table.K_tt.nunique() == 3 and table.normal_error.nunique() == 3
    assert (tmp_path / "metrics_vs_patient_stiffness_x.png").stat().st_size > 10_000


def test_a_short_ets_marse_vdc_sweep_runs_distinct_arms(tmp_path):
    """Patients 0-2 of seed 0 (recorded draws: 58.33 kg at scale 0.7124, 77.78 kg at 0.8527,
    66.43 kg at 1.02): each run's scenario carries its patient's arm, and the arms make the
    runs differ."""
    result = RunSweep("ets-marse-vdc", patients=3, base=ETS_SHORT, workers=0, out=tmp_path, progress=False)
    table = result.table
    assert result.ran == 3 and result.failed == 0 and (table.status == "ok").all()
    assert list(table["patient.arm_scale"]) == [0.7124, 0.8527, 1.02]
    assert list(table["patient.mass"]) == [58.33, 77.78, 66.43]
    # measured RMS error: 38.4, 41.4, 38.2 um, the heaviest person (77.78 kg) the largest
    assert table.rms_error.nunique() == 3 and table.rms_error.idxmax() == 1
    assert (table.protective_stops == 0).all()
    assert (tmp_path / "metrics_vs_patient_arm_scale.png").stat().st_size > 10_000


def test_every_experiment_is_sweepable_and_a_row_is_its_metrics_scalars():
    """The contract makes every experiment sweepable: the synthetic one (no robot, seconds)
    gives a row of plain numbers, its metrics' ``scalars()`` and the run's wall time."""
    from rehab_drake.diagrams.registry import Experiments, GetExperiment, RunMetrics
    from rehab_drake.population.experiment_metrics import SweepableExperiments

    assert SweepableExperiments() == list(Experiments())
    experiment = GetExperiment("synthetic-self-paced")
    row = RunMetrics(experiment, experiment.load_scenario(data="duration: 5.0"))
    assert set(row) == {
        "forward_passes",
        "exceedances",
        "reversals",
        "peak_z",
        "slowest_fall_s",
        "fastest_rise_s",
        "lowest_phase",
        "x_f",
        "wall_s",
    }
    assert all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in row.values())
