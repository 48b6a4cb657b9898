"""Runs paper 000's three stages on the 3-PRS with the foot (``RunAnkleSelfPaced``, the
experiment's ``run``); ``SimulateAnkleTrial`` runs one trial of a built stage (the fault
matrix's trials use it too) and ``AnkleDemonstrations`` stage 1."""

import dataclasses as dc
import time

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.common.simulation import SimulateTo
from rehab_drake.diagrams.ankle_self_paced.diagram import (
    AnkleCommandLimits,
    FitAnkleRdmp,
    MakeAnkleSelfPacedDiagram,
)
from rehab_drake.diagrams.ankle_self_paced.scenario import AnkleSelfPacedScenario, LoadAnkleSelfPacedScenario
from rehab_drake.learning import fit_gmr

_MOMENTS = ("dorsiflexion_moment", "plantarflexion_moment", "inversion_moment", "eversion_moment")


def SimulateAnkleTrial(built, duration, seed, progress, meshcat=None, fps=30.0):
    """Runs one trial, its sensor noise drawn from ``seed``. Returns (logs, stops): each
    logger's samples (T, size) by name and "time" (T,); the protective stops the supervisor
    latched (0 without it). With ``meshcat`` the run is recorded.

    Interrupted (an exception in a system, or KeyboardInterrupt), the exception leaves with
    ``partial_logs``: the logs up to where the run stopped."""
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    built.diagram.SetRandomContext(root, RandomGenerator(seed))
    try:
        SimulateTo(simulator, duration, progress=progress, meshcat=meshcat, fps=fps)
    except BaseException as e:
        try:
            e.partial_logs = _Logs(built, root)
        except Exception:  # noqa: BLE001 - the original error matters more
            pass
        raise
    stops = 0
    if built.supervisor is not None:
        stops = built.supervisor.GetStopCount(built.supervisor.GetMyContextFromRoot(root))
    return _Logs(built, root), stops


def _Logs(built, root) -> dict:
    """Every logger's samples so far, all cut to the shortest (a run interrupted while the
    loggers publish one instant may leave some a sample ahead)."""
    logs = {name: logger.FindLog(root).data().T.copy() for name, logger in built.loggers.items()}
    logs["time"] = built.loggers["phase"].FindLog(root).sample_times()
    T = min(len(v) for v in logs.values())
    return {name: v[:T] for name, v in logs.items()}


def AnkleDemonstrations(scenario: AnkleSelfPacedScenario, model, progress: bool, trials=None):
    """Stage 1: the healthy demonstrations at nu = 1, each foot's passive moments scaled by
    a seeded 1 +- moment_spread. Returns (phase, moment) arrays (n, T) and the protective
    stops latched. ``trials`` (a list), when given, receives each finished trial's logs."""
    rng = np.random.default_rng(scenario.random_seed)
    phases, forces, stops = [], [], 0
    for k in range(scenario.n_demonstrations):
        scale = 1.0 + scenario.moment_spread * rng.standard_normal()
        foot = dc.replace(scenario.foot, **{m: getattr(scenario.foot, m) * scale for m in _MOMENTS})
        built = MakeAnkleSelfPacedDiagram(scenario, model, foot=foot)
        bar = Progress(f"healthy demonstration {k + 1}", scenario.duration, progress)
        logs, n_stops = SimulateAnkleTrial(built, scenario.duration, scenario.random_seed + k, bar)
        if trials is not None:
            trials.append(logs)
        stops += n_stops
        phases.append(logs["phase"][:, 0])
        forces.append(logs["force"][:, 0])
    T = min(len(p) for p in phases)
    return np.array([p[:T] for p in phases]), np.array([f[:T] for f in forces]), stops


#: Stage 3's signals with the supervisor (and faults), as the results name them.
_SAFETY_SIGNALS = ("wrench", "q_ref", "safety", "safe_command", "sensed_wrench")


