"""Virtual-patient populations and sweeps on Dask (``rehab-drake sweep``).

``patients``: a seeded ``Population`` of plain, serialisable patient descriptions (scenario
overrides: ``Patient`` of the knee experiment's leg, ``FootPatient`` of the ankle
experiments' foot, ``ArmMassPatient`` of ets-marse-vdc's arm, ``HumanArmPatient`` of
hman-path's user), reproducible from (population seed, index); ``sweep``: the runs of a
sweep as plain tasks (scenario text and a seed), run serially, on a ``dask.distributed``
LocalCluster or on an existing scheduler, into ``metrics.parquet`` / ``metrics.csv`` and
figures (``figures``); ``experiment_metrics``: per-run metrics of experiments that do not
register their own.
"""

from rehab_drake.population.patients import ArmMassPatient, FootPatient, HumanArmPatient, Patient, Population
from rehab_drake.population.sweep import (
    BuildTasks,
    FormatSweepSummary,
    GridAxis,
    LoadSweepTable,
    ParseGrid,
    PatientKind,
    RunSweep,
    RunTask,
    SweepProgress,
    SweepResult,
    SweepTask,
    TaskKey,
    TaskScenario,
)

__all__ = [
    "ArmMassPatient",
    "BuildTasks",
    "FootPatient",
    "FormatSweepSummary",
    "GridAxis",
    "HumanArmPatient",
    "LoadSweepTable",
    "ParseGrid",
    "Patient",
    "PatientKind",
    "Population",
    "RunSweep",
    "RunTask",
    "SweepProgress",
    "SweepResult",
    "SweepTask",
    "TaskKey",
    "TaskScenario",
]
