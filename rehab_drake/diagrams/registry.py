"""The experiments the command line runs, found from their own folders.

Each experiment package ``rehab_drake/diagrams/<experiment>/`` registers itself by defining
``EXPERIMENT = Experiment(...)`` in its ``__init__``; ``Experiments()`` imports every
subpackage of ``rehab_drake.diagrams`` and collects them, so a new experiment needs no
edit here or in the command line. ``rehab-drake simulate NAME`` loads the experiment's
scenario (its packaged YAML, then ``--scenario FILE``, then ``--scenario-text YAML``) and
calls its ``main``.
"""

import dataclasses as dc
import importlib
import pkgutil
import typing
from pathlib import Path

#: The experiment ``rehab-drake demo`` runs.
DEFAULT_EXPERIMENT = "knee-self-paced"


@dc.dataclass(frozen=True)
class FaultHooks:
    """How ``rehab-drake faults`` (``rehab_drake.diagrams.faults.RunFaultMatrix``) runs an
    experiment: each row is a short version of it with one injected sensor fault (or an
    emergency stop), run headless and measured.

    Attributes:
        prepare: ``prepare(scenario) -> prepared``: the work every row shares, done once
            (e.g. the offline fits and the demonstrations a closed-loop stage needs).
        short_scenario: ``short_scenario(scenario, faults) -> scenario``: the short version
            with ``faults`` (a tuple of ``SensorFault``, possibly empty) injected.
        run: ``run(scenario, prepared, emergency_button_time) -> Results``: runs it (the
            supervisor's emergency button pressed at ``emergency_button_time`` s unless
            None); an exception may carry ``partial_results``. ``meta["logged_samples"]``
            counts the samples its loggers held at the end.
        measure: ``measure(results) -> dict`` with ``unsafe_commands`` (non-finite or
            outside the limits, sent to the plant), ``force_breaches`` (samples of the
            limb's true force over the limit), ``max_force_N``, ``limit_N``,
            ``protective_stop`` (the reason's label, or None), ``stop_time_s`` (or None),
            ``reversals`` (the experiment's own safe reaction, e.g. a gate's, or None),
            ``reversal_times_s`` (their times, a list) and ``samples`` (the samples the
            results hold).
        fault: ``fault(type, onset) -> tuple of SensorFault``: the fault of each type
            (``FAULT_TYPES``) this experiment's sensor gets, with its magnitude, channels
            and duration.
        onsets: ``onsets(results) -> list``: three or more onset times (s) read from a
            fault-free short run, one of them during a reversal or a stop.
        bad_parameter: a YAML override that puts a parameter outside its range.
    """

    prepare: typing.Callable
    short_scenario: typing.Callable
    run: typing.Callable
    measure: typing.Callable
    fault: typing.Callable
    onsets: typing.Callable
    bad_parameter: str


@dc.dataclass(frozen=True)
class Experiment:
    """One experiment as the command line sees it.

    Attributes:
        name: its command-line name, lowercase words joined by hyphens (``knee-self-paced``).
        summary: one line for ``rehab-drake simulate --help``.
        scenario_file: its packaged YAML (the defaults, equal to the scenario dataclass's).
        loader: the experiment's ``Load<Experiment>Scenario(filename, data)``: the file
            ``filename``, then the YAML text ``data`` over it; raises ConfigError (a
            ValueError) naming the field on bad input. Called through ``load_scenario``.
        main: ``main(scenario, out, record, progress) -> str``: runs the experiment, writes
            its files under ``out`` (a Path), with a meshcat recording when ``record``, and
            returns the summary to print.
        metrics: optional ``metrics(scenario, results_path=None) -> dict`` of plain scalars
            (float, int, bool): runs the experiment headless and returns its per-run
            metrics; it writes nothing unless given ``results_path``, where it saves the
            run's Results (``.npz``). ``rehab-drake sweep`` needs it
            (``rehab_drake.population``).
        faults: optional FaultHooks: ``rehab-drake faults`` needs them.
    """

    name: str
    summary: str
    scenario_file: Path
    loader: typing.Callable
    main: typing.Callable
    metrics: typing.Optional[typing.Callable] = None
    faults: typing.Optional[FaultHooks] = None

    def __post_init__(self):
        if not (self.name and all(part.isalnum() and part.islower() for part in self.name.split("-"))):
            raise ValueError(f"name must be lowercase words joined by hyphens, got {self.name!r}")

    def load_scenario(self, filename=None, data=None):
        """The scenario: ``filename`` (default the packaged ``scenario_file``), then the YAML
        text ``data`` over it."""
        return self.loader(filename=filename or self.scenario_file, data=data)


def Experiments() -> dict:
    """Every registered experiment by name, in name order."""
    import rehab_drake.diagrams as package

    found = {}
    for info in pkgutil.iter_modules(package.__path__):
        if not info.ispkg:
            continue
        module = importlib.import_module(f"{package.__name__}.{info.name}")
        experiment = getattr(module, "EXPERIMENT", None)
        if experiment is None:
            continue
        if not isinstance(experiment, Experiment):
            raise TypeError(f"{module.__name__}.EXPERIMENT must be an Experiment, got {experiment!r}")
        if experiment.name in found:
            raise ValueError(f"two experiments are named {experiment.name!r}")
        found[experiment.name] = experiment
    return dict(sorted(found.items()))


def GetExperiment(name: str) -> Experiment:
    """The experiment ``name``; ValueError naming the known ones otherwise."""
    experiments = Experiments()
    if name not in experiments:
        raise ValueError(f"unknown experiment {name!r}; known: {', '.join(experiments)}")
    return experiments[name]
