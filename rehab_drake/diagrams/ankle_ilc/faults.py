"""The ankle ILC experiment in the fault matrix (``rehab-drake faults ankle-ilc``,
``rehab_drake.diagrams.faults``): its short trial, the faults its sensor gets (a table of
data, ``ANKLE_ILC_FAULTS``), their onsets and the measures of a trial
(``AnkleIlcFaultHooks``)."""

import dataclasses as dc

import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.ankle_ilc.diagram import FitAnkleExerciseDmp
from rehab_drake.diagrams.ankle_ilc.metrics import AnkleForceOnLimb, PhaseStops
from rehab_drake.diagrams.ankle_ilc.run import RunAnkleIlc
from rehab_drake.diagrams.ankle_ilc.scenario import AnkleIlcScenario
from rehab_drake.diagrams.faults import CommandsSafe, FirstProtectiveStop, MeasuredTrial, RunOrPartial
from rehab_drake.diagrams.registry import FaultHooks
from rehab_drake.systems import (
    FaultRow,
)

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
    r = RunOrPartial(
        RunAnkleIlc,
        scenario,
        dmp_model=prepared,
        emergency_button_time=emergency_button_time,
        fault_logs=True,
    )
    r.meta.update(logged_samples=int(len(r["time"])), duration=float(r.meta["simulated_s"]))
    return r


_FORCES, _MOMENTS = (3, 4, 5), (0, 1, 2)

#: The fault of each type the ankle's force/torque sensor gets in the matrix (``FaultRow``'s
#: table; wrench channels [m_x, m_y, m_z, f_x, f_y, f_z]): NaN for 0.5 s, a 2 s dropout,
#: stuck at 0 for 2 s (every channel), a 300 N spike on f_z for 50 ms, the reading clipped
#: for 3 s at 4 N (forces) and 1 N m (moments), below every threshold of the memory (a
#: sensor whose range is far too small: it hides the force from the memory and the
#: supervisor alike), a bias drifting at 100 N/s on f_z for 5 s, and a 1 s burst of 30 N
#: (3 N m) noise: the same spike, drift and burst as the knee's sensor gets.
ANKLE_ILC_FAULTS = {
    "nan": dict(duration=0.5),
    "dropout": dict(duration=2.0),
    "stuck": dict(duration=2.0, magnitude=0.0),
    "spike": dict(duration=0.05, magnitude=300.0, channels=(5,)),
    "saturation": (
        dict(duration=3.0, magnitude=4.0, channels=_FORCES),
        dict(duration=3.0, magnitude=1.0, channels=_MOMENTS),
    ),
    "bias_drift": dict(duration=5.0, magnitude=100.0, channels=(5,)),
    "noise_burst": (
        dict(duration=1.0, magnitude=30.0, channels=_FORCES),
        dict(duration=1.0, magnitude=3.0, channels=_MOMENTS),
    ),
}


def AnkleIlcSensorFault(fault_type: str, onset: float):
    """The faults (SensorFault) of ``fault_type`` from ``onset`` s, as ``ANKLE_ILC_FAULTS`` says."""
    return FaultRow(fault_type, onset, ANKLE_ILC_FAULTS)


def MeasureAnkleIlcFaultTrial(r) -> dict:
    """The fault matrix's measures of a ``RunAnkleIlcFaultTrial`` results object (see
    ``FaultHooks.measure``): commands sent to the plant (the supervisor's ``safe_command``,
    position and velocity, or the soft stop's ``joint_command`` without it) that are
    non-finite or outside the command limits; samples of the true force over the region's
    limit, the true force being the unfiltered tared reading before the injected fault
    (``contact_wrench``; ``wrench``, the filtered one the control reads, where it is
    missing), which the 1 Hz filter's lag would understate, from the end of the sensor's
    tare on (before it the reading holds the foot's weight resting in the boot, about
    40 N, not a force the robot exerts); the first protective stop; and
    as the experiment's own safe reaction (``reversals``) the phase stops of eq. 15."""
    if "safe_command" in r:
        sent, rate = r.safe_command[:, :3], r.safe_command[:, 3:]
    else:
        sent, rate = r.joint_command, np.zeros_like(r.joint_command)
    lower, upper = r.command_lower, r.command_upper
    ok = CommandsSafe(sent, lower, upper, rate)
    force = AnkleForceOnLimb(r.contact_wrench if "contact_wrench" in r else r.wrench)
    force = force[np.asarray(r.time) >= float(r.meta.get("tare_end_s", 0.0)) - 1e-9]
    return MeasuredTrial(
        ok,
        force,
        float(r.meta["force_limit_N"]),
        FirstProtectiveStop(r),
        [a for a, _ in PhaseStops(r)],
        len(r.time),
    )


def AnkleIlcFaultOnsets(r) -> list:
    """Onsets from a fault-free short run: 1 s into the exercise (before the force passes the
    threshold), the middle of the first phase stop (eq. 15 holding the phase while the force
    passes the threshold: the adaptation; the exercise's start + 5 s if there is none) and
    2 s into the second repetition (the learned offset in use; 3 s before the end with one
    repetition)."""
    t = np.asarray(r["time"], float)
    begin = float(r.meta.get("settle_time", 1.5))
    stops = PhaseStops(r)
    adapting = 0.5 * (stops[0][0] + stops[0][1]) if stops else begin + 5.0
    boundaries = t[np.flatnonzero(np.diff(np.asarray(r["repetition"])) > 0) + 1]
    end = float(t[-1])
    later = float(boundaries[0]) + 2.0 if boundaries.size and boundaries[0] + 2.0 < end - 1.0 else end - 3.0
    return [round(begin + 1.0, 2), round(adapting, 2), round(later, 2)]


def AnkleIlcFaultHooks():
    """The ankle experiment's FaultHooks (``rehab-drake faults ankle-ilc``)."""
    return FaultHooks(
        prepare=PrepareAnkleIlcFaultTrials,
        short_scenario=AnkleIlcFaultScenario,
        run=RunAnkleIlcFaultTrial,
        measure=MeasureAnkleIlcFaultTrial,
        fault=AnkleIlcSensorFault,
        onsets=AnkleIlcFaultOnsets,
        bad_parameter="safety: {stop_fraction: 1.5}",
    )
