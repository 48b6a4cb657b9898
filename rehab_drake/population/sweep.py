"""Population sweeps on Dask: ``rehab-drake sweep EXPERIMENT --patients N --grid FIELD=a:b:n``.

A sweep is the product of N patients (``Population``: for an experiment whose scenario has
a ``leg: LegParams`` the leg patients ``Patient``, for one with a ``foot: FootParams`` the
foot patients ``FootPatient``, for an ``arm: ArmMassParams`` (ets-marse-vdc) the
``ArmMassPatient``, for a ``human: HumanArmParams`` (hman-path) the ``HumanArmPatient``,
``PatientKind``; otherwise N seeds of the same scenario) and a grid over scenario fields
(``--grid gate.z_lim=3:8:6``: 6 values from 3 to 8; ``--grid gate.c1=0.02,0.05``: a list).
Each run is one *task*, plain data only: the experiment's name, the scenario override as
YAML text and a seed (``SweepTask``). The worker loads the experiment from the registry,
builds its own diagram (Drake systems do not pickle), runs it with ``Experiment.metrics``
and returns a row of plain scalars (``RunTask``); a run that raises is returned as a row
with ``status = "failed"`` and its error, and the sweep goes on.

Engines: ``workers=0`` runs in this process (serial); ``workers=W`` starts a
``dask.distributed.LocalCluster`` of W single-threaded worker processes; ``scheduler=ADDRESS``
connects to a running Dask cluster (``dask scheduler`` and ``dask worker ADDRESS`` by hand,
or one from ``dask-jobqueue`` on SLURM). A killed worker's task is rescheduled by Dask; its
row is taken once, by key. Two commands start a local cluster by hand (the workers'
profiler off: it samples every thread each 10 ms, 10-17 % of a run)::

    .venv/bin/dask scheduler --host 127.0.0.1 --port 8786 &
    DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False \\
        .venv/bin/dask worker tcp://127.0.0.1:8786 --host 127.0.0.1 --nworkers 2 --nthreads 1 &
    rehab-drake sweep knee-self-paced --patients 8 --scheduler tcp://127.0.0.1:8786

Results under ``out``: ``metrics.parquet`` and ``metrics.csv`` (one row per run: ``key``,
the varied fields, the patient's values ``patient.*``, ``status``, ``error`` and the
metrics), written as rows arrive, and figures of the metrics against each varied field.
A rerun of the same sweep skips the runs already in the table (keyed by a hash of
experiment, scenario text and seed); ``retry_failed`` runs the failed ones again.
"""

import dataclasses as dc
import hashlib
import logging
import math
import os
import sys
import time
import traceback
import typing
from pathlib import Path

import numpy as np
import yaml

from rehab_drake.common.bounds import MAX_PATIENTS
from rehab_drake.population.patients import Population

#: The Dask setting of the workers' statistical profiler, off in the LocalCluster a sweep
#: starts; for workers started by hand, ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``.
WORKER_PROFILER = "distributed.worker.profile.enabled"

#: Columns of every sweep table before the varied fields and the metrics.
BASE_COLUMNS = ("key", "experiment", "index", "seed", "status", "error", "run_wall_s")


@dc.dataclass(frozen=True)
class GridAxis:
    """One varied scenario field: its dotted name (``gate.z_lim``) and its values."""

    field: str
    values: tuple


