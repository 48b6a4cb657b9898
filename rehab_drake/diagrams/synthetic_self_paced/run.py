"""Runs the self-paced systems against the synthetic limb (``RunSyntheticSelfPaced``, the
experiment's ``run``) and draws its figures (``WriteSyntheticSelfPacedFigures``)."""

import time
from pathlib import Path

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from rehab_drake.common.results import Results
from rehab_drake.common.simulation import SimulateTo
from rehab_drake.diagrams.synthetic_self_paced.diagram import (
    FitSyntheticSelfPacedModels,
    MakeSyntheticSelfPacedDiagram,
)
from rehab_drake.diagrams.synthetic_self_paced.scenario import (
    LoadSyntheticSelfPacedScenario,
    SyntheticSelfPacedScenario,
)


def RunSyntheticSelfPaced(
    scenario: SyntheticSelfPacedScenario = None, *, meshcat=None, progress: bool = False
) -> Results:
    """Runs the three stages; returns the Results: every logged signal, the demonstrations
    (``demo_*``) and stage 2's GMR (``gmr_weights``, ``gmr_means``, ``gmr_covariances``).
    There is no robot, so nothing to show or record (``meshcat`` is accepted and unused).

    Interrupted (an exception in a system, KeyboardInterrupt, ``Terminated``), the
    exception leaves with ``partial_results``: the demonstrations, the GMR and the logged
    samples so far, ``meta["incomplete"]``."""
    scenario = LoadSyntheticSelfPacedScenario() if scenario is None else scenario
    start = time.perf_counter()
    rdmp_model, gmr, demo = FitSyntheticSelfPacedModels(scenario)
    diagram, loggers = MakeSyntheticSelfPacedDiagram(scenario, rdmp_model, gmr)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    results = Results(meta=dict(z_lim=scenario.gate.z_lim, duration=scenario.duration, x_f=rdmp_model.xf))
    results["demo_time"] = demo["time"]
    results["demo_phase"] = demo["phase"]
    results["demo_force"] = demo["force"]
    for key, value in gmr.to_arrays(prefix="gmr_").items():
        results[key] = value
    try:
        SimulateTo(simulator, scenario.duration, "impaired synthetic limb", progress)
        # collected inside the try: an interrupt now still leaves with the partial results
        _Logs(results, loggers, simulator.get_context())
        results["mu"] = results["expected_force"][:, 0]
        results["sigma"] = results["expected_force"][:, 1]
        results.meta["wall_s"] = time.perf_counter() - start
        return results
    except BaseException as e:
        _Logs(results, loggers, simulator.get_context())
        results.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500])
        e.partial_results = results
        raise


def _Logs(results: Results, loggers: dict, context) -> None:
    """Every logger's samples into ``results``, all cut to the shortest (a run interrupted
    while the loggers publish one instant may leave some a sample ahead)."""
    logs = {name: logger.FindLog(context) for name, logger in loggers.items()}
    T = min(log.num_samples() for log in logs.values())
    for name, log in logs.items():
        results["time"] = log.sample_times()[:T]
        data = log.data()[:, :T]
        results[name] = data[0] if data.shape[0] == 1 else data.T


def WriteSyntheticSelfPacedFigures(r: Results, metrics, out) -> list:
    """Figs. 6-8 of the run under ``out`` (the experiment's ``write_figures``), drawn as the
    knee's are (``WriteSelfPacedFigures``)."""
    from rehab_drake.diagrams.knee_self_paced.figures import WriteSelfPacedFigures
    from rehab_drake.learning.gmr import GmrModel

    scenario = metrics.scenario
    gmr = GmrModel.from_mapping(r)
    return WriteSelfPacedFigures(
        r,
        gmr,
        Path(out),
        scenario.gate.z_lim,
        one_sided=scenario.gate.one_sided,
        alpha_x=scenario.rdmp.alpha_x,
    )
