"""Runs paper 003's path control on the H-MAN (``RunHmanPath``), the command line's run to
files (``RunHmanPathToFiles``) and the fault matrix's trials (``HmanFaultHooks``)."""

import dataclasses as dc
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from rehab_drake.common.results import Results
from rehab_drake.common.simulation import SimulateTo
from rehab_drake.diagrams.hman_path.diagram import MakeHmanPathDiagram
from rehab_drake.diagrams.hman_path.scenario import HmanPathScenario, LoadHmanPathScenario


def RunHmanPath(
    scenario: HmanPathScenario = None,
    meshcat=None,
    progress: bool = False,
    emergency_button_time=None,
    reset_time=None,
) -> Results:
    """Runs ``scenario`` (default the packaged ``hman_path.yaml``) from the handle at rest at
    the circle's start for ``scenario.cycles`` cycles of the robot's circle. Returns the
    signals every ``log_period`` (``time``; ``X``, ``Xdot``, ``X_d`` [X_d, Xdot_d] (4),
    ``X_od``, ``rotation``, ``e`` (the controller's error against X_d), ``e_path`` (against
    the circle), ``contouring_error``, ``f_h`` (the arm's true force), ``f_d``, ``u``, ``u1``,
    ``K``, ``D``; with the learner ``offset``, ``force_error``, ``cycle_rms``, ``learning``;
    with the supervisor ``X_ref`` [X_r, V_r] (the reference the controller tracked: X_d but
    on a stop) and ``safety`` (its ``status``, SafetySupervisor.STATUS_FIELDS first); with
    faults ``f_h_sensed``, the force as measured), ``f_ht`` the human's tangential force
    m . f_h, ``cycle`` the robot's cycle (from the time), ``command_lower`` and
    ``command_upper`` (the workspace the reference must stay in), and in ``meta`` the counts
    of the safety actions (``learner_faults`` counts the samples the learner rejected, the
    ones withheld from it during a stop among them; with the supervisor ``safety_stops``,
    ``safety_blocked``, ``safety_resets``) and the run's speed. ``emergency_button_time``
    and ``reset_time`` (s) as MakeHmanPathDiagram takes them.

    An exception in a system ends the run: it leaves with ``partial_results``, the signals
    logged so far (``meta["incomplete"]``, ``meta["error"]``)."""
    scenario = LoadHmanPathScenario() if scenario is None else scenario
    built = MakeHmanPathDiagram(scenario, meshcat, emergency_button_time, reset_time)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    built.diagram.SetRandomContext(root, RandomGenerator(scenario.random_seed))
    end = scenario.duration
    try:
        wall = SimulateTo(
            simulator,
            end,
            f"H-MAN path {scenario.mode} {scenario.controller}",
            progress,
            meshcat,
            scenario.record_fps,
        )
    except Exception as e:
        partial = _Results(built, root, scenario)
        partial.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500], wall_s=float("nan"))
        e.partial_results = partial
        raise
    r = _Results(built, root, scenario)
    r.meta.update(wall_s=float(wall), realtime_factor=float(root.get_time() / wall))
    return r


def _Results(built, root, scenario: HmanPathScenario) -> Results:
    """The logged signals and the counts of a run (see ``RunHmanPath``)."""
    times, logs = built.log.Read(root)
    r = Results(dict(time=times, **logs))
    R = r["rotation"]
    r["f_ht"] = R[:, 0] * r["f_h"][:, 0] + R[:, 1] * r["f_h"][:, 1]
    r["cycle"] = np.minimum(np.floor(r["time"] / scenario.period + 1e-9), scenario.cycles - 1).astype(int)
    controller = built.controller.GetMyContextFromRoot(root)
    meta = dict(
        mode=scenario.mode,
        controller=scenario.controller,
        desired_force=float(scenario.desired_force),
        period=float(scenario.period),
        simulated_s=float(root.get_time()),
        controller_faults=built.controller.GetFaultCount(controller),
        gain_limits=built.controller.GetLimitCount(controller),
        learner_faults=0,
        learner_clips=0,
        learner_stops=0,
    )
    if built.learner is not None:
        learner = built.learner.GetMyContextFromRoot(root)
        meta.update(
            learner_faults=built.learner.GetFaultCount(learner),
            learner_clips=built.learner.GetClipCount(learner),
            learner_stops=built.learner.GetStopCount(learner),
            learner_stop_message=built.learner.GetStopMessage(learner),
        )
    plant, robot = built.station.plant, built.station.robot
    lower, upper = built.workspace
    r["command_lower"], r["command_upper"] = np.asarray(lower), np.asarray(upper)
    meta.update(
        logged_samples=int(len(times)),
        duration=float(scenario.duration),
        safety_enabled=bool(scenario.safety.enabled),
        force_limit_N=float(scenario.safety.limit),
        effort_limit_N=float(
            max(plant.get_joint_actuator(a).effort_limit() for a in plant.GetJointActuatorIndices(robot))
        ),
    )
    if built.supervisor is not None:
        supervisor = built.supervisor.GetMyContextFromRoot(root)
        meta.update(
            safety_stops=built.supervisor.GetStopCount(supervisor),
            safety_blocked=built.supervisor.GetBlockedCount(supervisor),
            safety_resets=built.supervisor.GetResetCount(supervisor),
        )
    r.meta.update(meta)
    return r