def ParseGrid(spec: str) -> GridAxis:
    """``FIELD=a:b:n`` (n values from a to b, n >= 1) or ``FIELD=v1,v2,...`` as a GridAxis;
    ValueError naming the spec otherwise. The field is checked against the scenario by
    ``BuildTasks``."""
    usage = "expected FIELD=a:b:n (n values from a to b) or FIELD=v1,v2,..."
    if not isinstance(spec, str) or spec.count("=") != 1:
        raise ValueError(f"bad --grid {spec!r}: {usage}")
    field, values = (part.strip() for part in spec.split("="))
    if not field or not all(p.isidentifier() for p in field.split(".")):
        raise ValueError(f"bad --grid {spec!r}: the field {field!r} is not a dotted name such as gate.z_lim")
    try:
        if ":" in values:
            parts = values.split(":")
            if len(parts) != 3:
                raise ValueError(f"{len(parts)} parts in {values!r}, a range needs a:b:n")
            a, b, n = float(parts[0]), float(parts[1]), parts[2]
            if not n.strip().isdigit() or int(n) < 1:
                raise ValueError(f"n must be a whole number >= 1, got {n!r}")
            if not (math.isfinite(a) and math.isfinite(b)):
                raise ValueError("a and b must be finite")
            grid = tuple(float(v) for v in np.linspace(a, b, int(n)))
        else:
            grid = tuple(yaml.safe_load(v) for v in values.split(","))
            if not values or any(v is None for v in grid):
                raise ValueError("empty value")
    except ValueError as e:
        raise ValueError(f"bad --grid {spec!r}: {e}; {usage}") from None
    return GridAxis(field, grid)


@dc.dataclass(frozen=True)
class SweepTask:
    """One run, plain data only: what crosses the wire to a worker. With ``results_dir``
    the worker saves the run's Results as ``<results_dir>/<key>.npz`` (a folder every
    worker can write: on a cluster, a shared file system) and the row carries its path."""

    key: str
    experiment: str
    text: str
    seed: int
    index: int
    fields: dict
    results_dir: str = ""  #: where to save the run's Results as <key>.npz ("": not saved)


def _nested(field: str, value) -> dict:
    out = value
    for part in reversed(field.split(".")):
        out = {part: out}
    return out


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def TaskSeed(population_seed: int, index: int) -> int:
    """The seed of patient ``index``'s runs (the scenario's ``random_seed``, if it has one)."""
    return int(np.random.default_rng([population_seed, index, 0x5EED]).integers(0, 2**31 - 1))


def TaskKey(experiment: str, text: str, seed: int) -> str:
    """The run's identity: a hash of experiment, scenario text and seed."""
    return hashlib.sha256(f"{experiment}\n{seed}\n{text}".encode()).hexdigest()[:20]


def PatientKind(scenario) -> typing.Optional[str]:
    """Which patients a sweep of ``scenario`` draws: ``"leg"`` for a scenario with a
    ``leg: LegParams`` (``Population.Patient``: the knee experiment), ``"foot"`` for one
    with a ``foot: FootParams`` (``Population.FootPatient``: the ankle experiments),
    ``"arm_mass"`` for one with an ``arm: ArmMassParams`` (``Population.ArmMassPatient``:
    ets-marse-vdc), ``"human_arm"`` for one with a ``human: HumanArmParams``
    (``Population.HumanArmPatient``: hman-path), None otherwise (N seeds of the same
    scenario)."""
    from rehab_drake.diagrams.hman_path.scenario import HumanArmParams
    from rehab_drake.limbs.arm_mass import ArmMassParams
    from rehab_drake.limbs.foot.params import FootParams
    from rehab_drake.limbs.leg.params import LegParams

    if isinstance(getattr(scenario, "leg", None), LegParams):
        return "leg"
    if isinstance(getattr(scenario, "foot", None), FootParams):
        return "foot"
    if isinstance(getattr(scenario, "arm", None), ArmMassParams):
        return "arm_mass"
    if isinstance(getattr(scenario, "human", None), HumanArmParams):
        return "human_arm"
    return None


#: The draw of each patient kind (``PatientKind``): ``draw(population, index) -> patient``.
PATIENT_DRAWS = {
    "leg": Population.Patient,
    "foot": Population.FootPatient,
    "arm_mass": Population.ArmMassPatient,
    "human_arm": Population.HumanArmPatient,
}


