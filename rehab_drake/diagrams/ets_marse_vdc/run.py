"""Runs paper 002's experiments on the ETS-MARSE (``RunEtsMarseVdc``, the experiment's
``run``; one run: ``RunEtsMarseVdcOnce``)."""

import math
import typing

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from rehab_drake.common.results import Results
from rehab_drake.common.simulation import SimulateTo
from rehab_drake.diagrams.ets_marse_vdc.diagram import EtsCommandLimits, MakeEtsMarseVdcDiagram
from rehab_drake.diagrams.ets_marse_vdc.scenario import EtsMarseVdcScenario, LoadEtsMarseVdcScenario
from rehab_drake.limbs.arm_mass import SampleArmScales

N = 7


def RunEtsMarseVdcOnce(
    scenario: EtsMarseVdcScenario,
    controller: str = None,
    help: str = "high",
    arm_scale: float = None,
    meshcat=None,
    progress: bool = False,
    emergency_button_time: typing.Optional[float] = None,
) -> Results:
    """One simulation (see MakeEtsMarseVdcDiagram for the arguments), from the plant at rest
    at the diagram's ``q0`` (REST_POSTURE, or the wall test's line start) for
    ``scenario.run_duration``. Returns every ``log_period``: ``time``; ``q``, ``v`` (7 each);
    ``command`` [q; qdot] sent to the inner loop; ``torque`` (the inner loop's, or the PID's
    net actuation); ``p`` and ``p_command`` the grip centre of q and of the command (frame 0,
    m); with the planner ``plan`` [q_d; qdot_d] and ``p_plan``; with the sensor ``wrench``
    (the user's [m; f] at the grip centre, frame 0), ``sensor_wrench``, ``delta_q``,
    ``admittance_torque``; in the wall test ``phase``, ``refused``, ``user_force`` (world)
    ``wall_distance`` (the handle beyond the wall, m, > 0 through it), and the last hit's
    ``hit_point`` and ``reset_point`` (frame 0). With the supervisor (``scenario.safety``),
    ``command`` is its ``safe_command``, ``proposed_command`` what the planner, admittance or
    walls asked for, ``safety`` its ``status`` (SafetySupervisor.STATUS_FIELDS first) and
    ``command_lower``/``command_upper`` its workspace (rad); with ``scenario.faults``,
    ``sensed_wrench`` (the reading as its consumers got it) and ``true_wrench`` (the user's
    wrench at the grip from the true reading). ``meta`` holds the counters, the supervisor's
    stops and the speed (``realtime_rate``: simulated over wall seconds).

    Interrupted (an exception in a system, or KeyboardInterrupt), the exception leaves with
    ``partial_results``: the samples logged so far, ``meta["incomplete"]`` and ``meta["error"]``."""
    built = MakeEtsMarseVdcDiagram(scenario, controller, help, arm_scale, meshcat, emergency_button_time)
    diagram, station = built.diagram, built.station
    plant, robot = station.plant, station.robot
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    diagram.SetRandomContext(root, RandomGenerator(scenario.random_seed))
    built.SetSubject(root)
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), robot, built.q0)
    for system in (built.admittance, built.walls):
        if system is not None:
            system.SetInitialPosition(system.GetMyMutableContextFromRoot(root), built.q0)
    end = scenario.run_duration
    kind = scenario.controller if controller is None else controller
    meta = dict(experiment=scenario.experiment, controller=kind, help=help, duration=end)
    try:
        wall = SimulateTo(
            simulator,
            end,
            f"ETS-MARSE {scenario.experiment} {kind} {help}",
            progress,
            meshcat,
            scenario.record_fps,
        )
        # collected inside the try: an interrupt now still leaves with the partial results
        return _Collect(built, root, scenario, dict(meta, wall_seconds=wall, realtime_rate=end / wall))
    except BaseException as e:
        try:
            r = _Collect(built, root, scenario, meta)
            r.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500])
            e.partial_results = r
        except Exception:  # noqa: BLE001 - the original error matters more
            pass
        raise


