"""Runs paper 002's experiments on the ETS-MARSE (``RunEtsMarseVdc``, one run:
``RunEtsMarseVdcOnce``), the command line's run to files (``RunEtsMarseVdcToFiles``) and the
fault matrix's hooks (``EtsFaultHooks``)."""

import dataclasses as dc
import math
import typing
from pathlib import Path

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
    except BaseException as e:
        try:
            r = _Collect(built, root, scenario, meta)
            r.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500])
            e.partial_results = r
        except Exception:  # noqa: BLE001 - the original error matters more
            pass
        raise
    meta.update(wall_seconds=wall, realtime_rate=end / wall)
    return _Collect(built, root, scenario, meta)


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


def RunEtsMarseVdc(scenario: EtsMarseVdcScenario = None, meshcat=None, progress: bool = False) -> dict:
    """Runs ``scenario``'s experiment (default the packaged Fig. 10). Returns {name: Results}:
    passive and walls ``{"run": ...}``; band ``{"high": ..., "low": ...}``; comparison
    ``{"<controller>_<subject>": ...}`` for every controller and subject (subject index from
    0, its scale in ``meta["arm_scale"]``). ``meshcat`` records the (first) run."""
    scenario = LoadEtsMarseVdcScenario() if scenario is None else scenario
    if scenario.experiment == "band":
        return {
            "high": RunEtsMarseVdcOnce(scenario, help="high", meshcat=meshcat, progress=progress),
            "low": RunEtsMarseVdcOnce(scenario, help="low", progress=progress),
        }
    if scenario.experiment == "comparison":
        runs = {}
        for i, scale in enumerate(ComparisonSubjects(scenario)):
            for kind in scenario.comparison.controllers:
                runs[f"{kind}_{i}"] = RunEtsMarseVdcOnce(
                    scenario, kind, arm_scale=float(scale), progress=progress
                )
        return runs
    return {"run": RunEtsMarseVdcOnce(scenario, meshcat=meshcat, progress=progress)}


def RunEtsMarseVdcToFiles(
    scenario: EtsMarseVdcScenario, out, record: bool = True, progress: bool = False
) -> str:
    """What ``rehab-drake simulate ets-marse-vdc`` does: runs the scenario and writes
    ``out/ets_marse/``: ``results_<experiment>[_<run>].npz``, the figures (PNG) and, for the
    wall test when ``record``, the meshcat recording ``recording_walls_mode<m>.html``.
    Returns the summary (the comparison's table among it)."""
    from rehab_drake.common.visualization import MakeMeshcat, SaveRecording
    from rehab_drake.diagrams.ets_marse_vdc.figures import WriteEtsMarseVdcFigures
    from rehab_drake.diagrams.ets_marse_vdc.metrics import FormatEtsMarseVdcSummary, MeasureEtsMarseVdc

    out = Path(out) / "ets_marse"
    tag = scenario.experiment if scenario.experiment != "walls" else f"walls_mode{scenario.walls.mode}"
    meshcat = MakeMeshcat() if record and scenario.experiment == "walls" else None
    runs = RunEtsMarseVdc(scenario, meshcat=meshcat, progress=progress)
    metrics = MeasureEtsMarseVdc(runs, scenario)
    files = [r.save(out / f"results_{tag}_{name}.npz") for name, r in runs.items()]
    files += WriteEtsMarseVdcFigures(runs, scenario, metrics, out)
    if meshcat is not None:
        files.append(SaveRecording(meshcat, out / f"recording_{tag}.html"))
    return FormatEtsMarseVdcSummary(runs, metrics, scenario, files)


# -- the fault matrix (rehab_drake.diagrams.faults) --------------------------------------------
#: The fault matrix's short run: Fig. 14's wall test (active mode, eq. 27; wall mode 1) with the
#: user's script compressed: the push from 0.2 s (the wall hit at about 0.76 s), the hold at
#: the wall, the pull back from 2.0 s, on to line_end from 2.5 s, the end at 3.0 s.
FAULT_WALLS = dict(mode=1, push_start=0.2, release_time=2.0, continue_time=2.5, duration=3.0)


