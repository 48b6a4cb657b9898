"""Across papers: paper 000's self-paced gate (healthy demonstrations, GMR of the force over
the phase, z-score reversal) on paper 001's 3-PRS ankle robot with an injured foot, built
only from the package's systems (ReversibleDmp, GmrZScoreGate, the 3-PRS station and its
joint control): the systems compose across robots. A protective-stop SafetySupervisor sits
between the RDMP's joint command and the joint control (``safety``), sensor faults can be
injected after the force/torque sensor (``faults``), and ``rehab-drake faults
ankle-self-paced`` runs the fault matrix (``AnkleFaultHooks``) and ``rehab-drake sweep
ankle-self-paced`` a population of feet.
"""

from rehab_drake.diagrams.ankle_self_paced.diagram import (
    REST_POSE,
    AnkleCommandLimits,
    AnkleRestCommand,
    AnkleSelfPacedDiagram,
    FitAnkleRdmp,
    MakeAnkleSelfPacedDiagram,
)
from rehab_drake.diagrams.ankle_self_paced.faults import (
    AnkleFaultHooks,
    AnkleFaultScenario,
    AnkleSensorFault,
    MeasureAnkleFaultTrial,
    PrepareAnkleFaultTrials,
    RunAnkleFaultTrial,
)
from rehab_drake.diagrams.ankle_self_paced.figures import (
    WriteAnkleSelfPacedFigure,
    WriteAnkleSelfPacedFigures,
)
from rehab_drake.diagrams.ankle_self_paced.metrics import (
    AnkleSelfPacedMetrics,
    FormatAnkleSelfPacedSummary,
    MeasureAnkleSelfPaced,
)
from rehab_drake.diagrams.ankle_self_paced.run import AnkleGmr, RunAnkleSelfPaced
from rehab_drake.diagrams.ankle_self_paced.scenario import (
    SCENARIO_FILE,
    AnkleSelfPacedScenario,
    LoadAnkleSelfPacedScenario,
)
from rehab_drake.diagrams.registry import Experiment

__all__ = [
    "REST_POSE",
    "SCENARIO_FILE",
    "AnkleCommandLimits",
    "AnkleFaultHooks",
    "AnkleFaultScenario",
    "AnkleGmr",
    "AnkleRestCommand",
    "AnkleSelfPacedDiagram",
    "AnkleSelfPacedMetrics",
    "AnkleSelfPacedScenario",
    "AnkleSensorFault",
    "FitAnkleRdmp",
    "FormatAnkleSelfPacedSummary",
    "LoadAnkleSelfPacedScenario",
    "MakeAnkleSelfPacedDiagram",
    "MeasureAnkleFaultTrial",
    "MeasureAnkleSelfPaced",
    "PrepareAnkleFaultTrials",
    "RunAnkleFaultTrial",
    "RunAnkleSelfPaced",
    "WriteAnkleSelfPacedFigure",
    "WriteAnkleSelfPacedFigures",
]

EXPERIMENT = Experiment(
    name="ankle-self-paced",
    title="across papers: paper 000's self-paced gate on paper 001's 3-PRS with an injured foot",
    scenario_file=SCENARIO_FILE,
    loader=LoadAnkleSelfPacedScenario,
    run=RunAnkleSelfPaced,
    measure=MeasureAnkleSelfPaced,
    write_figures=WriteAnkleSelfPacedFigures,
    summary=FormatAnkleSelfPacedSummary,
    folder="ankle_self_paced",
    recording="stage3_recording.html",
    faults=AnkleFaultHooks(),
)
