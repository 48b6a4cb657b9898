"""The experiments the command line runs, found from their own folders.

Each experiment package ``rehab_drake/diagrams/<experiment>/`` registers itself by defining
``EXPERIMENT = Experiment(...)`` in its ``__init__``; ``Experiments()`` imports every
subpackage of ``rehab_drake.diagrams`` and collects them, so a new experiment needs no
edit here or in the command line. ``rehab-drake simulate NAME`` loads the experiment's
scenario (its packaged YAML, then ``--scenario FILE``, then ``--scenario-text YAML``) and
calls ``RunToFiles``; a sweep calls ``RunMetrics``. An experiment supplies only what is its
own (``Experiment``: run, measure, write_figures, summary); the output folder's check,
the partial results on an interrupt, the files and the recording are done here, once.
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


@dc.dataclass(frozen=True, kw_only=True)
class ExperimentMetrics:
    """The base of every experiment's metrics (``Experiment.measure`` returns one): the
    numbers read from one run's Results, with the run they were read from.

    A subclass is a frozen dataclass of its own named fields; ``scalars()`` gives the plain
    numbers (float, int, bool) among them, what a sweep tabulates: a subclass overrides it
    where a tuple's entries or a nested value belong in the table.

    Attributes:
        results: the Results measured (not compared, not printed).
        scenario: the scenario they ran (not compared, not printed).
    """

    results: object = dc.field(default=None, repr=False, compare=False)
    scenario: object = dc.field(default=None, repr=False, compare=False)

    def scalars(self) -> dict:
        """The plain numbers among the fields: ``{name: float | int | bool}``."""
        found = {}
        for f in dc.fields(self):
            if f.name in ("results", "scenario"):
                continue
            value = getattr(self, f.name)
            if isinstance(value, (bool, int, float)) or (
                hasattr(value, "dtype") and getattr(value, "ndim", 1) == 0
            ):
                found[f.name] = value.item() if hasattr(value, "item") else value
        return found


@dc.dataclass(frozen=True)
class Experiment:
    """One experiment: the contract every experiment package fulfils.

    The registry's ``RunToFiles`` (the command line's ``simulate``) and ``RunMetrics`` (a
    sweep's run) do the rest the same way for every experiment: the output folder checked
    before any simulation, the partial results saved on an interrupt, the figures, the
    recording, the summary.

    Attributes:
        name: its command-line name, lowercase words joined by hyphens (``knee-self-paced``).
        title: one line for ``rehab-drake simulate --help``.
        scenario_file: its packaged YAML (the defaults, equal to the scenario dataclass's).
        loader: the experiment's ``Load<Experiment>Scenario(filename, data)``: the file
            ``filename``, then the YAML text ``data`` over it; raises ConfigError (a
            ValueError) naming the field on bad input. Called through ``load_scenario``.
        run: ``run(scenario, *, meshcat=None, progress=False) -> Results``: the whole
            experiment, headless unless ``meshcat`` (then recorded into it). Several runs of
            one experiment are one Results with named parts (``Results.FromParts``).
            Interrupted (an exception in a system, KeyboardInterrupt, ``Terminated``), the
            exception leaves with ``partial_results``: what was logged, marked incomplete.
        measure: ``measure(results, scenario) -> ExperimentMetrics`` (its ``scalars()`` is
            what sweeps tabulate).
        write_figures: ``write_figures(results, metrics, out) -> list of Path``: the
            paper's figures under the folder ``out``.
        summary: ``summary(metrics) -> str``: the one-screen summary the command line
            prints (the files written follow it).
        folder: the experiment's folder under ``--out`` (``knee_self_paced``).
        tag: optional ``tag(scenario) -> str``: the suffix of the results' and recording's
            file names when variants of the experiment share its folder (``"assistive_adaptive"``
            gives ``results_assistive_adaptive.npz``); none: ``results.npz``.
        records: optional ``records(scenario) -> bool``: whether the run can be recorded
            (default: always); ``rehab-drake simulate --no-record`` skips it anyway.
        recording: the recording's file name (before the tag).
        faults: optional FaultHooks: ``rehab-drake faults`` needs them.
    """

    name: str
    title: str
    scenario_file: Path
    loader: typing.Callable
    run: typing.Callable
    measure: typing.Callable
    write_figures: typing.Callable
    summary: typing.Callable
    folder: str
    tag: typing.Optional[typing.Callable] = None
    records: typing.Optional[typing.Callable] = None
    recording: str = "recording.html"
    faults: typing.Optional[FaultHooks] = None

    def __post_init__(self):
        if not (self.name and all(part.isalnum() and part.islower() for part in self.name.split("-"))):
            raise ValueError(f"name must be lowercase words joined by hyphens, got {self.name!r}")

    def load_scenario(self, filename=None, data=None):
        """The scenario: ``filename`` (default the packaged ``scenario_file``), then the YAML
        text ``data`` over it."""
        return self.loader(filename=filename or self.scenario_file, data=data)

    def ResultFiles(self, scenario, out) -> tuple:
        """(complete, partial, recording): the paths under ``out`` (the ``--out`` folder) of
        ``scenario``'s results, its partial results after an interrupt and its recording."""
        folder = Path(out) / self.folder
        tag = self.tag(scenario) if self.tag is not None else ""
        suffix = f"_{tag}" if tag else ""
        stem, ext = self.recording.rsplit(".", 1)
        return (
            folder / f"results{suffix}.npz",
            folder / f"results{suffix}.partial.npz",
            folder / f"{stem}{suffix}.{ext}",
        )


def RunToFiles(experiment: Experiment, scenario, out, record: bool = True, progress: bool = False) -> str:
    """What ``rehab-drake simulate`` does for every experiment: checks the output folder
    (``out``/``experiment.folder``) before any simulation, runs ``scenario`` (recorded when
    ``record`` and the experiment records it), saves ``results[_tag].npz``, writes the
    figures and the recording, and returns the summary followed by the files written.

    Interrupted (an exception in a system, Ctrl-C, SIGTERM: ``SaveOnInterrupt``), it saves
    what was logged as ``results[_tag].partial.npz``, beside and never over a complete
    result, and re-raises; the exception's ``written`` lists the file (a second interrupt
    waits for the save). An interrupt after the run waits for ``results[_tag].npz`` to be
    saved; ``written`` then lists it and what else was written. A complete run removes the
    partial file an earlier interrupted run left."""
    from rehab_drake.common.interrupt import CheckOutputFolder, DeferInterrupts, SaveOnInterrupt

    complete, partial, recording = experiment.ResultFiles(scenario, out)
    folder = CheckOutputFolder(complete.parent)
    recorded = record and (experiment.records is None or experiment.records(scenario))
    with SaveOnInterrupt():
        meshcat = None
        if recorded:
            from rehab_drake.common.visualization import MakeMeshcat

            meshcat = MakeMeshcat()
        try:
            results = experiment.run(scenario, meshcat=meshcat, progress=progress)
        except BaseException as e:
            logged = getattr(e, "partial_results", None)
            if logged is not None:
                logged.meta["incomplete"] = True
                with DeferInterrupts(reraise=False):  # a second Ctrl-C waits for the save
                    e.written = [logged.save(partial)]
            e.during_run = True  # the run failed, not its input (the command line's exit 1)
            raise
        files = []
        try:
            with DeferInterrupts():  # an interrupt during the save comes after it
                files.append(results.save(complete))
                partial.unlink(missing_ok=True)
            metrics = experiment.measure(results, scenario)
            files += list(experiment.write_figures(results, metrics, folder))
            if meshcat is not None:
                from rehab_drake.common.visualization import SaveRecording

                files.append(SaveRecording(meshcat, recording))
        except BaseException as e:  # the complete results are saved: say where
            e.written = list(files)
            e.during_run = True
            raise
    return "\n".join([experiment.summary(metrics)] + [f"  wrote {f}" for f in files])


def RunMetrics(experiment: Experiment, scenario, results_path=None) -> dict:
    """What a sweep records of one run: runs ``scenario`` headless, measures it and returns
    ``metrics.scalars()`` with ``wall_s``, the run's wall time. With ``results_path`` the
    Results are saved there too (``Results.save``: atomic)."""
    import time

    start = time.perf_counter()
    results = experiment.run(scenario)
    if results_path is not None:
        results.save(results_path)
    values = dict(experiment.measure(results, scenario).scalars())
    values["wall_s"] = time.perf_counter() - start
    return values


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
