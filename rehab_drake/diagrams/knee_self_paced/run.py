"""Runs the self-paced knee extension (paper 000, section IV-B): stage 1's healthy
demonstrations, stage 2's GMR fit, the healthy check and stage 3 with the impaired leg
(``RunKneeSelfPaced``), and the command line's run to files (``RunKneeSelfPacedToFiles``)."""

import dataclasses as dc
import time
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.diagrams.knee_self_paced.diagram import (
    FitKneeRdmp,
    KneeSelfPacedDiagram,
    MakeKneeSelfPacedDiagram,
)
from rehab_drake.diagrams.knee_self_paced.scenario import (
    KneeSelfPacedScenario,
    LoadKneeSelfPacedScenario,
)
from rehab_drake.learning import fit_gmr
from rehab_drake.limbs.leg import SetLegStaticPosture
from rehab_drake.models.lower_limb_pr4.kinematics import (
    LoopClosureBodies,
    LoopClosureGapsFromPoses,
    LowerLimbPr4Kinematics,
    PoseFromTransform,
)
from rehab_drake.systems.force_sensing import RepresentativeForceOf


def _simulate(
    built: KneeSelfPacedDiagram, duration, tone, seed, progress, simulator_config, meshcat=None, fps=30.0
):
    """Runs one trial from the leg's static posture under ``tone``, its sensor noise drawn
    from ``seed`` (the diagram's random context, set first: it resets every state). Returns
    (logs, wall s, counts): ``logs`` maps each logger's name to its samples, shape (T, size),
    and "time" to (T,); ``counts`` the RDMP's saturated and non-finite relative velocities
    (and, with the supervisor, its protective stops).

    Interrupted (an exception in a system, or KeyboardInterrupt), the exception leaves with
    ``partial_logs``: the logs up to where the run stopped."""
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(simulator_config, simulator)
    root = simulator.get_mutable_context()
    station = built.station
    built.diagram.SetRandomContext(root, RandomGenerator(seed))
    station.SetLegTone(root, tone)
    plant_context = station.plant.GetMyMutableContextFromRoot(root)
    SetLegStaticPosture(station.plant, plant_context, station.limb, tone)
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    start = time.perf_counter()
    try:
        simulator.Initialize()
        chunk = 1.0
        t = 0.0
        while t < duration - 1e-9:
            t = min(t + chunk, duration)
            simulator.AdvanceTo(t)
            progress(t)
    except BaseException as e:
        try:
            e.partial_logs = _logs(built, root)
        except Exception:  # noqa: BLE001 - the original error matters more
            pass
        raise
    finally:
        if meshcat is not None:
            meshcat.StopRecording()
    wall = time.perf_counter() - start
    logs = _logs(built, root)
    dmp_context = built.dmp.GetMyContextFromRoot(root)
    counts = dict(
        nu_saturations=built.dmp.GetSaturationCount(dmp_context),
        nu_faults=built.dmp.GetFaultCount(dmp_context),
    )
    if built.supervisor is not None:
        counts["safety_stops"] = built.supervisor.GetStopCount(built.supervisor.GetMyContextFromRoot(root))
    return logs, wall, counts


def _logs(built: KneeSelfPacedDiagram, root) -> dict:
    """Every logger's samples so far (see ``_simulate``). A run interrupted while the loggers
    publish one instant may leave some with one sample more than others: all are cut to the
    shortest, so every signal has the same times."""
    station = built.station
    logs = {}
    for name, logger in built.loggers.items():
        log = logger.FindLog(root)
        logs["time"] = log.sample_times()
        logs[name] = log.data().T.copy()
    T = min(len(v) for v in logs.values())
    logs = {name: v[:T] for name, v in logs.items()}
    # the force scalar of every logged wrench, as RepresentativeForce computes it for the gate
    # (computed here rather than logged: one Python callback less per control step)
    logs["force"] = RepresentativeForceOf(logs["wrench"], station.limb.params.l_eq)[:, None]
    return logs


