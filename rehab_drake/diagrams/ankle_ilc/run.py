"""Runs paper 001's framework on the 3-PRS with the patient's foot (``RunAnkleIlc``), the
command line's run to files (``RunAnkleIlcToFiles``) and the fault matrix's hooks
(``AnkleIlcFaultHooks``)."""

import dataclasses as dc
import time
import typing
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.diagrams.ankle_ilc.diagram import (
    AnkleCommandLimits,
    FitAnkleExerciseDmp,
    MakeAnkleIlcDiagram,
)
from rehab_drake.diagrams.ankle_ilc.scenario import AnkleIlcScenario, LoadAnkleIlcScenario
from rehab_drake.models.ankle_3prs.kinematics import PRISMATIC_JOINTS, PlatformPoseFromPlant
from rehab_drake.systems.fault_injection import FaultRow
from rehab_drake.systems.safety_supervisor import StopReason

#: s the run goes on after the ramp to rest of a protective stop (``safety.rest_time``)
#: before it ends: the stop is latched, so it ends the session.
STOP_TAIL = 0.5


def RunAnkleIlc(
    scenario: AnkleIlcScenario = None,
    meshcat=None,
    progress: bool = False,
    dmp_model=None,
    emergency_button_time: typing.Optional[float] = None,
    fault_logs: bool = False,
) -> Results:
    """Runs ``scenario`` (default the packaged ``ankle_ilc.yaml``) from the robot's home pose
    until the DMP's last repetition ends (a short tail after it). Returns the logged signals
    every 10 ms (``time``; ``phase``, ``q_dmp``, ``q_c``, ``offset``, ``error_norm``,
    ``repetition``, ``force`` and ``force_error`` per degree of freedom [z, beta, gamma];
    ``pose_command`` after the workspace clamp, ``joint_command`` after the emergency stop,
    ``estop_mode``, ``button``, ``nu``; the measured ``joints`` q1, q6, q8 and ``pose``; with
    the supervisor ``safety``, its status per sample (SafetySupervisor.STATUS_FIELDS first),
    and ``safe_command``, the [q; q_dot] the joint control got; with faults
    ``sensed_wrench``; ``ilc_weights``, the memory's offset weights (M, 3) at the end;
    ``command_lower``/``command_upper``, the supervisor's joint limits) and in
    ``meta`` the counts of every safety action and the run's speed.

    A protective stop (latched, never reset here) ends the session: the run goes on
    ``safety.rest_time`` + ``STOP_TAIL`` s after it (the platform comes to rest) and ends,
    with ``meta["protective_stop"]`` its reason's label (``"none"`` without a stop) and
    ``meta["stop_time_s"]``. ``dmp_model`` (default fitted from the scenario),
    ``emergency_button_time`` and ``fault_logs`` go to ``MakeAnkleIlcDiagram``.

    Interrupted (an exception in a system, or KeyboardInterrupt), the exception leaves with
    ``partial_results``: what was logged up to there, ``meta["incomplete"] = True``."""
    scenario = LoadAnkleIlcScenario() if scenario is None else scenario
    built = MakeAnkleIlcDiagram(
        scenario,
        dmp_model=dmp_model,
        meshcat=meshcat,
        emergency_button_time=emergency_button_time,
        fault_logs=fault_logs,
    )
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    built.diagram.SetRandomContext(root, RandomGenerator(scenario.random_seed))
    limit = end = scenario.run_limit
    bar = Progress("ankle ILC", scenario.duration, progress)
    if meshcat is not None:
        meshcat.StartRecording(
            frames_per_second=scenario.record_fps, set_visualizations_while_recording=False
        )
    start = time.perf_counter()
    dmp_context = built.dmp.GetMyContextFromRoot(root)
    supervisor = built.supervisor
    supervisor_context = None if supervisor is None else supervisor.GetMyContextFromRoot(root)
    finished = False
    try:
        simulator.Initialize()
        while root.get_time() < end - 1e-9:
            simulator.AdvanceTo(min(root.get_time() + 1.0, end))
            if root.get_time() < scenario.duration:
                bar(root.get_time())
            if built.dmp.IsFinished(dmp_context):
                finished = True
                simulator.AdvanceTo(root.get_time() + 0.5)  # the last boundary reaches the memory
                break
            if end == limit and supervisor is not None and supervisor.IsStopped(supervisor_context):
                stop = supervisor.GetStopTime(supervisor_context)
                end = min(limit, stop + scenario.safety.rest_time + STOP_TAIL)
    except BaseException as e:
        try:
            e.partial_results = _CollectResults(built, root, scenario, finished, time.perf_counter() - start)
            e.partial_results.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500])
        except Exception:  # noqa: BLE001 - the original error matters more
            pass
        raise
    finally:
        if meshcat is not None:
            meshcat.StopRecording()
    wall = time.perf_counter() - start
    bar(scenario.duration)
    return _CollectResults(built, root, scenario, finished, wall)


