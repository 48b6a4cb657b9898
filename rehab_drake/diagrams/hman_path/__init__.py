"""Paper 003's first experiment on the H-MAN (sections 3-4): path control with adaptive
impedance in the path frame (eqs. 13-20) and iterative trajectory learning (eq. 24) in the
three modes (zero, assistive -2 N, resistive +3 N), the user's arm moving toward its own
path (eq. 11) under an unknown disturbance (eq. 12), against fixed impedance (section 4.5).

    plant -> [X, Xdot] -> PathFrame (eq. 25's circle) -> e, e_dot, R
    HumanPathForce f_h -> PathTrajectoryLearner -> delta_t, [X_d, Xdot_d] -> disturbance
    e - [delta_t, 0], u1 = M_d Xdd_d + B_d Xdot_d - f_h -> AdaptiveImpedanceController -> plant

Scenarios (``VARIANTS``): ``hman_path.yaml`` (assistive, adaptive, 20 cycles; ``mode`` and
``controller`` select the six runs of Figs. 6-9) and ``hman_path_trials.yaml`` (the
multiple-trial study of Figs. 10-13, ``trials.py``).

A protective-stop SafetySupervisor watches every run (``scenario.safety``; ``safety.py``:
HmanStopLayer brings the reference softly to rest on a stop); sensor faults on the measured
f_h come from ``scenario.faults``, and ``rehab-drake faults hman-path`` runs the fault matrix
(``HmanFaultHooks``).
"""

from rehab_drake.diagrams.hman_path.diagram import HmanPathDiagram, MakeHmanPathDiagram
from rehab_drake.diagrams.hman_path.figures import WriteHmanPathFigures
from rehab_drake.diagrams.hman_path.metrics import (
    FormatHmanPathSummary,
    HmanPathMetrics,
    HmanPathRunMetrics,
    MeasureHmanPath,
)
from rehab_drake.diagrams.hman_path.run import HmanFaultHooks, RunHmanPath, RunHmanPathToFiles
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
    RunHmanPathTrials,
    RunHmanPathTrialsToFiles,
    TrialScenario,
)
from rehab_drake.diagrams.registry import Experiment

__all__ = [
    "CONTROLLERS",
    "MODES",
    "SCENARIO_FILE",
    "VARIANTS",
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
    "RunHmanPath",
    "RunHmanPathExperiment",
    "RunHmanPathToFiles",
    "RunHmanPathTrials",
    "RunHmanPathTrialsToFiles",
    "TrialScenario",
    "WriteHmanPathFigures",
]


def RunHmanPathExperiment(
    scenario: HmanPathScenario, out, record: bool = True, progress: bool = False
) -> str:
    """The command line's run: the single run (``RunHmanPathToFiles``) or, for ``study:
    trials``, the multiple-trial study (``RunHmanPathTrialsToFiles``, no recording)."""
    if scenario.study == "trials":
        return RunHmanPathTrialsToFiles(scenario, out, progress=progress)
    return RunHmanPathToFiles(scenario, out, record=record, progress=progress)


EXPERIMENT = Experiment(
    name="hman-path",
    summary="paper 003 on the H-MAN: adaptive impedance in the path frame, trajectory learning",
    scenario_file=SCENARIO_FILE,
    loader=LoadHmanPathScenario,
    main=RunHmanPathExperiment,
    metrics=HmanPathRunMetrics,
    faults=HmanFaultHooks(),
)