def _robot_signals(station, plant_states):
    """Platform pose, loop-closure gap and leg angles from the logged plant states."""
    plant, robot = station.plant, station.robot
    context = plant.CreateDefaultContext()
    nq = plant.num_positions()
    X_WP = np.empty((len(plant_states), 4, 4))
    p_WRods = np.empty((len(plant_states), 3, 3))
    for k, x in enumerate(plant_states):
        plant.SetPositions(context, x[:nq])
        X_WP[k], p_WRods[k] = LoopClosureBodies(plant, context, robot)
    legs = plant_states[:, [j.position_start() for j in station.limb.joints]]
    gaps = LoopClosureGapsFromPoses(X_WP, p_WRods).max(axis=-1)
    return PoseFromTransform(X_WP), gaps, legs


def RunKneeSelfPaced(scenario: KneeSelfPacedScenario = None, meshcat=None, progress: bool = False):
    """Runs stages 1-3 (and the healthy check); returns (results, gmr, rdmp_model).

    ``results`` (a Results; ``results.save(path)`` writes the .npz) holds every logged
    signal: ``demo_*`` arrays of shape (n, T, ...) for stage 1, ``check_*`` for the healthy
    run through the gate, and the stage-3 signals without prefix; ``meta`` holds the stage
    wall times and the safety counts. With ``meshcat``, stage 3 is recorded (call
    ``SaveRecording`` after). With the supervisor (``scenario.safety``), stage 3 adds
    ``safety`` (its ``status`` per sample, SafetySupervisor.STATUS_FIELDS first); with
    faults, ``sensed_wrench`` (the wrench as the gate and the supervisor got it).

    Interrupted (an exception in a system, or KeyboardInterrupt / Ctrl-C), the exception
    leaves with ``partial_results``: a Results of everything logged so far (the finished
    stages as usual; the trials of an unfinished stage and the interrupted one's samples
    under their stage's prefix, ``demo<k>_``, ``check_`` or none for stage 3), with
    ``meta["incomplete"] = True`` and ``meta["interrupted_in"]`` naming the trial.
    """
    r = Results()
    progress_state = dict(label=None, trials=[])
    try:
        return _RunStages(scenario, meshcat, progress, r, progress_state)
    except BaseException as e:
        e.partial_results = _PartialResults(r, progress_state, e)
        raise


#: The array name prefix of each stage's trials in an interrupted run's results.
_STAGE_PREFIX = {"demonstration": "demo{k}_", "check": "check_", "stage3": ""}
#: The array that shows the stage's own arrays are in the results (the stage finished).
_STAGE_DONE = {"demonstration": "demo_time", "check": "check_time", "stage3": "time"}


def _PartialResults(r: Results, state: dict, error: BaseException) -> Results:
    """``r`` completed with the logs of the trials not yet folded in (see
    ``RunKneeSelfPaced``), marked incomplete."""
    trials = list(state["trials"])
    partial = getattr(error, "partial_logs", None)
    if partial is not None and state["label"] is not None:
        trials.append((*state["label"], partial))
    for stage, k, logs in trials:
        if _STAGE_DONE[stage] in r:
            continue
        prefix = _STAGE_PREFIX[stage].format(k=k)
        for name, value in logs.items():
            value = np.asarray(value)
            if value.ndim == 2 and value.shape[1] == 1:
                value = value[:, 0]
            r[f"{prefix}{name}"] = value
    r.meta["incomplete"] = True
    if state["label"] is not None:
        r.meta["interrupted_in"] = f"{state['label'][0]} {state['label'][1]}"
    else:
        r.meta["interrupted_in"] = "between trials (an offline fit or the post-processing)"
    r.meta["error"] = f"{type(error).__name__}: {error}"[:500]
    return r


