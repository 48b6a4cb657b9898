"""The knee experiment in the fault matrix (``rehab-drake faults knee-self-paced``,
``rehab_drake.diagrams.faults``): its short trial, the faults its sensor gets (a table of
data, ``KNEE_FAULTS``), their onsets and the measures of a trial (``KneeFaultHooks``)."""

import dataclasses as dc

import numpy as np

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.diagrams.faults import CommandsSafe, FirstProtectiveStop, MeasuredTrial
from rehab_drake.diagrams.knee_self_paced.diagram import (
    FitKneeRdmp,
    KneeCommandLimits,
    MakeKneeSelfPacedDiagram,
)
from rehab_drake.diagrams.knee_self_paced.metrics import (
    CountReversals,
    KneeForceOnLimb,
    ReversalTimes,
)
from rehab_drake.diagrams.knee_self_paced.run import SimulateKneeTrial
from rehab_drake.diagrams.knee_self_paced.scenario import KneeSelfPacedScenario
from rehab_drake.diagrams.registry import FaultHooks
from rehab_drake.learning import fit_gmr
from rehab_drake.models.lower_limb_pr4.kinematics import LowerLimbPr4Kinematics
from rehab_drake.systems import (
    FaultRow,
)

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
        SimulateKneeTrial(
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
        logs = SimulateKneeTrial(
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
    r["command_lower"], r["command_upper"] = KneeCommandLimits(scenario, built.station)
    r.meta.update(
        logged_samples=int(len(logs["time"])),
        duration=float(scenario.stage3_duration),
        force_limit_N=scenario.safety.limit,
        safety_enabled=scenario.safety.enabled,
    )
    return r


#: The force/torque sensor's wrench channels [Mx, My, Mz, Fx, Fy, Fz] that carry forces.
_FORCES = (3, 4, 5)

#: The fault of each type the knee's force/torque sensor gets in the matrix (``FaultRow``'s
#: table: SensorFault's arguments, one dict or several per row): NaN for 0.5 s, a 2 s
#: dropout, stuck at 0 for 2 s (every channel), a 300 N spike on Fz for 50 ms, the forces
#: clipped at 10 N for 3 s (a sensor whose range is too small for the task), a bias
#: drifting at 100 N/s on Fz for 5 s, and a 1 s burst of 30 N (3 N m) noise.
KNEE_FAULTS = {
    "nan": dict(duration=0.5),
    "dropout": dict(duration=2.0),
    "stuck": dict(duration=2.0, magnitude=0.0),
    "spike": dict(duration=0.05, magnitude=300.0, channels=(5,)),
    "saturation": dict(duration=3.0, magnitude=10.0, channels=_FORCES),
    "bias_drift": dict(duration=5.0, magnitude=100.0, channels=(5,)),
    "noise_burst": (
        dict(duration=1.0, magnitude=30.0, channels=_FORCES),
        dict(duration=1.0, magnitude=3.0, channels=(0, 1, 2)),
    ),
}


def KneeSensorFault(fault_type: str, onset: float):
    """The faults (SensorFault) of ``fault_type`` from ``onset`` s, as ``KNEE_FAULTS`` says."""
    return FaultRow(fault_type, onset, KNEE_FAULTS)


def MeasureKneeFaultTrial(r) -> dict:
    """The fault matrix's measures of a ``RunKneeFaultTrial`` results object (see
    ``FaultHooks.measure``): commands sent to the plant (the supervisor's ``safe_command``,
    or the RDMP's command without it) that are non-finite or outside the command limits;
    samples of the true force (the sensor's reading before the injected fault) over the
    region's limit; the first protective stop."""

    sent = r.safe_command[:, :4] if "safe_command" in r else r.q_ref
    lower, upper = r.command_lower, r.command_upper
    ok = CommandsSafe(sent, lower, upper)
    force = KneeForceOnLimb(r.wrench)
    return MeasuredTrial(
        ok,
        force,
        float(r.meta["force_limit_N"]),
        FirstProtectiveStop(r),
        ReversalTimes(r.time, r.nu) if "nu" in r else [],
        len(r.time),
        reversals=CountReversals(r.nu) if "nu" in r else None,
    )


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
    return FaultHooks(
        prepare=PrepareKneeFaultTrials,
        short_scenario=KneeFaultScenario,
        run=RunKneeFaultTrial,
        measure=MeasureKneeFaultTrial,
        fault=KneeSensorFault,
        onsets=KneeFaultOnsets,
        bad_parameter="safety: {stop_fraction: 1.5}",
    )
