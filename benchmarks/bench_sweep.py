"""Throughput of the population sweeps (issue 13): runs per minute on 1 and 2 Dask
workers, and the sweep machinery's cost per run against a bare run.

    .venv/bin/python benchmarks/bench_sweep.py [--patients N] [--stage3 S]

The runs are knee-self-paced ones (3 demonstrations, ``--stage3`` s of stage 3, each
patient of ``Population(seed=0)`` its own leg). Measured, in one process, one after the
other:

- "bare": each task's scenario run in this process by ``Experiment.metrics``, nothing
  else (no task, no Dask, no table): the floor;
- "serial": ``RunSweep(workers=0)``: the tasks, their rows, the table written, in this
  process;
- "1 worker" and "2 workers": ``RunSweep`` on a fresh ``LocalCluster`` of 1 or 2
  single-threaded worker processes, cluster start-up included, and the start-up alone
  (a cluster started and closed with a trivial task) so the per-run cost can be told
  from the fixed one.

Targets (issue 13): 2 workers at least 1.7x the runs per minute of 1, and the machinery's
per-run overhead under 10 % of a bare run: the sweep's wall time outside its runs (each
row's ``run_wall_s`` times the run inside the task), cluster start-up apart. The runs inside
the sweep against the bare ones, and the whole wall time against the bare loop, are printed
too; those compare two sets of runs that differ by several per cent between repeats. The
figures are wall times: a sweep is about wall time, and the machine should be otherwise
idle (2 cores here; 2 workers use both).
"""

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from rehab_drake.diagrams.registry import GetExperiment, RunMetrics
from rehab_drake.population import BuildTasks, RunSweep, TaskScenario

EXPERIMENT = "knee-self-paced"
TARGET_SPEEDUP = 1.7
TARGET_OVERHEAD = 0.10


def _ClusterStartup(workers: int) -> float:
    """Wall time to start a LocalCluster of ``workers``, run one trivial task on each
    worker (the workers' imports of the package included), and close it."""
    import logging

    from dask.distributed import Client, LocalCluster

    start = time.perf_counter()
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    )
    with Client(cluster) as client:
        client.run(lambda: __import__("rehab_drake.diagrams.knee_self_paced"))
    cluster.close()
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--patients", type=int, default=8, help="runs per sweep (default 8)")
    parser.add_argument("--stage3", type=float, default=20.0, help="s of stage 3 per run (default 20)")
    args = parser.parse_args(argv)
    base = f"n_demonstrations: 3\nstage3_duration: {args.stage3}\n"
    tasks = BuildTasks(EXPERIMENT, args.patients, seed=0, base=base)
    experiment = GetExperiment(EXPERIMENT)
    n = len(tasks)

    start = time.perf_counter()
    for task in tasks:
        RunMetrics(experiment, TaskScenario(task, experiment))
    bare = time.perf_counter() - start

    walls, inside, failed = {}, {}, 0
    folder = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    try:
        for label, workers in (("serial", 0), ("1 worker", 1), ("2 workers", 2)):
            result = RunSweep(
                EXPERIMENT,
                patients=args.patients,
                seed=0,
                workers=workers,
                out=folder / label.replace(" ", "_"),
                progress=False,
                base=base,
                figures=False,
            )
            walls[label] = result.wall
            inside[label] = float(result.table.run_wall_s.sum())
            failed += result.failed
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    startup = {1: _ClusterStartup(1), 2: _ClusterStartup(2)}

    per_run = bare / n
    print(f"sweep throughput, {n} knee runs (3 demonstrations, {args.stage3:g} s of stage 3 each), wall s")
    print(
        f"  bare runs in this process   {bare:7.1f} s  {60 * n / bare:5.2f} runs/min  ({per_run:.2f} s a run)"
    )
    for label in walls:
        wall = walls[label]
        line = f"  {label:<27s} {wall:7.1f} s  {60 * n / wall:5.2f} runs/min"
        if label != "serial":
            k = 1 if label == "1 worker" else 2
            steady_rate = 60 * n / (wall - startup[k])
            line += f"  (cluster start-up {startup[k]:.1f} s; without it {steady_rate:.2f} runs/min)"
        print(line)
    serial_overhead = walls["serial"] / bare - 1.0
    worker_overhead = (walls["1 worker"] - startup[1]) / bare - 1.0
    # the machinery alone: the sweep's wall time outside its runs (each row's run_wall_s is
    # the run inside RunTask), per run, against a bare run; steadier than the difference of
    # two sets of runs, which vary by several per cent from one run to the next
    outside = {
        k: (walls[k] - inside[k] - (startup[1] if k == "1 worker" else 0.0)) / n
        for k in ("serial", "1 worker")
    }
    print(
        "  runs inside the sweep against bare: "
        + ", ".join(f"{k} {inside[k] / bare - 1.0:+.1%}" for k in ("serial", "1 worker"))
        + " (the run itself, on this machine's noise)"
    )
    speedup = walls["1 worker"] / walls["2 workers"]
    steady = (walls["1 worker"] - startup[1]) / (walls["2 workers"] - startup[2])
    verdict = "meets" if speedup >= TARGET_SPEEDUP else "MISSES"
    print(
        f"  2 workers against 1: {speedup:.2f}x ({steady:.2f}x without start-up; "
        f"{verdict} the {TARGET_SPEEDUP}x target)"
    )
    machinery = max(outside.values()) / per_run
    verdict = "meets" if machinery < TARGET_OVERHEAD else "MISSES"
    print(
        f"  machinery per run (the sweep's wall time outside its runs): {outside['serial']:.3f} s serial, "
        f"{outside['1 worker']:.3f} s on a worker (start-up apart): {machinery:+.1%} of a bare run "
        f"({verdict} the {TARGET_OVERHEAD:.0%} target)"
    )
    print(
        f"  wall against bare, everything in: {serial_overhead:+.1%} serial, {worker_overhead:+.1%} "
        "on a worker (start-up apart)"
    )
    per_core = 3600.0 / ((walls["1 worker"] - startup[1]) / n)
    print(
        f"  one worker core does {per_core:.0f} runs/hour of these; N cores about N x {per_core:.0f} x "
        f"{steady / 2:.2f} (the 2-worker efficiency here), plus {startup[2]:.0f} s of start-up per sweep"
    )
    if failed:
        print(f"  ({failed} runs failed: see the sweep's table)")
    return dict(bare=bare, walls=walls, startup=startup, speedup=speedup, overhead=machinery)


if __name__ == "__main__":
    main()
