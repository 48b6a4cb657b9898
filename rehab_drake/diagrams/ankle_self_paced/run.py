"""Runs paper 000's three stages on the 3-PRS with the foot (``RunAnkleSelfPaced``), the
command line's run to files (``RunAnkleSelfPacedToFiles``) and the fault matrix's short
trials (``AnkleFaultHooks``)."""

import dataclasses as dc
import time
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.diagrams.ankle_self_paced.diagram import (
    AnkleCommandLimits,
    FitAnkleRdmp,
    MakeAnkleSelfPacedDiagram,
)
from rehab_drake.diagrams.ankle_self_paced.scenario import AnkleSelfPacedScenario, LoadAnkleSelfPacedScenario
from rehab_drake.learning import fit_gmr

_MOMENTS = ("dorsiflexion_moment", "plantarflexion_moment", "inversion_moment", "eversion_moment")


def _Simulate(built, duration, seed, progress, meshcat=None, fps=30.0):
    """Runs one trial, its sensor noise drawn from ``seed``. Returns (logs, stops): each
    logger's samples (T, size) by name and "time" (T,); the protective stops the supervisor
    latched (0 without it). With ``meshcat`` the run is recorded.

    Interrupted (an exception in a system, or KeyboardInterrupt), the exception leaves with
    ``partial_logs``: the logs up to where the run stopped."""
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    built.diagram.SetRandomContext(root, RandomGenerator(seed))
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    try:
        simulator.Initialize()
        t = 0.0
        while t < duration - 1e-9:
            t = min(t + 1.0, duration)
            simulator.AdvanceTo(t)
            progress(t)
    except BaseException as e:
        try:
            e.partial_logs = _Logs(built, root)
        except Exception:  # noqa: BLE001 - the original error matters more
            pass
        raise
    finally:
        if meshcat is not None:
            meshcat.StopRecording()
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


def _Demonstrations(scenario: AnkleSelfPacedScenario, model, progress: bool):
    """Stage 1: the healthy demonstrations at nu = 1, each foot's passive moments scaled by
    a seeded 1 +- moment_spread. Returns (phase, moment) arrays (n, T) and the protective
    stops latched."""
    rng = np.random.default_rng(scenario.random_seed)
    phases, forces, stops = [], [], 0
    for k in range(scenario.n_demonstrations):
        scale = 1.0 + scenario.moment_spread * rng.standard_normal()
        foot = dc.replace(scenario.foot, **{m: getattr(scenario.foot, m) * scale for m in _MOMENTS})
        built = MakeAnkleSelfPacedDiagram(scenario, model, foot=foot)
        bar = Progress(f"healthy demonstration {k + 1}", scenario.duration, progress)
        logs, n_stops = _Simulate(built, scenario.duration, scenario.random_seed + k, bar)
        stops += n_stops
        phases.append(logs["phase"][:, 0])
        forces.append(logs["force"][:, 0])
    T = min(len(p) for p in phases)
    return np.array([p[:T] for p in phases]), np.array([f[:T] for f in forces]), stops


#: Stage 3's signals with the supervisor (and faults), as the results name them.
_SAFETY_SIGNALS = ("wrench", "q_ref", "safety", "safe_command", "sensed_wrench")