def BuildTasks(
    experiment_name: str,
    patients: int,
    grid: typing.Sequence[GridAxis] = (),
    seed: int = 0,
    base: typing.Optional[str] = None,
    population: typing.Optional[Population] = None,
) -> typing.List[SweepTask]:
    """The runs of a sweep: every patient 0..patients-1 at every grid point, in order.

    ``base`` is YAML text applied first (``--scenario-text``); a patient's override, then
    the grid point's, go over it. Each task's scenario is loaded here once, so an unknown
    field or a value out of range raises ValueError naming it before anything runs."""
    from rehab_drake.diagrams.registry import GetExperiment

    experiment = GetExperiment(experiment_name)
    if not 1 <= patients <= MAX_PATIENTS:
        raise ValueError(f"--patients must be in [1, {MAX_PATIENTS}], got {patients}")
    base_dict = yaml.safe_load(base) if base else {}
    if base_dict is not None and not isinstance(base_dict, dict):
        raise ValueError(f"the base scenario text must be a YAML mapping, got {base!r}")
    default = experiment.load_scenario(data=base)
    kind = PatientKind(default)
    population = population or Population(seed=seed)
    fields = [axis.field for axis in grid]
    if len(set(fields)) != len(fields):
        raise ValueError(f"a --grid field appears twice: {', '.join(fields)}")
    points = [()]
    for axis in grid:
        points = [p + (v,) for p in points for v in axis.values]
    tasks = []
    for index in range(patients):
        patient_fields, override = {}, dict(base_dict or {})
        if kind is not None:
            patient = PATIENT_DRAWS[kind](population, index)
            patient_fields = patient.Fields()
            override = _merge(override, patient.Override())
        task_seed = TaskSeed(population.seed, index)
        for point in points:
            data = override
            for field, value in zip(fields, point, strict=True):
                data = _merge(data, _nested(field, value))
            text = yaml.safe_dump(data, sort_keys=True) if data else ""
            try:
                scenario = experiment.load_scenario(data=text or None)
            except ValueError as e:
                raise ValueError(f"sweep of {experiment_name}: {e}") from None
            for field in fields:  # the field is the scenario's (not silently ignored)
                _check_field(scenario, field)
            key = TaskKey(experiment_name, text, task_seed)
            row = dict(patient_fields)
            row.update(dict(zip(fields, point, strict=True)))
            tasks.append(SweepTask(key, experiment_name, text, task_seed, index, row))
    return tasks


def _check_field(scenario, field: str) -> None:
    value = scenario
    for part in field.split("."):
        if not dc.is_dataclass(value) and not hasattr(value, "__dict__"):
            raise ValueError(f"--grid field {field!r}: {part!r} is not a section of the scenario")
        if not hasattr(value, part):
            raise ValueError(f"--grid field {field!r} is not a field of the scenario")
        value = getattr(value, part)


def TaskScenario(task: SweepTask, experiment=None):
    """The scenario a task runs: its experiment's, with the task's text over it and the
    task's seed as ``random_seed`` (if the scenario has one). ``experiment`` defaults to
    the registered one of ``task.experiment``."""
    if experiment is None:
        from rehab_drake.diagrams.registry import GetExperiment

        experiment = GetExperiment(task.experiment)
    scenario = experiment.load_scenario(data=task.text or None)
    if hasattr(scenario, "random_seed"):
        scenario = dc.replace(scenario, random_seed=int(task.seed))
    return scenario


def _plain(value):
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    raise TypeError(f"a metric must be a plain scalar (float, int, bool), got {type(value).__name__}")


