"""The ``rehab-drake`` command line.

``demo`` runs the default experiment (the knee, paper 000); ``simulate EXPERIMENT`` any
registered one (``rehab_drake.diagrams.registry``); ``sweep EXPERIMENT`` a population of
patients and a grid of settings on Dask (``rehab_drake.population``); ``faults EXPERIMENT``
its fault matrix (``rehab_drake.diagrams.faults``); ``show ROBOT`` a
robot's workspace tour. Bad input (an unknown experiment, field or robot, a value out of range, malformed
YAML, a missing file) prints one line ``rehab-drake: error: ...`` naming the field and the
allowed range, and exits with status 2; ``--debug`` shows the traceback instead.
"""

import argparse
import math
import os
import sys
import typing
from pathlib import Path

PROG = "rehab-drake"


class _Parser(argparse.ArgumentParser):
    """argparse with its errors on one line (and where to look for help), status 2."""

    def error(self, message):
        raise _UsageError(f"{message} (see {self.prog} --help)")


class _UsageError(Exception):
    pass


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds > 0, got {text}")
    return value


def _simulate(args) -> int:
    from rehab_drake.common.interrupt import CheckOutputFolder
    from rehab_drake.diagrams.registry import DEFAULT_EXPERIMENT, GetExperiment, RunToFiles

    experiment = GetExperiment(getattr(args, "experiment", None) or DEFAULT_EXPERIMENT)
    scenario = experiment.load_scenario(filename=args.scenario, data=args.scenario_text)
    if args.print_scenario:
        from rehab_drake.common.config import ConfigToYaml

        print(ConfigToYaml(scenario), end="")
        return 0
    out = CheckOutputFolder(args.out)
    print(RunToFiles(experiment, scenario, out, record=not args.no_record, progress=not args.quiet))
    return 0


def _sweep(args) -> int:
    from rehab_drake.population import FormatSweepSummary, ParseGrid, Population, RunSweep

    grid = [ParseGrid(spec) for spec in args.grid]  # a bad spec: one error line naming it
    if args.tone_model is not None:
        from rehab_drake.diagrams.registry import GetExperiment
        from rehab_drake.population import PatientKind

        kind = PatientKind(GetExperiment(args.experiment).load_scenario(data=args.scenario_text))
        if kind != "leg":
            raise ValueError(
                f"--tone-model sets the leg patients' tone (knee-self-paced); {args.experiment}'s "
                f"sweep draws {kind + ' patients' if kind else 'seeds of one scenario'}"
            )
    from rehab_drake.common.interrupt import CheckOutputFolder

    population = Population(seed=args.seed, tone_model=args.tone_model or "linear")
    out = CheckOutputFolder(Path(args.out) if args.out else Path("out") / "sweep" / args.experiment)
    result = RunSweep(
        args.experiment,
        patients=args.patients,
        grid=grid,
        seed=args.seed,
        workers=2 if args.workers is None else args.workers,
        scheduler=args.scheduler,
        out=out,
        progress=not args.quiet,
        base=args.scenario_text,
        retry_failed=args.retry_failed,
        population=population,
        save_results=args.save_results,
    )
    print(FormatSweepSummary(result))
    return 0


def _faults(args) -> int:
    from rehab_drake.diagrams.faults import FormatFaultMatrix, MatrixMet, RunFaultMatrix, WriteFaultMatrix
    from rehab_drake.diagrams.registry import GetExperiment

    experiment = GetExperiment(args.experiment)
    if experiment.faults is None:
        raise ValueError(f"experiment {args.experiment!r} has not joined the fault matrix (no FaultHooks)")
    scenario = experiment.load_scenario(filename=args.scenario, data=args.scenario_text)
    from rehab_drake.common.interrupt import CheckOutputFolder

    folder = CheckOutputFolder(Path(args.out) / "faults")
    partial = folder / f"{experiment.name}.partial.json"
    done = []

    def echo(record):
        # every finished row kept as it comes (beside, never over, a complete matrix): an
        # interrupted matrix leaves its rows in <experiment>.partial.json
        done.append(record)
        WriteFaultMatrix(done, partial)
        if not args.quiet:
            print(f"  done: {record['fault']} at {record['onset_s']} s", file=sys.stderr, flush=True)

    try:
        records = RunFaultMatrix(experiment, scenario=scenario, seed=args.seed, echo=echo)
    except BaseException as e:
        if done:
            e.written = [partial]
        raise
    path = WriteFaultMatrix(records, folder / f"{experiment.name}.json")
    partial.unlink(missing_ok=True)
    print(FormatFaultMatrix(records, f"fault matrix of {experiment.name}"))
    print(f"wrote {path}")
    return 0 if MatrixMet(records) else 1  # a matrix that misses its targets fails the command


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _show(args) -> int:
    from rehab_drake.diagrams.showcase import RecordShowcase

    path = Path(args.out) / f"{args.robot}.html"
    RecordShowcase(args.robot, path, duration=args.duration)
    print(f"wrote {path}")
    return 0