def _CollectResults(built, root, scenario: AnkleIlcScenario, finished: bool, wall: float) -> Results:
    """The run's Results from its loggers and its systems' counts (see ``RunAnkleIlc``). A
    run interrupted while the loggers publish one instant may leave some with one sample
    more than others: all are cut to the shortest, so every signal has the same times."""
    r = Results()
    logs = {name: logger.FindLog(root) for name, logger in built.loggers.items()}
    T = min(log.num_samples() for log in logs.values())
    for name, log in logs.items():
        r["time"] = log.sample_times()[:T]
        if name != "plant_state":
            r[name] = log.data().T[:T].copy()
    station = built.station
    plant, robot = station.plant, station.robot
    states = logs["plant_state"].data().T[:T]
    rows = [plant.GetJointByName(n, robot).position_start() for n in PRISMATIC_JOINTS]
    r["joints"] = states[:, rows]
    plant_context = plant.CreateDefaultContext()
    poses = np.empty((states.shape[0], 3))
    for k, x in enumerate(states):
        plant.SetPositions(plant_context, x[: plant.num_positions()])
        poses[k] = PlatformPoseFromPlant(plant, plant_context, robot)[0]
    r["pose"] = poses
    for name in ("repetition", "estop_mode"):
        r[name] = r[name][:, 0].astype(int)
    ilc_context = built.ilc.GetMyContextFromRoot(root)
    r["ilc_weights"] = built.ilc.GetWeights(ilc_context)
    r["command_lower"], r["command_upper"] = AnkleCommandLimits(scenario, station)
    command_context = built.command.GetMyContextFromRoot(root)
    dmp_context = built.dmp.GetMyContextFromRoot(root)
    simulated = float(root.get_time())
    sensor = scenario.sensor
    r.meta.update(
        finished=finished,
        simulated_s=simulated,
        wall_s=float(wall),
        realtime_factor=float(simulated / wall) if wall > 0 else 0.0,
        ilc_faults=built.ilc.GetFaultCount(ilc_context),
        ilc_clips=built.ilc.GetClipCount(ilc_context),
        workspace_clamps=built.command.GetClampCount(command_context),
        rate_limits=built.command.GetRateLimitCount(command_context),
        command_faults=built.command.GetFaultCount(command_context),
        dmp_faults=built.dmp.GetFaultCount(dmp_context),
        estop_faults=built.estop.GetFaultCount(built.estop.GetMyContextFromRoot(root)),
        plant_time_step=float(plant.time_step()),
        safety_enabled=bool(scenario.safety.enabled),
        force_limit_N=float(scenario.safety.limit),
        protective_stop="none",
        safety_stops=0,
        settle_time=float(scenario.settle_time),
        tare_end_s=float(sensor.tare_start + sensor.tare_samples * sensor.time_step) if sensor.tare else 0.0,
    )
    if built.supervisor is not None:
        context = built.supervisor.GetMyContextFromRoot(root)
        stops = built.supervisor.GetStopCount(context)
        r.meta.update(safety_stops=stops, safety_blocked=built.supervisor.GetBlockedCount(context))
        if stops:
            stopped = np.flatnonzero(r["safety"][:, 0] == 1.0)
            r.meta["protective_stop"] = StopReason(int(r["safety"][stopped[0], 1])).label
            r.meta["stop_time_s"] = float(r["time"][stopped[0]])
    return r


def RunAnkleIlcToFiles(scenario: AnkleIlcScenario, out, record: bool = True, progress: bool = False) -> str:
    """What ``rehab-drake simulate ankle-ilc`` does: runs the scenario and writes
    ``out/ankle_ilc/``: ``results.npz``, the figures and, when ``record``, the meshcat
    recording. Returns the one-screen summary."""
    from rehab_drake.common.visualization import MakeMeshcat, SaveRecording
    from rehab_drake.diagrams.ankle_ilc.figures import WriteAnkleIlcFigures
    from rehab_drake.diagrams.ankle_ilc.metrics import FormatAnkleIlcSummary, MeasureAnkleIlc

    out = Path(out) / "ankle_ilc"
    meshcat = MakeMeshcat() if record else None
    r = RunAnkleIlc(scenario, meshcat=meshcat, progress=progress)
    metrics = MeasureAnkleIlc(r, scenario)
    files = [r.save(out / "results.npz")]
    files += WriteAnkleIlcFigures(r, scenario, metrics, out)
    if meshcat is not None:
        files.append(SaveRecording(meshcat, out / "recording.html"))
    return FormatAnkleIlcSummary(r, metrics, files)


# -- the fault matrix (rehab_drake.diagrams.faults) ---------------------------------------------
#: Repetitions of the short version: the first adapts (its force passes the threshold, eq.
#: 15 holds the phase), the second runs with the offset learned from it.
FAULT_TRIAL_REPETITIONS = 2