def _RunStages(scenario, meshcat, progress, r: Results, state: dict):
    scenario = LoadKneeSelfPacedScenario() if scenario is None else scenario
    start = time.perf_counter()
    kinematics = LowerLimbPr4Kinematics()
    t_path, pose_path, q_path, rdmp_model = FitKneeRdmp(scenario, kinematics)
    r.meta["wall_fit_rdmp"] = time.perf_counter() - start
    counts = dict(nu_saturations=0, nu_faults=0)
    stage_of = {"stage 1": "demonstration", "healthy": "check", "stage 3": "stage3"}

    def run(built, duration, tone, trial, label, **kwargs):
        stage = next(v for key, v in stage_of.items() if label.startswith(key))
        state["label"] = (stage, trial)
        logs, wall, c = _simulate(
            built,
            duration,
            tone,
            scenario.random_seed + trial,
            Progress(label, duration, progress),
            scenario.simulator_config,
            **kwargs,
        )
        state["trials"].append((stage, trial, logs))
        state["label"] = None
        for key, value in c.items():
            counts[key] = counts.get(key, 0) + value
        return logs, wall

    # -- stage 1: demonstrations with the healthy leg, nu = 1 ------------------------------
    built = MakeKneeSelfPacedDiagram(scenario, "demonstration", rdmp_model)
    duration = t_path[-1]
    demos, wall1 = [], 0.0
    for k in range(scenario.n_demonstrations):
        logs, wall = run(built, duration, scenario.leg.trial_tone(k), k, f"stage 1: demonstration {k + 1}")
        wall1 += wall
        demos.append(logs)
    T = min(len(d["time"]) for d in demos)
    r["demo_time"] = demos[0]["time"][:T]
    r["demo_phase"] = np.array([d["phase"][:T, 0] for d in demos])
    r["demo_force"] = np.array([d["force"][:T, 0] for d in demos])
    r["demo_wrench"] = np.array([d["wrench"][:T] for d in demos])
    r["demo_q_ref"] = np.array([d["q_ref"][:T] for d in demos])
    pose0, gap0, leg0 = zip(
        *(_robot_signals(built.station, d["plant_state"][:T]) for d in demos), strict=True
    )
    r["demo_pose"], r["demo_gap"], r["demo_leg"] = np.array(pose0), np.array(gap0), np.array(leg0)
    r["path_time"], r["path_pose"], r["path_q"] = t_path, pose_path, q_path
    # -- stage 2: GMR of the force over the phase ------------------------------------------
    start = time.perf_counter()
    gmr = fit_gmr(
        r["demo_phase"],
        r["demo_force"],
        n_components=scenario.n_components,
        random_state=scenario.leg.patient_seed,
    )
    r.meta.update(wall_stage1=wall1, wall_stage2=time.perf_counter() - start)
    # -- healthy check: a sixth healthy trial through the gate -----------------------------
    trial = scenario.n_demonstrations
    if scenario.healthy_check:
        built = MakeKneeSelfPacedDiagram(scenario, "reproduction", rdmp_model, gmr, impaired=False)
        logs, r.meta["wall_check"] = run(
            built, duration, scenario.leg.trial_tone(trial), trial, "healthy check through gate"
        )
        r["check_time"] = logs["time"]
        for key in ("phase", "nu", "z", "force", "gate_faults"):
            r[f"check_{key}"] = logs[key][:, 0]
        r["check_gap"] = _robot_signals(built.station, logs["plant_state"])[1]
    # -- stage 3: the impaired leg drives the exercise -------------------------------------
    built = MakeKneeSelfPacedDiagram(
        scenario, "reproduction", rdmp_model, gmr, impaired=True, meshcat=meshcat
    )
    tone = dc.replace(scenario.leg, impaired=True).trial_tone()
    logs, r.meta["wall_stage3"] = run(
        built,
        scenario.stage3_duration,
        tone,
        trial + 1,
        "stage 3: impaired leg",
        meshcat=meshcat,
        fps=scenario.record_fps,
    )
    start = time.perf_counter()
    r["time"] = logs["time"]
    for key in ("phase", "nu", "z", "force", "gate_faults"):
        r[key] = logs[key][:, 0]
    r["mu"], r["sigma"] = logs["expected_force"][:, 0], logs["expected_force"][:, 1]
    r["wrench"], r["q_ref"] = logs["wrench"], logs["q_ref"]
    if "leg_attempt" in logs:  # a patient whose attempts vary: its state per sample
        r["leg_attempt"] = logs["leg_attempt"]
    for key in ("safety", "safe_command", "sensed_wrench"):  # with the supervisor / faults
        if key in logs:
            r[key] = logs[key]
    r["pose"], r["gap"], r["leg"] = _robot_signals(built.station, logs["plant_state"])
    r["pose_ref"] = kinematics.forward(logs["q_ref"], pose_guess=r["pose"])
    r["plant_q"] = logs["plant_state"][:, : built.station.plant.num_positions()]
    r.meta["wall_post"] = time.perf_counter() - start
    r.meta.update(counts)
    r.meta.update(safety_enabled=scenario.safety.enabled, force_limit_N=scenario.safety.limit)
    r.meta.update(
        z_lim=scenario.gate.z_lim,
        one_sided=scenario.gate.one_sided,
        knee_limit_deg=scenario.leg.knee_rom_limit_deg,
        knee_margin_deg=scenario.knee_margin_deg,
        x_f=rdmp_model.xf,
        stage3_duration=scenario.stage3_duration,
        demo_duration=float(duration),
        alpha_x=rdmp_model.alpha_x,
        tau=rdmp_model.duration,
    )
    return r, gmr, rdmp_model


