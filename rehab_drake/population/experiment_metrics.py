"""How a sweep runs a registered experiment: every experiment fulfils the contract
(``rehab_drake.diagrams.registry.Experiment``), so every one can be swept; one run's row is
``RunMetrics``: its ``measure(...).scalars()`` and its wall time."""

import functools


def MetricsOf(experiment):
    """``metrics(scenario, results_path=None) -> dict`` of a registered experiment: one
    headless run measured (``registry.RunMetrics``)."""
    from rehab_drake.diagrams.registry import RunMetrics

    return functools.partial(RunMetrics, experiment)


def SweepableExperiments() -> list:
    """The names of the registered experiments a sweep can run: all of them."""
    from rehab_drake.diagrams.registry import Experiments

    return list(Experiments())