def RunAnkleSelfPaced(scenario: AnkleSelfPacedScenario = None, progress: bool = False, meshcat=None):
    """Stage 1 (``n_demonstrations`` healthy runs at nu = 1, each foot's passive moments
    scaled by a seeded 1 +- moment_spread), stage 2 (the GMR of the dorsiflexion moment over
    the phase), stage 3 (the injured foot with the gate closing the loop). Returns
    (Results, gmr): ``demo_phase``, ``demo_force`` (n, T); ``check_phase``, ``check_nu``,
    ``check_z`` of a healthy run through the gate; ``time``, ``phase``, ``force``, ``nu``,
    ``z`` of stage 3, and its ``wrench`` (the sensor's reading, N m and N) and ``q_ref``
    (the RDMP's joint command, m), with the supervisor its ``safety`` (``status`` per
    sample, SafetySupervisor.STATUS_FIELDS first) and ``safe_command`` ([q; q_dot] sent to
    the joint control), with faults ``sensed_wrench`` (as the gate and the supervisor got
    it); the command limits ``command_lower``/``command_upper``; in ``meta`` the wall time
    and the protective stops of all stages (``safety_stops``). With ``meshcat`` stage 3 is
    recorded (call ``SaveRecording`` after)."""
    scenario = LoadAnkleSelfPacedScenario() if scenario is None else scenario
    start = time.perf_counter()
    _, model = FitAnkleRdmp(scenario)
    r = Results()
    r["demo_phase"], r["demo_force"], stops = _Demonstrations(scenario, model, progress)
    gmr = fit_gmr(r["demo_phase"], r["demo_force"], n_components=scenario.n_components)
    # a healthy run through the gate (its foot unscaled, its own noise) must never reverse
    built = MakeAnkleSelfPacedDiagram(scenario, model, gmr=gmr, injured=False)
    bar = Progress("healthy foot, gate on", scenario.duration + 1.0, progress)
    check, n_stops = _Simulate(
        built, scenario.duration + 1.0, scenario.random_seed + scenario.n_demonstrations + 1, bar
    )
    stops += n_stops
    r["check_phase"], r["check_nu"], r["check_z"] = check["phase"][:, 0], check["nu"][:, 0], check["z"][:, 0]
    built = MakeAnkleSelfPacedDiagram(
        scenario, model, gmr=gmr, injured=True, meshcat=meshcat, log_safety=True
    )
    bar = Progress("injured foot, gate on", scenario.stage3_duration, progress)
    logs, n_stops = _Simulate(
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
    return r, gmr


def MeasureAnkleSelfPaced(r: Results) -> dict:
    """Reversals (nu crossing below 0), the largest z-score, the furthest phase reached (the
    smallest), the healthy and injured peak moments."""
    nu = r["nu"]
    reversals = int(np.sum((nu[1:] < 0) & (nu[:-1] >= 0)))
    return dict(
        reversals=reversals,
        healthy_min_nu=float(np.min(r["check_nu"])),
        healthy_peak_z=float(np.max(r["check_z"])),
        healthy_finished=bool(r["check_phase"][-1] <= np.min(r["demo_phase"]) + 1e-9),
        peak_z=float(np.max(r["z"])),
        furthest_phase=float(np.min(r["phase"])),
        healthy_peak_moment=float(np.max(r["demo_force"])),
        injured_peak_moment=float(np.max(r["force"])),
    )


def FormatAnkleStops(r: Results) -> str:
    """Stage 3's protective stop as text: "supervisor off", "none", or its reason and time."""
    from rehab_drake.systems.safety_supervisor import StopReason

    if not r.meta.get("safety_enabled", False) or "safety" not in r:
        return "supervisor off (safety.enabled: false)"
    stopped = np.flatnonzero(r["safety"][:, 0] == 1.0)
    if not stopped.size:
        return f"none in stage 3 ({int(r.meta.get('safety_stops', 0))} in all stages)"
    k = stopped[0]
    reason = StopReason(int(r["safety"][k, 1])).label
    return f"{reason} at {r['time'][k]:.2f} s in stage 3, the robot came softly to its rest pose"


def RunAnkleSelfPacedToFiles(
    scenario: AnkleSelfPacedScenario, out, record: bool = True, progress: bool = False
):
    """What ``rehab-drake simulate ankle-self-paced`` does: writes ``out/ankle_self_paced/``:
    ``results.npz``, ``ankle_self_paced.png`` and, when ``record``, stage 3's meshcat
    recording ``stage3_recording.html`` (the robot, the foot and the supervisor's light);
    returns the summary."""
    from rehab_drake.common.visualization import MakeMeshcat, SaveRecording
    from rehab_drake.diagrams.ankle_self_paced.figures import WriteAnkleSelfPacedFigure

    out = Path(out) / "ankle_self_paced"
    meshcat = MakeMeshcat() if record else None
    r, gmr = RunAnkleSelfPaced(scenario, progress=progress, meshcat=meshcat)
    m = MeasureAnkleSelfPaced(r)
    files = [r.save(out / "results.npz"), WriteAnkleSelfPacedFigure(r, gmr, out / "ankle_self_paced.png")]
    if meshcat is not None:
        files.append(SaveRecording(meshcat, out / "stage3_recording.html"))
    lines = [
        f"paper 000's gate on the 3-PRS (paper 001's robot and foot), {r.meta['wall_s']:.1f} s wall",
        f"healthy peak dorsiflexion moment {m['healthy_peak_moment']:.2f} N m, "
        f"injured {m['injured_peak_moment']:.2f} N m",
        f"healthy run through the gate: min nu {m['healthy_min_nu']:.3f}, peak z {m['healthy_peak_z']:.1f}, "
        f"{'reached' if m['healthy_finished'] else 'did not reach'} the end",
        f"stage 3 (injured): {m['reversals']} reversals, peak z {m['peak_z']:.1f}, "
        f"furthest phase {m['furthest_phase']:.3f}",
        f"protective stop (supervisor, limit {r.meta['force_limit_N']:g} N): {FormatAnkleStops(r)}",
    ]
    return "\n".join(lines + [f"wrote {f}" for f in files])


# -- the fault matrix (rehab_drake.diagrams.faults) ---------------------------------------------
#: The short version's stage 3: the first reversal (about 1.05 s), the backward motion, the
#: second forward pass and the second reversal (about 10.5 s).
FAULT_TRIAL_DURATION = 12.0


def AnkleFaultScenario(scenario: AnkleSelfPacedScenario, faults) -> AnkleSelfPacedScenario:
    """The fault matrix's short version of ``scenario``: stage 3 only (``FAULT_TRIAL_DURATION``
    s at most), with ``faults`` injected."""
    duration = min(scenario.stage3_duration, FAULT_TRIAL_DURATION)
    return dc.replace(scenario, faults=tuple(faults), stage3_duration=duration)


def PrepareAnkleFaultTrials(scenario: AnkleSelfPacedScenario):
    """What every row of the fault matrix shares: the RDMP and the GMR of stage 2 from the
    scenario's healthy demonstrations (stage 1 as ``RunAnkleSelfPaced`` runs it, without
    faults). Returns (rdmp, gmr)."""
    clean = dc.replace(scenario, faults=())
    _, model = FitAnkleRdmp(clean)
    phase, moment, _ = _Demonstrations(clean, model, False)
    return model, fit_gmr(phase, moment, n_components=clean.n_components)


def RunAnkleFaultTrial(scenario: AnkleSelfPacedScenario, prepared, emergency_button_time=None) -> Results:
    """Stage 3 of ``scenario`` (its faults injected) from ``prepared``
    (``PrepareAnkleFaultTrials``), headless. Returns its Results: ``time``, ``phase``,
    ``nu``, ``z``, ``force`` (the gate's moment), ``wrench`` (the sensor's true reading),
    ``q_ref``, with the supervisor ``safety`` and ``safe_command``, with faults
    ``sensed_wrench``; the command limits ``command_lower``/``command_upper``, the rest
    command ``rest_command`` and ``meta["logged_samples"]``. An exception in a system ends
    the run early: what was logged is returned with ``meta["incomplete"]`` and
    ``meta["error"]``."""
    from rehab_drake.diagrams.ankle_self_paced.diagram import AnkleRestCommand

    model, gmr = prepared
    built = MakeAnkleSelfPacedDiagram(
        scenario, model, gmr=gmr, injured=True, emergency_button_time=emergency_button_time, log_safety=True
    )
    r = Results()
    try:
        logs, stops = _Simulate(
            built,
            scenario.stage3_duration,
            scenario.random_seed + scenario.n_demonstrations,
            Progress("", 1.0, False),
        )
    except Exception as e:  # noqa: BLE001 - a fault's outcome, recorded
        logs, stops = getattr(e, "partial_logs", None), None
        if logs is None:
            raise
        r.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500])
    for name, value in logs.items():
        value = np.asarray(value)
        r[name] = value[:, 0] if value.ndim == 2 and value.shape[1] == 1 and name != "time" else value
    r["command_lower"], r["command_upper"] = AnkleCommandLimits(scenario, built.station)
    r["rest_command"] = AnkleRestCommand()
    r.meta.update(
        logged_samples=int(len(logs["time"])),
        duration=float(scenario.stage3_duration),
        force_limit_N=scenario.safety.limit,
        safety_enabled=scenario.safety.enabled,
    )
    if stops is not None:
        r.meta["safety_stops"] = int(stops)
    return r