def RunKneeSelfPacedToFiles(
    scenario: KneeSelfPacedScenario, out, record: bool = True, progress: bool = False
):
    """What ``rehab-drake simulate knee-self-paced`` does: runs the experiment and writes
    ``out/knee_self_paced/``: ``results.npz``, Figs. 5-8 and, when ``record``, the stage-3
    meshcat recording. Returns the one-screen summary.

    Interrupted (an exception, or Ctrl-C), it still writes ``results.npz`` with what was
    logged (``meta["incomplete"]``; no figures: they need the finished stages), then re-raises;
    the exception's ``written`` lists the files."""
    from rehab_drake.common.visualization import MakeMeshcat, SaveRecording
    from rehab_drake.diagrams.knee_self_paced.figures import WriteKneeSelfPacedFigures
    from rehab_drake.diagrams.knee_self_paced.metrics import FormatKneeSelfPacedSummary, MeasureKneeSelfPaced

    out = Path(out) / "knee_self_paced"
    meshcat = MakeMeshcat() if record else None
    try:
        r, gmr, _ = RunKneeSelfPaced(scenario, meshcat=meshcat, progress=progress)
    except BaseException as e:
        partial = getattr(e, "partial_results", None)
        if partial is not None:
            e.written = [partial.save(out / "results.npz")]
        raise
    files = [r.save(out / "results.npz")]
    files += WriteKneeSelfPacedFigures(r, gmr, out)
    if meshcat is not None:
        files.append(SaveRecording(meshcat, out / "stage3_recording.html"))
    return FormatKneeSelfPacedSummary(r, MeasureKneeSelfPaced(r), files)


# -- the fault matrix (issue 12; rehab_drake.diagrams.faults) ----------------------------------
#: The short version's stage 3: the first reversal (about 10.8 s) and the backward motion.
FAULT_TRIAL_DURATION = 16.0


def KneeFaultScenario(scenario: KneeSelfPacedScenario, faults) -> KneeSelfPacedScenario:
    """The fault matrix's short version of ``scenario``: stage 3 only (``FAULT_TRIAL_DURATION``
    s, no healthy check), with ``faults`` injected."""
    duration = min(scenario.stage3_duration, FAULT_TRIAL_DURATION)
    return dc.replace(scenario, faults=tuple(faults), stage3_duration=duration, healthy_check=False)


def PrepareKneeFaultTrials(scenario: KneeSelfPacedScenario):
    """What every row of the fault matrix shares: the RDMP and the GMR of stage 2 from the
    scenario's healthy demonstrations (stage 1, without faults). Returns (rdmp, gmr)."""
    clean = dc.replace(scenario, faults=())
    t_path, _, _, rdmp_model = FitKneeRdmp(clean, LowerLimbPr4Kinematics())
    built = MakeKneeSelfPacedDiagram(clean, "demonstration", rdmp_model)
    quiet = Progress("", 1.0, False)
    demos = [
        _simulate(
            built, t_path[-1], clean.leg.trial_tone(k), clean.random_seed + k, quiet, clean.simulator_config
        )[0]
        for k in range(clean.n_demonstrations)
    ]
    T = min(len(d["time"]) for d in demos)
    gmr = fit_gmr(
        np.array([d["phase"][:T, 0] for d in demos]),
        np.array([d["force"][:T, 0] for d in demos]),
        n_components=clean.n_components,
        random_state=clean.leg.patient_seed,
    )
    return rdmp_model, gmr


