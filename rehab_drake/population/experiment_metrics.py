"""Which registered experiments a sweep can run: those whose ``Experiment`` carries a
``metrics(scenario) -> dict`` function (knee-self-paced, ankle-ilc,
ankle-self-paced, hman-path, ets-marse-vdc)."""


def MetricsOf(experiment):
    """The ``metrics(scenario) -> dict`` of a registered experiment; ValueError if none."""
    fn = getattr(experiment, "metrics", None)
    if fn is None:
        raise ValueError(
            f"experiment {experiment.name!r} has no metrics function (Experiment.metrics), "
            f"so it cannot be swept; those that can: {', '.join(SweepableExperiments())}"
        )
    return fn


def SweepableExperiments() -> list:
    """The names of the registered experiments a sweep can run."""
    from rehab_drake.diagrams.registry import Experiments

    return [n for n, e in Experiments().items() if getattr(e, "metrics", None)]
