"""The self-paced systems of paper 000 without a robot: RDMP + GMR gate + a synthetic limb.

Stage 1 draws healthy force demonstrations from a synthetic limb along the nominal phase,
stage 2 fits the GMR, stage 3 closes the loop ReversibleDmp -> SyntheticLimbForce ->
GmrZScoreGate -> ReversibleDmp with an impaired limb, whose resistance beyond its range
pushes the force out of the band and turns the exercise back, again and again.
"""

from rehab_drake.diagrams.registry import Experiment
from rehab_drake.diagrams.synthetic_self_paced.diagram import (
    FitSyntheticSelfPacedModels,
    MakeSyntheticSelfPacedDiagram,
)
from rehab_drake.diagrams.synthetic_self_paced.metrics import (
    FormatSyntheticSelfPacedSummary,
    MeasureSyntheticSelfPaced,
    SyntheticSelfPacedMetrics,
)
from rehab_drake.diagrams.synthetic_self_paced.run import (
    RunSyntheticSelfPaced,
    WriteSyntheticSelfPacedFigures,
)
from rehab_drake.diagrams.synthetic_self_paced.scenario import (
    SCENARIO_FILE,
    LoadSyntheticSelfPacedScenario,
    SyntheticSelfPacedScenario,
)

__all__ = [
    "SCENARIO_FILE",
    "FitSyntheticSelfPacedModels",
    "FormatSyntheticSelfPacedSummary",
    "LoadSyntheticSelfPacedScenario",
    "MakeSyntheticSelfPacedDiagram",
    "MeasureSyntheticSelfPaced",
    "RunSyntheticSelfPaced",
    "SyntheticSelfPacedMetrics",
    "SyntheticSelfPacedScenario",
    "WriteSyntheticSelfPacedFigures",
]


def _NeverRecorded(scenario) -> bool:
    """No robot: nothing to show, so nothing to record."""
    return False


EXPERIMENT = Experiment(
    name="synthetic-self-paced",
    title="paper 000's RDMP and gate against a synthetic limb, no robot (seconds)",
    scenario_file=SCENARIO_FILE,
    loader=LoadSyntheticSelfPacedScenario,
    run=RunSyntheticSelfPaced,
    measure=MeasureSyntheticSelfPaced,
    write_figures=WriteSyntheticSelfPacedFigures,
    summary=FormatSyntheticSelfPacedSummary,
    folder="synthetic_self_paced",
    records=_NeverRecorded,
)
