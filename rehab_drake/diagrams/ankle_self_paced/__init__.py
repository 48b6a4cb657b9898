"""Across papers: paper 000's self-paced gate (healthy demonstrations, GMR of the force over
the phase, z-score reversal) on paper 001's 3-PRS ankle robot with an injured foot, built
only from the package's systems (ReversibleDmp, GmrZScoreGate, the 3-PRS station and its
joint control): the systems compose across robots.
"""

from rehab_drake.diagrams.ankle_self_paced.diagram import (
    AnkleSelfPacedDiagram,
    FitAnkleRdmp,
    MakeAnkleSelfPacedDiagram,
)
from rehab_drake.diagrams.ankle_self_paced.figures import WriteAnkleSelfPacedFigure
from rehab_drake.diagrams.ankle_self_paced.run import (
    MeasureAnkleSelfPaced,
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
    "SCENARIO_FILE",
    "AnkleSelfPacedDiagram",
    "AnkleSelfPacedScenario",
    "FitAnkleRdmp",
    "LoadAnkleSelfPacedScenario",
    "MakeAnkleSelfPacedDiagram",
    "MeasureAnkleSelfPaced",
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
)