def _run_options(p) -> None:
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument(
        "--scenario", default=None, metavar="FILE", help="YAML file overriding the packaged scenario"
    )
    p.add_argument(
        "--scenario-text",
        default=None,
        metavar="YAML",
        help="YAML text applied after --scenario, e.g. 'stage3_duration: 20.0'",
    )
    p.add_argument("--print-scenario", action="store_true", help="print the effective scenario and stop")
    p.add_argument("--no-record", action="store_true", help="skip the meshcat recording")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def MakeParser() -> argparse.ArgumentParser:
    """The parser of ``rehab-drake`` (experiments from the registry, robots from models)."""
    from rehab_drake.diagrams.registry import DEFAULT_EXPERIMENT, Experiments
    from rehab_drake.diagrams.showcase import SHOWCASES

    experiments = Experiments()
    parser = _Parser(
        prog=PROG,
        description="Drake diagrams of robot-assisted rehabilitation: controllers of four "
        "published studies, closed-chain robots and patient limbs.",
    )
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    demo = sub.add_parser(
        "demo",
        help=f"the default job: {DEFAULT_EXPERIMENT} ({experiments[DEFAULT_EXPERIMENT].title})",
    )
    simulate = sub.add_parser("simulate", help="run one experiment")
    listing = "\n".join(f"  {name}: {e.title}" for name, e in experiments.items())
    simulate.add_argument(
        "experiment",
        choices=list(experiments),
        metavar="EXPERIMENT",
        help=f"one of: {', '.join(experiments)}",
    )
    simulate.epilog = f"experiments:\n{listing}"
    simulate.formatter_class = argparse.RawDescriptionHelpFormatter
    for p in (demo, simulate):
        _run_options(p)
        p.set_defaults(func=_simulate)
    sweep = sub.add_parser(
        "sweep",
        help="run an experiment over a population of patients and a grid of settings, on Dask",
        description="Runs EXPERIMENT for N virtual patients (seeded from --seed) at every point "
        "of the --grid, on a dask.distributed LocalCluster of --workers processes (0: serially "
        "here) or on a running cluster (--scheduler), and writes OUT/metrics.parquet, "
        "OUT/metrics.csv and figures. A rerun skips the runs already in the table.",
    )
    sweep.add_argument("experiment", metavar="EXPERIMENT", help=f"one of: {', '.join(experiments)}")
    sweep.add_argument(
        "--patients",
        type=_count,
        default=1,
        metavar="N",
        help="virtual patients (default 1): legs for the knee, feet for the ankles, arms for the "
        "ETS-MARSE and the H-MAN, each the same person i (rehab_drake.population)",
    )
    sweep.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="FIELD=a:b:n",
        help="a scenario field over n values from a to b (or FIELD=v1,v2,...); repeatable",
    )
    sweep.add_argument("--seed", type=_count, default=0, help="population seed (default 0)")
    engine = sweep.add_mutually_exclusive_group()
    engine.add_argument(
        "--workers", type=_count, default=None, metavar="W", help="LocalCluster worker processes (default 2)"
    )
    engine.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a running Dask scheduler")
    sweep.add_argument("--out", default=None, help="output folder (default: out/sweep/EXPERIMENT)")
    sweep.add_argument(
        "--scenario-text", default=None, metavar="YAML", help="YAML applied before each run's override"
    )
    sweep.add_argument(
        "--tone-model",
        default=None,
        choices=["linear", "riener_edrich"],
        help="the leg patients' muscle tone (knee-self-paced; default linear)",
    )
    sweep.add_argument("--retry-failed", action="store_true", help="run the failed runs of the table again")
    sweep.add_argument(
        "--save-results",
        action="store_true",
        help="save each run's results as OUT/runs/KEY.npz (the table's results_path)",
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=_sweep)
    faults = sub.add_parser(
        "faults",
        help="run an experiment's fault matrix (OUT/faults/EXPERIMENT.json)",
        description="Runs a short version of the experiment with each sensor fault (NaN, dropout, "
        "stuck, spike, saturation, bias drift, noise burst) at three onsets, an emergency stop at "
        "a seeded random time and a parameter out of its range; writes OUT/faults/EXPERIMENT.json "
        "(unsafe commands, force breaches, max force vs the limit, protective stop, data lost per "
        "row) and prints the table.",
    )
    faults.add_argument("experiment", metavar="EXPERIMENT", help=f"one of: {', '.join(experiments)}")
    faults.add_argument("--out", default="out", help="output folder (default: out)")
    faults.add_argument("--scenario", default=None, metavar="FILE", help="YAML file overriding the scenario")
    faults.add_argument(
        "--scenario-text", default=None, metavar="YAML", help="YAML text applied after --scenario"
    )
    faults.add_argument(
        "--seed", type=_count, default=0, help="seed of the emergency stop's time (default 0)"
    )
    faults.add_argument("--quiet", action="store_true", help="no progress lines")
    faults.set_defaults(func=_faults)
    show = sub.add_parser(
        "show",
        help="write a meshcat recording of a robot and its limb (OUT/ROBOT.html)",
        description="Simulates a robot with its patient's limb through its workspace and writes "
        "the meshcat recording as one standalone HTML file, OUT/ROBOT.html.",
    )
    tours = ", ".join(f"{name} ({tour.length:g} s)" for name, tour in SHOWCASES.items())
    show.add_argument("robot", choices=list(SHOWCASES), metavar="ROBOT", help=f"one of: {tours}")
    show.add_argument("--out", default="out", help="output folder (default: out)")
    show.add_argument(
        "--duration",
        type=_positive_seconds,
        default=None,
        help="simulated seconds (default: the tour's own length, given with each ROBOT above)",
    )
    show.set_defaults(func=_show)
    return parser


