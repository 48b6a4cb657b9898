"""The self-paced knee extension of paper 000 on the 3UPS+RPU robot: the default job.

Section IV-B, Fig. 2: stage 1 runs the passive exercise n times with the healthy leg (the
gate bypassed, nu = 1), logging the phase and the representative force; stage 2 fits the
GMR of the force over the phase; stage 3 runs the impaired leg with the gate closing the
loop, so the leg's own resistance drives the trajectory back and forth. A sixth healthy run
through the gate checks that a healthy leg never triggers a reversal.

    plant (robot + leg) -> ForceTorqueSensor -> RepresentativeForce -> GmrZScoreGate
        -> ReversibleDmp -> joint PID (plant PD + JointPidIntegral) -> plant
"""

from rehab_drake.diagrams.knee_self_paced.diagram import (
    FitKneeRdmp,
    KneeSelfPacedDiagram,
    MakeKneeSelfPacedDiagram,
)
from rehab_drake.diagrams.knee_self_paced.figures import WriteKneeSelfPacedFigures
from rehab_drake.diagrams.knee_self_paced.metrics import (
    FormatKneeSelfPacedSummary,
    KneeSelfPacedMetrics,
    MeasureKneeSelfPaced,
)
from rehab_drake.diagrams.knee_self_paced.run import KneeFaultHooks, RunKneeSelfPaced, RunKneeSelfPacedToFiles
from rehab_drake.diagrams.knee_self_paced.scenario import (
    SCENARIO_FILE,
    KneeSelfPacedScenario,
    LoadKneeSelfPacedScenario,
)
from rehab_drake.diagrams.registry import Experiment


def KneeSelfPacedRunMetrics(scenario: KneeSelfPacedScenario, results_path=None) -> dict:
    """One headless run of ``scenario`` (``RunKneeSelfPaced``) as plain scalars: what a
    sweep records per run (``Experiment.metrics``). ``check_reversals`` counts the healthy
    check's reversals through the gate (-1 without the check), ``reversals`` and
    ``attempts`` stage 3's (``MeasureKneeSelfPaced``); ``wall_s`` the run's wall time. With
    ``results_path`` the run's Results are saved there too (``Results.save``: atomic)."""
    import time

    start = time.perf_counter()
    r, _, _ = RunKneeSelfPaced(scenario)
    if results_path is not None:
        r.save(results_path)
    m = MeasureKneeSelfPaced(r)
    return dict(
        check_reversals=int(m.check_reversals),
        check_max_abs_z=float(m.check_max_abs_z),
        reversals=int(m.reversals),
        exceedances=int(m.exceedances),
        attempts=int(m.attempts),
        forward_passes=int(m.forward_passes),
        peak_z=float(m.peak_z),
        knee_min_deg=float(m.knee_min_deg),
        knee_overshoot_deg=float(m.knee_overshoot_deg),
        completed=bool(m.completed),
        completion_time=float(m.completion_time),
        demo_spread=float(m.demo_spread),
        tracking_rms_x=float(m.tracking_rms[0]),
        tracking_rms_z=float(m.tracking_rms[1]),
        max_gap=float(m.max_gap),
        nan_signals=len(m.nan_signals),
        wall_s=time.perf_counter() - start,
    )


__all__ = [
    "SCENARIO_FILE",
    "FitKneeRdmp",
    "FormatKneeSelfPacedSummary",
    "KneeSelfPacedDiagram",
    "KneeSelfPacedMetrics",
    "KneeSelfPacedRunMetrics",
    "KneeSelfPacedScenario",
    "LoadKneeSelfPacedScenario",
    "MakeKneeSelfPacedDiagram",
    "MeasureKneeSelfPaced",
    "RunKneeSelfPaced",
    "RunKneeSelfPacedToFiles",
    "WriteKneeSelfPacedFigures",
]

EXPERIMENT = Experiment(
    name="knee-self-paced",
    summary="paper 000 on the 3UPS+RPU robot: healthy demonstrations, GMR, the impaired knee (the default)",
    scenario_file=SCENARIO_FILE,
    loader=LoadKneeSelfPacedScenario,
    main=RunKneeSelfPacedToFiles,
    metrics=KneeSelfPacedRunMetrics,
    faults=KneeFaultHooks(),
)