def AnkleIlcFaultScenario(scenario: AnkleIlcScenario, faults) -> AnkleIlcScenario:
    """The fault matrix's short version of ``scenario``: its first ``FAULT_TRIAL_REPETITIONS``
    repetitions (47.5 s on the default exercise), with ``faults`` injected."""
    dmp = dc.replace(scenario.dmp, repetitions=min(scenario.dmp.repetitions, FAULT_TRIAL_REPETITIONS))
    return dc.replace(scenario, dmp=dmp, faults=tuple(faults))


def PrepareAnkleIlcFaultTrials(scenario: AnkleIlcScenario):
    """What every row of the fault matrix shares: the exercise's DMP (``FitAnkleExerciseDmp``)."""
    return FitAnkleExerciseDmp(scenario)


def RunAnkleIlcFaultTrial(scenario: AnkleIlcScenario, prepared, emergency_button_time=None) -> Results:
    """``scenario`` (its faults injected) with the DMP ``prepared``, headless, logging what
    the matrix measures (``MakeAnkleIlcDiagram``'s ``fault_logs``: ``wrench``, the sensor's
    reading before the fault, and ``contact_wrench``, its unfiltered twin). Returns the
    Results of ``RunAnkleIlc`` with ``meta["logged_samples"]`` and ``meta["duration"]`` (the
    simulated time). An exception in a system ends the run early: what was logged is
    returned with ``meta["incomplete"]`` and ``meta["error"]``."""
    try:
        r = RunAnkleIlc(
            scenario, dmp_model=prepared, emergency_button_time=emergency_button_time, fault_logs=True
        )
    except Exception as e:  # noqa: BLE001 - a fault's outcome, recorded
        r = getattr(e, "partial_results", None)
        if r is None:
            raise
    r.meta.update(logged_samples=int(len(r["time"])), duration=float(r.meta["simulated_s"]))
    return r


def AnkleIlcSensorFault(fault_type: str, onset: float):
    """The fault of each type the ankle's force/torque sensor gets in the matrix (wrench
    channels [m_x, m_y, m_z, f_x, f_y, f_z]): NaN for 0.5 s, a 2 s dropout, stuck at 0 for
    2 s (every channel), a 300 N spike on f_z for 50 ms, the reading clipped for 3 s at 4 N
    (forces) and 1 N m (moments), below every threshold of the memory (a sensor whose
    range is far too small: it hides the force from the memory and the supervisor alike),
    a bias drifting at 100 N/s on f_z for 5 s, and a 1 s burst of 30 N (3 N m) noise: the
    same spike, drift and burst as the knee's sensor gets."""
    forces, moments = (3, 4, 5), (0, 1, 2)
    table = {
        "nan": dict(duration=0.5),
        "dropout": dict(duration=2.0),
        "stuck": dict(duration=2.0, magnitude=0.0),
        "spike": dict(duration=0.05, magnitude=300.0, channels=(5,)),
        "saturation": (
            dict(duration=3.0, magnitude=4.0, channels=forces),
            dict(duration=3.0, magnitude=1.0, channels=moments),
        ),
        "bias_drift": dict(duration=5.0, magnitude=100.0, channels=(5,)),
        "noise_burst": (
            dict(duration=1.0, magnitude=30.0, channels=forces),
            dict(duration=1.0, magnitude=3.0, channels=moments),
        ),
    }
    return FaultRow(fault_type, onset, table)


def AnkleIlcFaultOnsets(r) -> list:
    """Onsets from a fault-free short run: 1 s into the exercise (before the force passes the
    threshold), the middle of the first phase stop (eq. 15 holding the phase while the force
    passes the threshold: the adaptation; the exercise's start + 5 s if there is none) and
    2 s into the second repetition (the learned offset in use; 3 s before the end with one
    repetition)."""
    t = np.asarray(r["time"], float)
    begin = float(r.meta.get("settle_time", 1.5))
    from rehab_drake.diagrams.ankle_ilc.metrics import PhaseStops

    stops = PhaseStops(r)
    adapting = 0.5 * (stops[0][0] + stops[0][1]) if stops else begin + 5.0
    boundaries = t[np.flatnonzero(np.diff(np.asarray(r["repetition"])) > 0) + 1]
    end = float(t[-1])
    later = float(boundaries[0]) + 2.0 if boundaries.size and boundaries[0] + 2.0 < end - 1.0 else end - 3.0
    return [round(begin + 1.0, 2), round(adapting, 2), round(later, 2)]


def AnkleIlcFaultHooks():
    """The ankle experiment's FaultHooks (``rehab-drake faults ankle-ilc``)."""
    from rehab_drake.diagrams.ankle_ilc.metrics import MeasureAnkleIlcFaultTrial
    from rehab_drake.diagrams.registry import FaultHooks

    return FaultHooks(
        prepare=PrepareAnkleIlcFaultTrials,
        short_scenario=AnkleIlcFaultScenario,
        run=RunAnkleIlcFaultTrial,
        measure=MeasureAnkleIlcFaultTrial,
        fault=AnkleIlcSensorFault,
        onsets=AnkleIlcFaultOnsets,
        bad_parameter="safety: {stop_fraction: 1.5}",
    )
