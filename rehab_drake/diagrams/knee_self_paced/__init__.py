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
from rehab_drake.diagrams.knee_self_paced.faults import KneeFaultHooks
from rehab_drake.diagrams.knee_self_paced.figures import WriteKneeSelfPacedFigures
from rehab_drake.diagrams.knee_self_paced.metrics import (
    FormatKneeSelfPacedSummary,
    KneeSelfPacedMetrics,
    MeasureKneeSelfPaced,
)
from rehab_drake.diagrams.knee_self_paced.run import KneeGmr, RunKneeSelfPaced
from rehab_drake.diagrams.knee_self_paced.scenario import (
    SCENARIO_FILE,
    KneeSelfPacedScenario,
    LoadKneeSelfPacedScenario,
)
from rehab_drake.diagrams.registry import Experiment

__all__ = [
    "SCENARIO_FILE",
    "FitKneeRdmp",
    "FormatKneeSelfPacedSummary",
    "KneeFaultHooks",
    "KneeGmr",
    "KneeSelfPacedDiagram",
    "KneeSelfPacedMetrics",
    "KneeSelfPacedScenario",
    "LoadKneeSelfPacedScenario",
    "MakeKneeSelfPacedDiagram",
    "MeasureKneeSelfPaced",
    "RunKneeSelfPaced",
    "WriteKneeSelfPacedFigures",
]

EXPERIMENT = Experiment(
    name="knee-self-paced",
    title="paper 000 on the 3UPS+RPU robot: healthy demonstrations, GMR, the impaired knee (the default)",
    scenario_file=SCENARIO_FILE,
    loader=LoadKneeSelfPacedScenario,
    run=RunKneeSelfPaced,
    measure=MeasureKneeSelfPaced,
    write_figures=WriteKneeSelfPacedFigures,
    summary=FormatKneeSelfPacedSummary,
    folder="knee_self_paced",
    recording="stage3_recording.html",
    faults=KneeFaultHooks(),
)
