"""The H-MAN path experiment in the fault matrix (``rehab-drake faults hman-path``,
``rehab_drake.diagrams.faults``): its short run, the faults the measured human force gets
(a table of data, ``HMAN_FAULTS``), their onsets and the measures of a trial
(``HmanFaultHooks``)."""

import dataclasses as dc

import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.faults import CommandsSafe, FirstProtectiveStop, MeasuredTrial, RunOrPartial
from rehab_drake.diagrams.hman_path.metrics import EffortClampEpisodes
from rehab_drake.diagrams.hman_path.run import RunHmanPath
from rehab_drake.diagrams.hman_path.scenario import HmanPathScenario
from rehab_drake.diagrams.registry import FaultHooks
from rehab_drake.systems import (
    FaultRow,
)

#: The short version's cycles: the start from rest, a wrap of the learner's memory each
#: second, time for a 2 s fault begun at 3 s to act (5 s, the learner's first five cycles).
FAULT_TRIAL_CYCLES = 5


def HmanFaultScenario(scenario: HmanPathScenario, faults) -> HmanPathScenario:
    """The fault matrix's short version of ``scenario``: the single run (``study: single``)
    of ``FAULT_TRIAL_CYCLES`` cycles (fewer if the scenario has fewer), logged every control
    step (so every sample of the force and the command is measured), with ``faults``."""
    return dc.replace(
        scenario,
        study="single",
        cycles=min(scenario.cycles, FAULT_TRIAL_CYCLES),
        log_period=scenario.time_step,
        faults=tuple(faults),
    )


def PrepareHmanFaultTrials(scenario: HmanPathScenario):
    """Nothing is shared: the experiment has no offline fit (the learner starts empty)."""
    return None


def RunHmanFaultTrial(scenario: HmanPathScenario, prepared=None, emergency_button_time=None) -> Results:
    """``RunHmanPath`` headless; an exception in a system ends the run early and what was
    logged is returned with ``meta["incomplete"]`` and ``meta["error"]``."""
    return RunOrPartial(RunHmanPath, scenario, emergency_button_time=emergency_button_time)


#: The fault of each type the measured f_h gets in the matrix (``FaultRow``'s table;
#: channels [x, y]): NaN for 0.5 s, a 1 s dropout, stuck at 0 N for 1 s, a 300 N spike on x
#: for 50 ms, clipped at 1 N for 2 s (a sensor whose range is too small for the task: the
#: assistive mode's -2 N cannot be read), a bias drifting at 100 N/s on x for 2 s (the stop
#: force, 112 N, within 1.2 s) and a 1 s burst of 30 N noise on both axes.
HMAN_FAULTS = {
    "nan": dict(duration=0.5),
    "dropout": dict(duration=1.0),
    "stuck": dict(duration=1.0, magnitude=0.0),
    "spike": dict(duration=0.05, magnitude=300.0, channels=(0,)),
    "saturation": dict(duration=2.0, magnitude=1.0),
    "bias_drift": dict(duration=2.0, magnitude=100.0, channels=(0,)),
    "noise_burst": dict(duration=1.0, magnitude=30.0),
}


def HmanSensorFault(fault_type: str, onset: float):
    """The faults (SensorFault) of ``fault_type`` from ``onset`` s, as ``HMAN_FAULTS`` says."""
    return FaultRow(fault_type, onset, HMAN_FAULTS)


def MeasureHmanFaultTrial(r) -> dict:
    """The fault matrix's measures of a ``RunHmanFaultTrial`` results object (see
    ``FaultHooks.measure``): ``unsafe_commands`` the samples in which what was sent on was
    not safe: the reference the controller tracked (``X_ref``, or X_d without the
    supervisor) non-finite or outside the workspace (``command_lower``/``command_upper``),
    or the force to the plant (u, clamped to the effort limit) non-finite;
    ``force_breaches`` the samples of the arm's true force |f_h| (before any injected fault)
    over the hand's limit; the first protective stop; ``reversals`` the episodes of the
    experiment's own reaction, the effort clamp (``EffortClampEpisodes``), and their start
    times."""
    reference = r["X_ref"] if "X_ref" in r else r["X_d"]
    X = np.asarray(reference, float)[:, :2]
    lower, upper = r["command_lower"], r["command_upper"]
    ok = CommandsSafe(X, lower, upper, reference, r["u"])
    return MeasuredTrial(
        ok,
        np.linalg.norm(np.asarray(r["f_h"], float), axis=1),
        float(r.meta["force_limit_N"]),
        FirstProtectiveStop(r),
        [a for a, _ in EffortClampEpisodes(r)],
        len(r["time"]),
    )


def HmanFaultOnsets(r) -> list:
    """Onsets from a fault-free short run: during the first episode of the experiment's own
    reaction, the actuators' effort clamp (the start from rest: the reference moves off at
    0.63 m/s while the handle stands, and the controller asks more than 50 N; its middle,
    0.02 s if there is none), in the middle of a cycle (2.5 s) and at a wrap of the
    learner's memory (3 s, the fade to the new cycle's memory)."""
    episodes = EffortClampEpisodes(r)
    first = 0.5 * (episodes[0][0] + episodes[0][1]) if episodes else 0.02
    end = float(r.time[-1])
    return [round(first, 3), round(min(2.5, 0.5 * end), 2), round(min(3.0, end - 1.0), 2)]


def HmanFaultHooks():
    """The H-MAN path experiment's FaultHooks (``rehab-drake faults hman-path``)."""
    return FaultHooks(
        prepare=PrepareHmanFaultTrials,
        short_scenario=HmanFaultScenario,
        run=RunHmanFaultTrial,
        measure=MeasureHmanFaultTrial,
        fault=HmanSensorFault,
        onsets=HmanFaultOnsets,
        bad_parameter="workspace_margin: 0.2",
    )
