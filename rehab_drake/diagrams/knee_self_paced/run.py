"""Runs the self-paced knee extension (paper 000, section IV-B): stage 1's healthy
demonstrations, stage 2's GMR fit, the healthy check and stage 3 with the impaired leg
(``RunKneeSelfPaced``, the experiment's ``run``); ``SimulateKneeTrial`` runs one trial of a
built stage (the fault matrix's trials use it too)."""

import dataclasses as dc
import time

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.common.simulation import SimulateTo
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
from rehab_drake.systems import (
    RepresentativeForceOf,
)


def SimulateKneeTrial(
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
    try:
        wall = SimulateTo(simulator, duration, progress=progress, meshcat=meshcat, fps=fps)
    except BaseException as e:
        try:
            e.partial_logs = _logs(built, root)
        except Exception:  # noqa: BLE001 - the original error matters more
            pass
        raise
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


def RunKneeSelfPaced(
    scenario: KneeSelfPacedScenario = None, *, meshcat=None, progress: bool = False
) -> Results:
    """Runs stages 1-3 (and the healthy check); returns their Results (``results.save(path)``
    writes the .npz).

    The Results hold every logged signal: ``demo_*`` arrays of shape (n, T, ...) for stage
    1, ``check_*`` for the healthy run through the gate, and the stage-3 signals without
    prefix; stage 2's GMR as ``gmr_weights``, ``gmr_means``, ``gmr_covariances``
    (``KneeGmr(results)`` rebuilds it); ``meta`` holds the stage wall times and the safety
    counts. With ``meshcat``, stage 3 is recorded (call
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
        logs, wall, c = SimulateKneeTrial(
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
    for key, value in gmr.to_arrays(prefix="gmr_").items():
        r[key] = value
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
    return r


def KneeGmr(r: Results):
    """Stage 2's GMR (a GmrModel) from a run's Results (``gmr_*``, see ``RunKneeSelfPaced``)."""
    from rehab_drake.learning.gmr import GmrModel

    return GmrModel.from_mapping(r)