def _Collect(built, root, scenario: EtsMarseVdcScenario, meta: dict) -> Results:
    """The Results of a run of ``built`` from its logs and its systems' counters (see
    RunEtsMarseVdcOnce)."""
    kin = built.station.kinematics
    times, logs = built.log.Read(root)
    r = Results(dict(time=times, **logs))
    state = r.pop("state")
    r["q"], r["v"] = state[:, :N], state[:, N:]
    r["p"] = np.array([kin.handle_position(q) for q in r["q"]]).reshape(-1, 3)
    r["p_command"] = np.array([kin.handle_position(q) for q in r["command"][:, :N]]).reshape(-1, 3)
    if "plan" in r:
        r["p_plan"] = np.array([kin.handle_position(q) for q in r["plan"][:, :N]]).reshape(-1, 3)
    meta = dict(meta, arm_scale=built.subject_arm.scale, arm_mass=built.subject_arm.arm_mass)
    sub = built.controller.GetMyContextFromRoot(root)
    if meta["controller"] == "vdc":
        meta.update(
            vdc_faults=built.controller.GetFaultCount(sub),
            vdc_saturated=built.controller.GetSaturationCount(sub),
            vdc_validity_limited=built.controller.GetValidityLimitCount(sub),
        )
    if built.admittance is not None:
        ctx = built.admittance.GetMyContextFromRoot(root)
        meta.update(
            admittance_limit_steps=built.admittance.GetLimitCount(ctx),
            admittance_brake_steps=built.admittance.GetBrakeCount(ctx),
            admittance_faults=built.admittance.GetFaultCount(ctx),
        )
    if built.walls is not None:
        ctx = built.walls.GetMyContextFromRoot(root)
        meta.update(
            wall_hits=built.walls.GetHitCount(ctx),
            wall_faults=built.walls.GetFaultCount(ctx),
        )
        r["hit_point"] = built.walls.GetHitPoint(ctx)
        r["reset_point"] = built.walls.GetResetPoint(ctx)
        wall_ = scenario.walls.wall
        r["wall_distance"] = (r["p"] - np.asarray(wall_.point)) @ np.asarray(wall_.normal)
        r["command_wall_distance"] = (r["p_command"] - np.asarray(wall_.point)) @ np.asarray(wall_.normal)
        r["phase"] = r["phase"][:, 0].astype(int)
        r["refused"] = r["refused"][:, 0]
    meta.update(safety_enabled=scenario.safety.enabled, force_limit_N=scenario.safety.limit)
    if built.supervisor is not None:
        ctx = built.supervisor.GetMyContextFromRoot(root)
        stopped = built.supervisor.IsStopped(ctx)
        r["command_lower"], r["command_upper"] = EtsCommandLimits(scenario, kin)
        meta.update(
            safety_stops=built.supervisor.GetStopCount(ctx),
            safety_blocked=built.supervisor.GetBlockedCount(ctx),
            safety_reason=built.supervisor.GetReason(ctx).label,
            safety_stop_time=built.supervisor.GetStopTime(ctx) if stopped else math.nan,
        )
    meta["logged_samples"] = int(len(times))
    r.meta.update(meta)
    return r


def ComparisonSubjects(scenario: EtsMarseVdcScenario) -> np.ndarray:
    """The comparison's arm-mass scales, one per subject (seeded by ``random_seed``)."""
    c = scenario.comparison
    return SampleArmScales(scenario.random_seed, c.subjects, c.spread)


def RunEtsMarseVdc(scenario: EtsMarseVdcScenario = None, *, meshcat=None, progress: bool = False) -> Results:
    """Runs ``scenario``'s experiment (default the packaged Fig. 10). Returns its Results:
    passive and walls, the one run's (``RunEtsMarseVdcOnce``); band and comparison, one
    Results of named parts (``Results.FromParts``; ``results.Parts()`` takes them apart):
    band ``high`` and ``low``; comparison ``<controller>_<subject>`` for every controller
    and subject (subject index from 0, its scale in the part's ``meta["arm_scale"]``).
    ``meshcat`` records the (first) run.

    Interrupted (an exception in a system, KeyboardInterrupt, ``Terminated``), the
    exception leaves with ``partial_results``: the finished parts and the interrupted
    one's samples so far, ``meta["incomplete"]``."""
    scenario = LoadEtsMarseVdcScenario() if scenario is None else scenario
    if scenario.experiment not in ("band", "comparison"):
        return RunEtsMarseVdcOnce(scenario, meshcat=meshcat, progress=progress)
    if scenario.experiment == "band":
        plan = [("high", dict(help="high", meshcat=meshcat)), ("low", dict(help="low"))]
    else:
        plan = [
            (f"{kind}_{i}", dict(controller=kind, arm_scale=float(scale)))
            for i, scale in enumerate(ComparisonSubjects(scenario))
            for kind in scenario.comparison.controllers
        ]
    parts = {}
    for name, kwargs in plan:
        try:
            parts[name] = RunEtsMarseVdcOnce(scenario, progress=progress, **kwargs)
        except BaseException as e:
            partial = getattr(e, "partial_results", None)
            if partial is not None:
                parts[name] = partial
            e.partial_results = Results.FromParts(
                parts, meta=dict(incomplete=True, error=f"{type(e).__name__}: {e}"[:500], interrupted_in=name)
            )
            raise
    return Results.FromParts(parts)