def EtsFaultScenario(scenario: EtsMarseVdcScenario, faults) -> EtsMarseVdcScenario:
    """The fault matrix's short version of ``scenario``: the wall test (``FAULT_WALLS``), where
    the sensor matters most: in active mode the sensed force is the only thing that moves the
    robot (the admittance integrates it into the command), and the wall's refusal is the
    experiment's own safe reaction. A ``duration`` > 0 in ``scenario`` shortens it further
    (tests). Logged every control step (``log_period`` = ``time_step``), so every command sent
    and every sample of the force is measured; ``faults`` injected."""
    walls = dc.replace(scenario.walls, **FAULT_WALLS)
    return dc.replace(
        scenario,
        experiment="walls",
        walls=walls,
        duration=scenario.duration,
        log_period=scenario.time_step,
        faults=tuple(faults),
    )


def PrepareEtsFaultTrials(scenario: EtsMarseVdcScenario):
    """What every row shares: nothing (the wall test has no offline fit). Returns None."""
    return None


def RunEtsFaultTrial(scenario: EtsMarseVdcScenario, prepared=None, emergency_button_time=None) -> Results:
    """The short wall test of ``scenario`` (``EtsFaultScenario``), headless, the emergency
    button pressed at ``emergency_button_time`` s (None: never). Returns RunEtsMarseVdcOnce's
    Results (``meta["logged_samples"]``, ``meta["duration"]``). An exception in a system ends
    the run early: what was logged is returned with ``meta["incomplete"]`` and ``meta["error"]``."""
    try:
        return RunEtsMarseVdcOnce(scenario, emergency_button_time=emergency_button_time)
    except Exception as e:  # noqa: BLE001 - a fault's outcome, recorded
        partial = getattr(e, "partial_results", None)
        if partial is None:
            raise
        return partial


def EtsSensorFault(fault_type: str, onset: float):
    """The fault of each type the handle's force/torque sensor gets in the matrix (wrench
    channels [Mx, My, Mz, Fx, Fy, Fz], sensor frame): NaN for 0.5 s; a 1 s dropout; stuck at
    0 for 1 s (every channel); a 300 N spike on Fz for 20 ms (a knock on the handle); the
    forces clipped at 5 N for 1 s (a sensor whose range is below the user's 10 N push); a
    bias drifting at 100 N/s on Fz for 1.5 s; a 1 s burst of 10 N (1 N m) noise, the size of
    the user's own push."""
    from rehab_drake.systems.fault_injection import FaultRow

    forces = (3, 4, 5)
    table = {
        "nan": dict(duration=0.5),
        "dropout": dict(duration=1.0),
        "stuck": dict(duration=1.0, magnitude=0.0),
        "spike": dict(duration=0.02, magnitude=300.0, channels=(5,)),
        "saturation": dict(duration=1.0, magnitude=5.0, channels=forces),
        "bias_drift": dict(duration=1.5, magnitude=100.0, channels=(5,)),
        "noise_burst": (
            dict(duration=1.0, magnitude=10.0, channels=forces),
            dict(duration=1.0, magnitude=1.0, channels=(0, 1, 2)),
        ),
    }
    return FaultRow(fault_type, onset, table)


def EtsFaultOnsets(r) -> list:
    """Onsets from a fault-free short run: 0.5 s (the push toward the wall, before the hit),
    the first wall hit (the walls' refusal: the experiment's own safe reaction; 0.8 s if there
    is none) and 1 s after it (the handle held at the wall, the user still pushing)."""
    from rehab_drake.diagrams.ets_marse_vdc.metrics import WallHitTimes

    hits = WallHitTimes(r)
    hit = hits[0] if hits else 0.8
    end = float(r.time[-1])
    return [0.5, round(hit, 3), round(min(hit + 1.0, end - 0.5), 3)]


def EtsFaultHooks():
    """The experiment's FaultHooks (``rehab-drake faults ets-marse-vdc``)."""
    from rehab_drake.diagrams.ets_marse_vdc.metrics import MeasureEtsFaultTrial
    from rehab_drake.diagrams.registry import FaultHooks

    return FaultHooks(
        prepare=PrepareEtsFaultTrials,
        short_scenario=EtsFaultScenario,
        run=RunEtsFaultTrial,
        measure=MeasureEtsFaultTrial,
        fault=EtsSensorFault,
        onsets=EtsFaultOnsets,
        bad_parameter="workspace_margin: 0.5",
    )