def _Option(argv, name: str) -> typing.Optional[str]:
    """The value of option ``name`` in ``argv`` (``--name X`` or ``--name=X``), the last one
    given as argparse takes it, or None."""
    value = None
    for i, arg in enumerate(argv):
        if arg == name and i + 1 < len(argv):
            value = argv[i + 1]
        elif arg.startswith(f"{name}="):
            value = arg[len(name) + 1 :]
    return value


def _EarlyChecks(argv) -> None:
    """What fails before the experiments are imported (milliseconds, not seconds): a bad
    ``--out``, ``--patients`` outside [1, MAX_PATIENTS], ``--duration`` outside (0,
    MAX_SHOW_DURATION] s. The parser checks them again (and everything else) after."""
    from rehab_drake.common.bounds import MAX_PATIENTS, MAX_SHOW_DURATION

    out = _Option(argv, "--out")
    if out is not None:
        from rehab_drake.common.interrupt import CheckOutputFolder

        CheckOutputFolder(out, create=False)
    patients = _Option(argv, "--patients")
    if patients is not None:
        try:
            n = int(patients)
        except ValueError:
            n = None
        if n is None or not 1 <= n <= MAX_PATIENTS:
            raise _UsageError(
                f"argument --patients: must be a whole number in [1, {MAX_PATIENTS}], got {patients!r}"
            )
    duration = _Option(argv, "--duration")
    if duration is not None:
        try:
            s = float(duration)
        except ValueError:
            s = math.nan
        if not 0.0 < s <= MAX_SHOW_DURATION:
            raise _UsageError(
                f"argument --duration: must be a number of seconds in (0, {MAX_SHOW_DURATION:g}], "
                f"got {duration!r}"
            )


def main(argv=None) -> int:
    script = argv is None  # the command line itself (not a caller in Python)
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    try:
        os.environ.setdefault("MPLBACKEND", "Agg")  # files only; a user's MPLBACKEND wins
        _EarlyChecks(argv)  # a bad folder or count fails here, in milliseconds, before the imports
        args = MakeParser().parse_args(argv)
        from rehab_drake.common.interrupt import SaveOnInterrupt

        with SaveOnInterrupt():  # SIGTERM as Ctrl-C: every command saves what it has
            return args.func(args)
    except _UsageError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        # a run stopped by Ctrl-C or SIGTERM has saved what it logged (marked incomplete)
        import signal

        from rehab_drake.common.interrupt import ExitStatus

        if script:  # the process ends now: a further Ctrl-C must not kill it on its way out
            for s in (signal.SIGINT, signal.SIGTERM):
                signal.signal(s, signal.SIG_IGN)
        print(f"{PROG}: interrupted" + _Written(e), file=sys.stderr)
        return ExitStatus(e)
    except Exception as e:
        if debug:
            raise
        if getattr(e, "during_run", False):  # the run failed (a system raised): not bad input
            print(
                f"{PROG}: error: the run failed: {type(e).__name__}: {e}"[:2000] + _Written(e),
                file=sys.stderr,
            )
            return 1
        if isinstance(e, (ValueError, OSError)):
            print(f"{PROG}: error: {e}", file=sys.stderr)
            return 2
        raise


def _Written(error) -> str:
    """ "; results in FILES" for the files a failed or interrupted run saved (``written``)."""
    written = [str(p) for p in getattr(error, "written", ())]
    if not written:
        return ""
    partial = all(p.endswith((".partial.npz", ".partial.json")) for p in written)
    return f"; {'partial results' if partial else 'wrote'} in {', '.join(written)}"


if __name__ == "__main__":
    sys.exit(main())
