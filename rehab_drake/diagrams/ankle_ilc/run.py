"""Runs paper 001's framework on the 3-PRS with the patient's foot (``RunAnkleIlc``, the
experiment's ``run``)."""

import time
import typing

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.diagrams.ankle_ilc.diagram import (
    AnkleCommandLimits,
    MakeAnkleIlcDiagram,
)
from rehab_drake.diagrams.ankle_ilc.scenario import AnkleIlcScenario, LoadAnkleIlcScenario
from rehab_drake.models.ankle_3prs.kinematics import PRISMATIC_JOINTS, PlatformPoseFromPlant
from rehab_drake.systems import (
    StopReason,
)

#: s the run goes on after the ramp to rest of a protective stop (``safety.rest_time``)
#: before it ends: the stop is latched, so it ends the session.
STOP_TAIL = 0.5


def RunAnkleIlc(
    scenario: AnkleIlcScenario = None,
    *,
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
        wall = time.perf_counter() - start
        bar(scenario.duration)
        # collected inside the try: an interrupt now still leaves with the partial results
        return _CollectResults(built, root, scenario, finished, wall)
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