def RunAnkleSelfPaced(
    scenario: AnkleSelfPacedScenario = None, *, meshcat=None, progress: bool = False
) -> Results:
    """Stage 1 (``n_demonstrations`` healthy runs at nu = 1, each foot's passive moments
    scaled by a seeded 1 +- moment_spread), stage 2 (the GMR of the dorsiflexion moment over
    the phase), stage 3 (the injured foot with the gate closing the loop). Returns the
    Results: ``demo_phase``, ``demo_force`` (n, T); stage 2's GMR as ``gmr_weights``,
    ``gmr_means``, ``gmr_covariances`` (``AnkleGmr`` rebuilds it); ``check_phase``,
    ``check_nu``, ``check_z`` of a healthy run through the gate; ``time``, ``phase``,
    ``force``, ``nu``, ``z`` of stage 3, and its ``wrench`` (the sensor's reading, N m and
    N) and ``q_ref`` (the RDMP's joint command, m), with the supervisor its ``safety``
    (``status`` per sample, SafetySupervisor.STATUS_FIELDS first) and ``safe_command``
    ([q; q_dot] sent to the joint control), with faults ``sensed_wrench`` (as the gate and
    the supervisor got it); the command limits ``command_lower``/``command_upper``; in
    ``meta`` the wall time and the protective stops of all stages (``safety_stops``). With
    ``meshcat`` stage 3 is recorded (call ``SaveRecording`` after).

    Interrupted (an exception in a system, KeyboardInterrupt, ``Terminated``), the
    exception leaves with ``partial_results``: the finished stages' arrays, the finished
    demonstrations' logs (``demo<k>_<signal>``) and the interrupted trial's under its
    stage's prefix (``demo<k>_``, ``check_``, none for stage 3), ``meta["incomplete"]``."""
    scenario = LoadAnkleSelfPacedScenario() if scenario is None else scenario
    r = Results()
    state = dict(stage="demo0_", trials=[])
    try:
        return _RunStages(scenario, meshcat, progress, r, state)
    except BaseException as e:
        if "demo_phase" not in r:
            for k, logs in enumerate(state["trials"]):
                _AddLogs(r, f"demo{k}_", logs)
            state["stage"] = f"demo{len(state['trials'])}_"
        partial = getattr(e, "partial_logs", None)
        if partial is not None:
            _AddLogs(r, state["stage"], partial)
        r.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500], interrupted_in=state["stage"])
        e.partial_results = r
        raise


def _AddLogs(r: Results, prefix: str, logs: dict) -> None:
    for name, value in logs.items():
        value = np.asarray(value)
        r[f"{prefix}{name}"] = value[:, 0] if value.ndim == 2 and value.shape[1] == 1 else value


def AnkleGmr(r: Results):
    """Stage 2's GMR (a GmrModel) from a run's Results (``gmr_*``, see ``RunAnkleSelfPaced``)."""
    from rehab_drake.learning.gmr import GmrModel

    return GmrModel.from_mapping(r)


def _RunStages(scenario, meshcat, progress, r: Results, state: dict) -> Results:
    start = time.perf_counter()
    _, model = FitAnkleRdmp(scenario)
    r["demo_phase"], r["demo_force"], stops = AnkleDemonstrations(scenario, model, progress, state["trials"])
    gmr = fit_gmr(r["demo_phase"], r["demo_force"], n_components=scenario.n_components)
    for key, value in gmr.to_arrays(prefix="gmr_").items():
        r[key] = value
    # a healthy run through the gate (its foot unscaled, its own noise) must never reverse
    state["stage"] = "check_"
    built = MakeAnkleSelfPacedDiagram(scenario, model, gmr=gmr, injured=False)
    bar = Progress("healthy foot, gate on", scenario.duration + 1.0, progress)
    check, n_stops = SimulateAnkleTrial(
        built, scenario.duration + 1.0, scenario.random_seed + scenario.n_demonstrations + 1, bar
    )
    stops += n_stops
    r["check_phase"], r["check_nu"], r["check_z"] = check["phase"][:, 0], check["nu"][:, 0], check["z"][:, 0]
    state["stage"] = ""
    built = MakeAnkleSelfPacedDiagram(
        scenario, model, gmr=gmr, injured=True, meshcat=meshcat, log_safety=True
    )
    bar = Progress("injured foot, gate on", scenario.stage3_duration, progress)
    logs, n_stops = SimulateAnkleTrial(
        built,
        scenario.stage3_duration,
        scenario.random_seed + scenario.n_demonstrations,
        bar,
        meshcat=meshcat,
        fps=scenario.record_fps,
    )
    stops += n_stops
    for key in ("time", "phase", "force", "nu", "z"):
        r[key] = logs[key] if key == "time" else logs[key][:, 0]
    for key in _SAFETY_SIGNALS:
        if key in logs:
            r[key] = logs[key]
    r["command_lower"], r["command_upper"] = AnkleCommandLimits(scenario, built.station)
    r.meta.update(
        wall_s=float(time.perf_counter() - start),
        safety_enabled=scenario.safety.enabled,
        safety_stops=int(stops),
        force_limit_N=scenario.safety.limit,
    )
    return r
