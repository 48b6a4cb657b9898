"""The self-paced gate on the 3-PRS in the fault matrix (``rehab-drake faults
ankle-self-paced``, ``rehab_drake.diagrams.faults``): its short trial, the faults its sensor
gets (a table of data, ``ANKLE_FAULTS``), their onsets and the measures of a trial
(``AnkleFaultHooks``)."""

import dataclasses as dc

import numpy as np

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.diagrams.ankle_self_paced.diagram import (
    AnkleCommandLimits,
    AnkleRestCommand,
    FitAnkleRdmp,
    MakeAnkleSelfPacedDiagram,
)
from rehab_drake.diagrams.ankle_self_paced.metrics import AnkleForceOnFoot, AnkleReversalTimes
from rehab_drake.diagrams.ankle_self_paced.run import AnkleDemonstrations, SimulateAnkleTrial
from rehab_drake.diagrams.ankle_self_paced.scenario import AnkleSelfPacedScenario
from rehab_drake.diagrams.faults import CommandsSafe, FirstProtectiveStop, MeasuredTrial
from rehab_drake.diagrams.registry import FaultHooks
from rehab_drake.learning import fit_gmr
from rehab_drake.systems import (
    FaultRow,
)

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
    phase, moment, _ = AnkleDemonstrations(clean, model, False)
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
    model, gmr = prepared
    built = MakeAnkleSelfPacedDiagram(
        scenario, model, gmr=gmr, injured=True, emergency_button_time=emergency_button_time, log_safety=True
    )
    r = Results()
    try:
        logs, stops = SimulateAnkleTrial(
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


_MOMENTS, _FORCES = (0, 1, 2), (3, 4, 5)

#: The fault of each type the 3-PRS's force/torque sensor gets in the matrix (wrench
#: channels [Mx, My, Mz, Fx, Fy, Fz], N m and N): NaN for 0.5 s, a 2 s dropout, stuck at 0
#: for 2 s (every channel), a 300 N spike on Fz (the sole's normal) for 50 ms, the moments
#: clipped at 0.3 N m for 3 s, a bias drifting at 100 N/s on Fz for 5 s, and a 1 s burst
#: of noise of 10 N on the forces and 1 N m on the moments.
#:
#: Choices: the saturation is a sensor whose moment range is too small for the task: the
#: gate's moment reaches 0.7 N m when the injured ankle turns the exercise back, so at 0.3
#: N m the gate is blind and the robot dorsiflexes on until the force part (unclipped)
#: reaches the supervisor's stop (measured: 106 N at most, against 130 N). It is one fault
#: (IEC 60601-1's single-fault condition): with the forces clipped too (at 3 N, measured)
#: the gate and the force check are both blind and the true force reaches 149 N, a second,
#: independent failure no check on this sensor can see. The burst's force part (10 N per
#: axis) leaves the stop force, 104 N, 13 standard deviations of its norm above the norm's
#: mean (16 N), so it does not stop the robot; its moment part (1 N m) is far outside the
#: healthy band early in the exercise, so the gate reacts to it.
ANKLE_FAULTS = {
    "nan": dict(duration=0.5),
    "dropout": dict(duration=2.0),
    "stuck": dict(duration=2.0, magnitude=0.0),
    "spike": dict(duration=0.05, magnitude=300.0, channels=(5,)),
    "saturation": dict(duration=3.0, magnitude=0.3, channels=_MOMENTS),
    "bias_drift": dict(duration=5.0, magnitude=100.0, channels=(5,)),
    "noise_burst": (
        dict(duration=1.0, magnitude=10.0, channels=_FORCES),
        dict(duration=1.0, magnitude=1.0, channels=_MOMENTS),
    ),
}


def AnkleSensorFault(fault_type: str, onset: float):
    """The faults (SensorFault) of ``fault_type`` from ``onset`` s, as ``ANKLE_FAULTS`` says."""
    return FaultRow(fault_type, onset, ANKLE_FAULTS)


def MeasureAnkleFaultTrial(r) -> dict:
    """The fault matrix's measures of a ``RunAnkleFaultTrial`` results object (see
    ``FaultHooks.measure``): commands sent to the joint control (the supervisor's
    ``safe_command`` positions, or the RDMP's command without it) that are non-finite or
    outside the command limits; samples of the true force on the foot (the sensor's reading
    before the injected fault) over the region's limit; the first protective stop; the
    gate's reversals."""

    n = len(r.command_lower)
    sent = r.safe_command[:, :n] if "safe_command" in r else r.q_ref
    lower, upper = r.command_lower, r.command_upper
    ok = CommandsSafe(sent, lower, upper)
    force = AnkleForceOnFoot(r.wrench)
    reversals = AnkleReversalTimes(r.time, r.nu) if "nu" in r else []
    return MeasuredTrial(
        ok,
        force,
        float(r.meta["force_limit_N"]),
        FirstProtectiveStop(r),
        reversals,
        len(r.time),
        reversals=len(reversals) if "nu" in r else None,
    )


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
    return FaultHooks(
        prepare=PrepareAnkleFaultTrials,
        short_scenario=AnkleFaultScenario,
        run=RunAnkleFaultTrial,
        measure=MeasureAnkleFaultTrial,
        fault=AnkleSensorFault,
        onsets=AnkleFaultOnsets,
        bad_parameter="safety: {stop_fraction: 1.5}",
    )