def RunTask(task: SweepTask) -> dict:
    """Runs one task (on a worker or here): a row with the task's fields, ``status`` "ok"
    and the metrics (and ``results_path``, the saved Results, when the task asks for them),
    or "failed" with the error (the last traceback line and its origin)."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    from rehab_drake.diagrams.registry import GetExperiment
    from rehab_drake.population.experiment_metrics import MetricsOf

    row = dict(
        key=task.key, experiment=task.experiment, index=task.index, seed=task.seed, status="ok", error=""
    )
    row.update(task.fields)
    start = time.perf_counter()
    try:
        experiment = GetExperiment(task.experiment)
        if task.results_dir:
            path = Path(task.results_dir) / f"{task.key}.npz"
            metrics = MetricsOf(experiment)(TaskScenario(task, experiment), results_path=path)
            row["results_path"] = str(path)
        else:
            metrics = MetricsOf(experiment)(TaskScenario(task, experiment))
        row.update({name: _plain(v) for name, v in metrics.items()})
    except Exception as e:  # recorded, never lost: the sweep goes on
        where = traceback.extract_tb(e.__traceback__)[-1]
        row.update(
            status="failed",
            error=f"{type(e).__name__}: {e} (at {Path(where.filename).name}:{where.lineno})",
        )
    row["run_wall_s"] = time.perf_counter() - start
    return row


class SweepProgress:
    """Runs done and failed and the estimated time left, on stderr: one bar redrawn in
    place on a terminal, a line per tenth of the runs otherwise."""

    def __init__(self, total: int, enabled: bool = True, stream=None):
        self.total, self.enabled = total, enabled
        self.stream = stream or sys.stderr
        self.tty = enabled and self.stream.isatty()
        self.start = time.perf_counter()
        self.done = self.failed = 0
        self._reported = -1

    def text(self) -> str:
        elapsed = time.perf_counter() - self.start
        finished = self.done + self.failed
        left = elapsed / finished * (self.total - finished) if finished else float("nan")
        eta = f"{left / 60:.1f} min left" if math.isfinite(left) else "time left unknown"
        bar = "#" * int(30 * finished / max(self.total, 1))
        return f"  sweep [{bar:<30s}] {finished}/{self.total}: {self.done} done, {self.failed} failed, {eta}"

    def update(self, ok: bool) -> None:
        self.done += bool(ok)
        self.failed += not ok
        if not self.enabled:
            return
        finished = self.done + self.failed
        if self.tty:
            self.stream.write("\r" + self.text() + ("\n" if finished == self.total else ""))
        else:
            tenth = int(10 * finished / max(self.total, 1))
            if tenth > self._reported:
                self._reported = tenth
                self.stream.write(self.text() + "\n")
        self.stream.flush()


@dc.dataclass
class SweepResult:
    """What ``RunSweep`` did: the whole table (pandas DataFrame), the files written, and
    how many runs it ran, skipped (already in the table) and how many failed."""

    table: object
    files: list
    ran: int
    skipped: int
    failed: int
    wall: float
    varied: list


def _order(table, varied):
    return table.sort_values(["index", *varied], kind="stable").reset_index(drop=True)


def _save(rows, out: Path, varied):
    import pandas as pd

    table = _order(pd.DataFrame(rows), varied)
    first = [c for c in BASE_COLUMNS if c in table.columns]
    middle = [c for c in varied if c in table.columns] + sorted(
        c for c in table.columns if c.startswith("patient.")
    )
    rest = [c for c in table.columns if c not in first and c not in middle]
    table = table[first + middle + rest]
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / "metrics.parquet.tmp"
    table.to_parquet(tmp, index=False)
    tmp.replace(out / "metrics.parquet")
    table.to_csv(out / "metrics.csv", index=False)
    return table


def LoadSweepTable(out):
    """The table of a sweep folder (``metrics.parquet``), or None."""
    import pandas as pd

    path = Path(out) / "metrics.parquet"
    return pd.read_parquet(path) if path.exists() else None


def RunSweep(
    experiment: str,
    patients: int = 1,
    grid: typing.Sequence = (),
    seed: int = 0,
    workers: int = 2,
    scheduler: typing.Optional[str] = None,
    out="out/sweep",
    progress: bool = True,
    base: typing.Optional[str] = None,
    retry_failed: bool = False,
    figures: bool = True,
    population: typing.Optional[Population] = None,
    save_results: bool = False,
) -> SweepResult:
    """Runs a sweep (module docstring) and writes its table and figures under ``out``.

    ``grid`` holds GridAxis or their ``FIELD=a:b:n`` text. ``workers=0`` runs serially in
    this process; ``scheduler`` (an address) uses a running cluster instead of a
    LocalCluster of ``workers`` processes. ``save_results`` saves each run's Results as
    ``out/runs/<key>.npz`` (the table's ``results_path``); a run already in the table
    without its file runs again."""
    from rehab_drake.diagrams.registry import GetExperiment
    from rehab_drake.population.experiment_metrics import MetricsOf

    start = time.perf_counter()
    MetricsOf(GetExperiment(experiment))  # raises for an experiment without metrics
    grid = [ParseGrid(g) if isinstance(g, str) else g for g in grid]
    varied = [axis.field for axis in grid]
    if workers < 0:
        raise ValueError(f"--workers must be >= 0, got {workers}")
    out = Path(out)
    tasks = BuildTasks(experiment, patients, grid, seed, base, population)
    if save_results:
        runs = str((out / "runs").resolve())
        tasks = [dc.replace(t, results_dir=runs) for t in tasks]
    old = LoadSweepTable(out)
    rows = {} if old is None else {row["key"]: row for row in old.to_dict("records")}

    def needed(task):
        row = rows.get(task.key)
        if row is None or (retry_failed and row.get("status") != "ok"):
            return True
        saved = row.get("results_path")
        return (
            bool(task.results_dir)
            and row.get("status") == "ok"
            and not (isinstance(saved, str) and Path(saved).exists())
        )

    todo = [t for t in tasks if needed(t)]
    for task in todo:  # a retried run's old row gives way to the new one
        rows.pop(task.key, None)
    skipped = len(tasks) - len(todo)
    bar = SweepProgress(len(todo), progress and bool(todo))
    failed = 0
    last_save = time.perf_counter()

    def take(row):
        nonlocal failed, last_save
        if row["key"] in rows and rows[row["key"]].get("status") == "ok":
            return  # a rescheduled task that finished twice counts once
        rows[row["key"]] = row
        failed += row["status"] != "ok"
        bar.update(row["status"] == "ok")
        if time.perf_counter() - last_save > 10.0:
            _save(list(rows.values()), out, varied)
            last_save = time.perf_counter()

    if todo and workers == 0 and scheduler is None:
        for task in todo:
            take(RunTask(task))
    elif todo:
        import dask
        from dask.distributed import Client, LocalCluster, as_completed

        cluster = None
        if scheduler is None:
            # the workers' statistical profiler samples every thread each 10 ms: 10-17 % of
            # a knee run's time (measured), so it is off in the cluster started here
            with dask.config.set({WORKER_PROFILER: False}):
                # on loopback only: the scheduler, the workers and the dashboard listen on
                # 127.0.0.1 (anyone who reaches a Dask scheduler's port can run code as you)
                cluster = LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address="127.0.0.1:0",
                    silence_logs=logging.ERROR,
                )
        try:
            try:
                client = Client(scheduler or cluster, timeout="30s")
            except (OSError, ValueError, TypeError) as e:
                raise ValueError(f"cannot connect to the Dask scheduler {scheduler!r}: {e}") from None
            with client:
                # each finished run is released once its row is stored: a worker lost later
                # makes the scheduler redo only the runs that had not finished, not the
                # results it held
                running = as_completed(
                    client.submit(RunTask, t, key=f"run-{t.key}", pure=False) for t in todo
                )
                for future in running:
                    take(future.result())
                    future.release()
        finally:
            if cluster is not None:
                cluster.close()
    table = _save(list(rows.values()), out, varied) if rows else None
    files = [out / "metrics.parquet", out / "metrics.csv"] if rows else []
    if figures and table is not None:
        from rehab_drake.population.figures import WriteSweepFigures

        files += WriteSweepFigures(table, varied, out)
    return SweepResult(table, files, len(todo), skipped, failed, time.perf_counter() - start, varied)


def FormatSweepSummary(result: SweepResult) -> str:
    """A few lines: runs, failures (with their first errors), speed, files."""
    t = result.table
    n = 0 if t is None else len(t)
    lines = [
        f"rehab_drake sweep: {n} runs in the table ({result.ran} run now, {result.skipped} "
        f"already there), {result.failed} failed now; {result.wall:.1f} s wall"
        + (f", {60 * result.ran / result.wall:.1f} runs/min" if result.ran else "")
    ]
    if t is not None:
        bad = t[t.status != "ok"]
        for _, row in bad.head(5).iterrows():
            error = row["error"] if len(row["error"]) < 200 else row["error"][:197] + "..."
            lines.append(f"  failed: run {row['key']} (patient {row['index']}): {error}")
        from rehab_drake.population.figures import GateStudySummary

        lines += GateStudySummary(t, result.varied)
    for f in result.files:
        lines.append(f"  wrote {f}")
    return "\n".join(lines)
