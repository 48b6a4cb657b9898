"""The H-MAN path experiment's contract (``registry.Experiment``): one scenario is either the
single run of Figs. 6-9 (``study: single``) or the multiple-trial study of Figs. 10-13
(``study: trials``), and each of the four functions here hands the scenario or its metrics
to the one that does that study's part."""

from rehab_drake.common.results import Results
from rehab_drake.diagrams.hman_path.figures import WriteHmanPathFigures, WriteHmanPathTrialFiles
from rehab_drake.diagrams.hman_path.metrics import FormatHmanPathSummary, MeasureHmanPath
from rehab_drake.diagrams.hman_path.run import RunHmanPath
from rehab_drake.diagrams.hman_path.scenario import HmanPathScenario
from rehab_drake.diagrams.hman_path.trials import HmanTrialStudy, MeasureHmanPathTrials, RunHmanPathTrials


def RunHmanPathExperiment(scenario: HmanPathScenario, *, meshcat=None, progress: bool = False) -> Results:
    """The experiment's ``run``: the single run (``RunHmanPath``) or, for ``study: trials``,
    the multiple-trial study (``RunHmanPathTrials``, never recorded)."""
    if scenario.study == "trials":
        return RunHmanPathTrials(scenario, progress=progress)
    return RunHmanPath(scenario, meshcat=meshcat, progress=progress)


def MeasureHmanPathExperiment(results: Results, scenario: HmanPathScenario):
    """The experiment's ``measure``: HmanPathMetrics of a single run, HmanTrialStudy of the
    study."""
    if scenario.study == "trials":
        return MeasureHmanPathTrials(results, scenario)
    return MeasureHmanPath(results, scenario)


def WriteHmanPathExperimentFigures(results: Results, metrics, out) -> list:
    """The experiment's ``write_figures``: Figs. 6-9 of a run, or the study's table and
    Figs. 10-13."""
    if isinstance(metrics, HmanTrialStudy):
        return WriteHmanPathTrialFiles(results, metrics, out)
    return WriteHmanPathFigures(results, metrics, out)


def FormatHmanPathExperimentSummary(metrics) -> str:
    """The experiment's ``summary``: the run's cycles, or the study's table, means and ANOVA."""
    if isinstance(metrics, HmanTrialStudy):
        return metrics.Format()
    return FormatHmanPathSummary(metrics)


def HmanPathTag(scenario: HmanPathScenario) -> str:
    """The files' suffix: ``<mode>_<controller>`` for a run (the six runs of Figs. 6-9 share
    ``out/hman_path/``), ``trials`` for the study."""
    return "trials" if scenario.study == "trials" else f"{scenario.mode}_{scenario.controller}"


def HmanPathRecords(scenario: HmanPathScenario) -> bool:
    """A single run is recorded; the study's thirty runs are not."""
    return scenario.study != "trials"
