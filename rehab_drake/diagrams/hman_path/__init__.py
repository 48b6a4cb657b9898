"""Paper 003's first experiment on the H-MAN (sections 3-4): path control with adaptive
impedance in the path frame (eqs. 13-20) and iterative trajectory learning (eq. 24) in the
three modes (zero, assistive -2 N, resistive +3 N), the user's arm moving toward its own
path (eq. 11) under an unknown disturbance (eq. 12), against fixed impedance (section 4.5).

    plant -> [X, Xdot] -> PathFrame (eq. 25's circle) -> e, e_dot, R
    HumanPathForce f_h -> PathTrajectoryLearner -> delta_t, [X_d, Xdot_d] -> disturbance
    e - [delta_t, 0], u1 = M_d Xdd_d + B_d Xdot_d - f_h -> AdaptiveImpedanceController -> plant

The diagram (``diagram.py``) is the H-MAN's station (the plant, the user's arm, the measured
f_h and its faults, the supervisor) and paper 003's controller, joined by port name alone
(``rehab_drake.diagrams.seam``).

Scenarios (``VARIANTS``): ``hman_path.yaml`` (assistive, adaptive, 20 cycles; ``mode`` and
``controller`` select the six runs of Figs. 6-9) and ``hman_path_trials.yaml`` (the
multiple-trial study of Figs. 10-13, ``trials.py``).

A protective-stop SafetySupervisor watches every run (``scenario.safety``; ``safety.py``:
HmanStopLayer brings the reference softly to rest on a stop); sensor faults on the measured
f_h come from ``scenario.faults``, and ``rehab-drake faults hman-path`` runs the fault matrix
(``HmanFaultHooks``).
"""

from rehab_drake.diagrams.hman_path.diagram import HmanPathDiagram, MakeHmanPathDiagram
from rehab_drake.diagrams.hman_path.experiment import (
    FormatHmanPathExperimentSummary,
    HmanPathRecords,
    HmanPathTag,
    MeasureHmanPathExperiment,
    RunHmanPathExperiment,
    WriteHmanPathExperimentFigures,
)
from rehab_drake.diagrams.hman_path.faults import HmanFaultHooks
from rehab_drake.diagrams.hman_path.figures import WriteHmanPathFigures, WriteHmanPathTrialFiles
from rehab_drake.diagrams.hman_path.metrics import (
    FormatHmanPathSummary,
    HmanPathMetrics,
    MeasureHmanPath,
)
from rehab_drake.diagrams.hman_path.run import RunHmanPath
from rehab_drake.diagrams.hman_path.scenario import (
    CONTROLLERS,
    MODES,
    SCENARIO_FILE,
    VARIANTS,
    HmanPathScenario,
    HmanTrialsParams,
    LoadHmanPathScenario,
)
from rehab_drake.diagrams.hman_path.trials import (
    HmanTrialStudy,
    MeasureHmanPathTrials,
    RunHmanPathTrials,
    TrialRows,
    TrialScenario,
)
from rehab_drake.diagrams.registry import Experiment

__all__ = [
    "CONTROLLERS",
    "MODES",
    "SCENARIO_FILE",
    "VARIANTS",
    "FormatHmanPathExperimentSummary",
    "FormatHmanPathSummary",
    "HmanFaultHooks",
    "HmanPathDiagram",
    "HmanPathMetrics",
    "HmanPathScenario",
    "HmanTrialStudy",
    "HmanTrialsParams",
    "LoadHmanPathScenario",
    "MakeHmanPathDiagram",
    "MeasureHmanPath",
    "MeasureHmanPathExperiment",
    "MeasureHmanPathTrials",
    "RunHmanPath",
    "RunHmanPathExperiment",
    "RunHmanPathTrials",
    "TrialRows",
    "TrialScenario",
    "WriteHmanPathExperimentFigures",
    "WriteHmanPathFigures",
    "WriteHmanPathTrialFiles",
]

EXPERIMENT = Experiment(
    name="hman-path",
    title="paper 003 on the H-MAN: adaptive impedance in the path frame, trajectory learning",
    scenario_file=SCENARIO_FILE,
    loader=LoadHmanPathScenario,
    run=RunHmanPathExperiment,
    measure=MeasureHmanPathExperiment,
    write_figures=WriteHmanPathExperimentFigures,
    summary=FormatHmanPathExperimentSummary,
    folder="hman_path",
    tag=HmanPathTag,
    records=HmanPathRecords,
    faults=HmanFaultHooks(),
)