def AnkleSensorFault(fault_type: str, onset: float):
    """The fault of each type the 3-PRS's force/torque sensor gets in the matrix (wrench
    channels [Mx, My, Mz, Fx, Fy, Fz], N m and N): NaN for 0.5 s, a 2 s dropout, stuck at 0
    for 2 s (every channel), a 300 N spike on Fz (the sole's normal) for 50 ms, the moments
    clipped at 0.3 N m for 3 s, a bias drifting at 100 N/s on Fz for 5 s, and a 1 s burst
    of noise of 10 N on the forces and 1 N m on the moments.

    Choices: the saturation is a sensor whose moment range is too small for the task: the
    gate's moment reaches 0.7 N m when the injured ankle turns the exercise back, so at 0.3
    N m the gate is blind and the robot dorsiflexes on until the force part (unclipped)
    reaches the supervisor's stop (measured: 106 N at most, against 130 N). It is one fault
    (IEC 60601-1's single-fault condition): with the forces clipped too (at 3 N, measured)
    the gate and the force check are both blind and the true force reaches 149 N, a second,
    independent failure no check on this sensor can see. The burst's force part (10 N per
    axis) leaves the stop force, 104 N, 13 standard deviations of its norm above the norm's
    mean (16 N), so it does not stop the robot; its moment part (1 N m) is far outside the
    healthy band early in the exercise, so the gate reacts to it."""
    from rehab_drake.systems.fault_injection import FaultRow

    moments, forces = (0, 1, 2), (3, 4, 5)
    table = {
        "nan": dict(duration=0.5),
        "dropout": dict(duration=2.0),
        "stuck": dict(duration=2.0, magnitude=0.0),
        "spike": dict(duration=0.05, magnitude=300.0, channels=(5,)),
        "saturation": dict(duration=3.0, magnitude=0.3, channels=moments),
        "bias_drift": dict(duration=5.0, magnitude=100.0, channels=(5,)),
        "noise_burst": (
            dict(duration=1.0, magnitude=10.0, channels=forces),
            dict(duration=1.0, magnitude=1.0, channels=moments),
        ),
    }
    return FaultRow(fault_type, onset, table)