def RunKneeFaultTrial(scenario: KneeSelfPacedScenario, prepared, emergency_button_time=None) -> Results:
    """Stage 3 of ``scenario`` (its faults injected) from ``prepared`` (PrepareKneeFaultTrials),
    headless. Returns its Results: the stage-3 signals as ``RunKneeSelfPaced`` names them
    (``time``, ``phase``, ``nu``, ``z``, ``force``, ``wrench`` (the sensor's true reading),
    ``q_ref``, with the supervisor ``safety`` and ``safe_command``, with faults
    ``sensed_wrench``), the command limits ``command_lower``/``command_upper`` and
    ``meta["logged_samples"]``. An exception in a system ends the run early: what was logged
    is returned with ``meta["incomplete"]`` and ``meta["error"]``."""
    rdmp_model, gmr = prepared
    built = MakeKneeSelfPacedDiagram(
        scenario,
        "reproduction",
        rdmp_model,
        gmr,
        impaired=True,
        emergency_button_time=emergency_button_time,
        log_safe_command=True,
    )
    tone = dc.replace(scenario.leg, impaired=True).trial_tone()
    r = Results()
    try:
        logs = _simulate(
            built,
            scenario.stage3_duration,
            tone,
            scenario.random_seed + scenario.n_demonstrations + 1,
            Progress("", 1.0, False),
            scenario.simulator_config,
        )[0]
    except Exception as e:  # noqa: BLE001 - a fault's outcome, recorded
        logs = getattr(e, "partial_logs", None)
        if logs is None:
            raise
        r.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500])
    for name, value in logs.items():
        value = np.asarray(value)
        r[name] = value[:, 0] if value.ndim == 2 and value.shape[1] == 1 else value
    from rehab_drake.diagrams.knee_self_paced.diagram import KneeCommandLimits

    r["command_lower"], r["command_upper"] = KneeCommandLimits(scenario, built.station)
    r.meta.update(
        logged_samples=int(len(logs["time"])),
        duration=float(scenario.stage3_duration),
        force_limit_N=scenario.safety.limit,
        safety_enabled=scenario.safety.enabled,
    )
    return r


def KneeSensorFault(fault_type: str, onset: float):
    """The fault of each type the knee's force/torque sensor gets in the matrix (wrench
    channels [Mx, My, Mz, Fx, Fy, Fz]): NaN for 0.5 s, a 2 s dropout, stuck at 0 for 2 s
    (every channel), a 300 N spike on Fz for 50 ms, the forces clipped at 10 N for 3 s (a
    sensor whose range is too small for the task), a bias drifting at 100 N/s on Fz for
    5 s, and a 1 s burst of 30 N (3 N m) noise."""
    from rehab_drake.systems.fault_injection import FaultRow

    forces = (3, 4, 5)
    table = {
        "nan": dict(duration=0.5),
        "dropout": dict(duration=2.0),
        "stuck": dict(duration=2.0, magnitude=0.0),
        "spike": dict(duration=0.05, magnitude=300.0, channels=(5,)),
        "saturation": dict(duration=3.0, magnitude=10.0, channels=forces),
        "bias_drift": dict(duration=5.0, magnitude=100.0, channels=(5,)),
        "noise_burst": (
            dict(duration=1.0, magnitude=30.0, channels=forces),
            dict(duration=1.0, magnitude=3.0, channels=(0, 1, 2)),
        ),
    }
    return FaultRow(fault_type, onset, table)


def KneeFaultOnsets(r) -> list:
    """Onsets from a fault-free short run: 3 s (the extension, before any abnormal force),
    the first reversal (nu crossing zero downwards: the robot stops and turns back; 8 s if
    there is none) and 2.5 s after it (moving backward)."""
    nu = np.asarray(r.nu, float)
    down = np.flatnonzero((nu[:-1] >= 0) & (nu[1:] < 0))
    reversal = float(r.time[down[0] + 1]) if down.size else 8.0
    end = float(r.time[-1])
    return [3.0, round(reversal, 2), round(min(reversal + 2.5, end - 1.0), 2)]


def KneeFaultHooks():
    """The knee experiment's FaultHooks (``rehab-drake faults knee-self-paced``)."""
    from rehab_drake.diagrams.knee_self_paced.metrics import MeasureKneeFaultTrial
    from rehab_drake.diagrams.registry import FaultHooks

    return FaultHooks(
        prepare=PrepareKneeFaultTrials,
        short_scenario=KneeFaultScenario,
        run=RunKneeFaultTrial,
        measure=MeasureKneeFaultTrial,
        fault=KneeSensorFault,
        onsets=KneeFaultOnsets,
        bad_parameter="safety: {stop_fraction: 1.5}",
    )