def RunHmanPathToFiles(scenario: HmanPathScenario, out, record: bool = True, progress: bool = False) -> str:
    """What ``rehab-drake simulate hman-path`` does: runs the scenario and writes
    ``out/hman_path/``: ``results_<mode>_<controller>.npz``, the figure and, when ``record``,
    the meshcat recording. Returns the one-screen summary."""
    from rehab_drake.common.visualization import MakeMeshcat, SaveRecording
    from rehab_drake.diagrams.hman_path.figures import WriteHmanPathFigures
    from rehab_drake.diagrams.hman_path.metrics import FormatHmanPathSummary, MeasureHmanPath

    out = Path(out) / "hman_path"
    tag = f"{scenario.mode}_{scenario.controller}"
    meshcat = MakeMeshcat() if record else None
    r = RunHmanPath(scenario, meshcat=meshcat, progress=progress)
    metrics = MeasureHmanPath(r, scenario)
    files = [r.save(out / f"results_{tag}.npz")]
    files += WriteHmanPathFigures(r, scenario, metrics, out)
    if meshcat is not None:
        files.append(SaveRecording(meshcat, out / f"recording_{tag}.html"))
    return FormatHmanPathSummary(r, metrics, files)


# -- the fault matrix (rehab_drake.diagrams.faults) -------------------------------------------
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
    try:
        return RunHmanPath(scenario, emergency_button_time=emergency_button_time)
    except Exception as e:  # noqa: BLE001 - a fault's outcome, recorded
        partial = getattr(e, "partial_results", None)
        if partial is None:
            raise
        return partial


def HmanSensorFault(fault_type: str, onset: float):
    """The fault of each type the measured f_h gets in the matrix (channels [x, y]): NaN
    for 0.5 s, a 1 s dropout, stuck at 0 N for 1 s, a 300 N spike on x for 50 ms, clipped
    at 1 N for 2 s (a sensor whose range is too small for the task: the assistive mode's
    -2 N cannot be read), a bias drifting at 100 N/s on x for 2 s (the stop force, 112 N,
    within 1.2 s) and a 1 s burst of 30 N noise on both axes."""
    from rehab_drake.systems.fault_injection import FaultRow

    table = {
        "nan": dict(duration=0.5),
        "dropout": dict(duration=1.0),
        "stuck": dict(duration=1.0, magnitude=0.0),
        "spike": dict(duration=0.05, magnitude=300.0, channels=(0,)),
        "saturation": dict(duration=2.0, magnitude=1.0),
        "bias_drift": dict(duration=2.0, magnitude=100.0, channels=(0,)),
        "noise_burst": dict(duration=1.0, magnitude=30.0),
    }
    return FaultRow(fault_type, onset, table)


def HmanFaultOnsets(r) -> list:
    """Onsets from a fault-free short run: during the first episode of the experiment's own
    reaction, the actuators' effort clamp (the start from rest: the reference moves off at
    0.63 m/s while the handle stands, and the controller asks more than 50 N; its middle,
    0.02 s if there is none), in the middle of a cycle (2.5 s) and at a wrap of the
    learner's memory (3 s, the fade to the new cycle's memory)."""
    from rehab_drake.diagrams.hman_path.metrics import EffortClampEpisodes

    episodes = EffortClampEpisodes(r)
    first = 0.5 * (episodes[0][0] + episodes[0][1]) if episodes else 0.02
    end = float(r.time[-1])
    return [round(first, 3), round(min(2.5, 0.5 * end), 2), round(min(3.0, end - 1.0), 2)]


def HmanFaultHooks():
    """The H-MAN path experiment's FaultHooks (``rehab-drake faults hman-path``)."""
    from rehab_drake.diagrams.hman_path.metrics import MeasureHmanFaultTrial
    from rehab_drake.diagrams.registry import FaultHooks

    return FaultHooks(
        prepare=PrepareHmanFaultTrials,
        short_scenario=HmanFaultScenario,
        run=RunHmanFaultTrial,
        measure=MeasureHmanFaultTrial,
        fault=HmanSensorFault,
        onsets=HmanFaultOnsets,
        bad_parameter="workspace_margin: 0.2",
    )
