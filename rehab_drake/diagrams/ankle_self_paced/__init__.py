"""Across papers: paper 000's self-paced gate (healthy demonstrations, GMR of the force over
the phase, z-score reversal) on paper 001's 3-PRS ankle robot with an injured foot, built
only from the package's systems (ReversibleDmp, GmrZScoreGate, the 3-PRS station and its
joint control): the systems compose across robots. A protective-stop SafetySupervisor sits
between the RDMP's joint command and the joint control (``safety``), sensor faults can be
injected after the force/torque sensor (``faults``), and ``rehab-drake faults
ankle-self-paced`` runs the fault matrix (``AnkleFaultHooks``) and ``rehab-drake sweep
ankle-self-paced`` a population of feet (``AnkleSelfPacedRunMetrics``).
"""

from rehab_drake.diagrams.ankle_self_paced.diagram import (
    REST_POSE,
    AnkleCommandLimits,
    AnkleRestCommand,
    AnkleSelfPacedDiagram,
    FitAnkleRdmp,
    MakeAnkleSelfPacedDiagram,
)
from rehab_drake.diagrams.ankle_self_paced.figures import WriteAnkleSelfPacedFigure
from rehab_drake.diagrams.ankle_self_paced.metrics import AnkleSelfPacedRunMetrics, MeasureAnkleFaultTrial
from rehab_drake.diagrams.ankle_self_paced.run import (
    AnkleFaultHooks,
    AnkleFaultScenario,
    AnkleSensorFault,
    MeasureAnkleSelfPaced,
    PrepareAnkleFaultTrials,
    RunAnkleFaultTrial,
    RunAnkleSelfPaced,
    RunAnkleSelfPacedToFiles,
)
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
    "AnkleRestCommand",
    "AnkleSelfPacedDiagram",
    "AnkleSelfPacedRunMetrics",
    "AnkleSelfPacedScenario",
    "AnkleSensorFault",
    "FitAnkleRdmp",
    "LoadAnkleSelfPacedScenario",
    "MakeAnkleSelfPacedDiagram",
    "MeasureAnkleFaultTrial",
    "MeasureAnkleSelfPaced",
    "PrepareAnkleFaultTrials",
    "RunAnkleFaultTrial",
    "RunAnkleSelfPaced",
    "RunAnkleSelfPacedToFiles",
    "WriteAnkleSelfPacedFigure",
]

EXPERIMENT = Experiment(
    name="ankle-self-paced",
    summary="across papers: paper 000's self-paced gate on paper 001's 3-PRS with an injured foot",
    scenario_file=SCENARIO_FILE,
    loader=LoadAnkleSelfPacedScenario,
    main=RunAnkleSelfPacedToFiles,
    metrics=AnkleSelfPacedRunMetrics,
    faults=AnkleFaultHooks(),
)