def AnkleFaultOnsets(r) -> list:
    """Onsets from a fault-free short run: 0.5 s (the dorsiflexion, before any abnormal
    moment), the first reversal (nu crossing zero downwards: the robot stops and turns back;
    1 s if there is none), 2.5 s after it (moving backward) and 2 s after the next forward
    crossing (dorsiflexing again; the end less 2 s if there is none)."""
    t, nu = np.asarray(r.time, float), np.asarray(r.nu, float)
    end = float(t[-1])
    down = np.flatnonzero((nu[:-1] >= 0) & (nu[1:] < 0))
    reversal = float(t[down[0] + 1]) if down.size else 1.0
    up = np.flatnonzero((nu[:-1] < 0) & (nu[1:] >= 0))
    forward = float(t[up[0] + 1]) + 2.0 if up.size else end - 2.0
    return [
        0.5,
        round(reversal, 2),
        round(min(reversal + 2.5, end - 1.0), 2),
        round(min(forward, end - 1.0), 2),
    ]


def AnkleFaultHooks():
    """The experiment's FaultHooks (``rehab-drake faults ankle-self-paced``)."""
    from rehab_drake.diagrams.ankle_self_paced.metrics import MeasureAnkleFaultTrial
    from rehab_drake.diagrams.registry import FaultHooks

    return FaultHooks(
        prepare=PrepareAnkleFaultTrials,
        short_scenario=AnkleFaultScenario,
        run=RunAnkleFaultTrial,
        measure=MeasureAnkleFaultTrial,
        fault=AnkleSensorFault,
        onsets=AnkleFaultOnsets,
        bad_parameter="safety: {stop_fraction: 1.5}",
    )
