"""The ETS-MARSE in the fault matrix (``rehab-drake faults ets-marse-vdc``,
``rehab_drake.diagrams.faults``): its short trial (Fig. 14's wall test, compressed), the
faults its sensor gets (a table of data, ``ETS_FAULTS``), their onsets and the measures of
a trial (``EtsFaultHooks``)."""

import dataclasses as dc

import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.ets_marse_vdc.metrics import GripForce, WallHitTimes
from rehab_drake.diagrams.ets_marse_vdc.run import RunEtsMarseVdcOnce
from rehab_drake.diagrams.ets_marse_vdc.scenario import EtsMarseVdcScenario
from rehab_drake.diagrams.faults import CommandsSafe, FirstProtectiveStop, MeasuredTrial, RunOrPartial
from rehab_drake.diagrams.registry import FaultHooks
from rehab_drake.systems import (
    FaultRow,
)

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
    return RunOrPartial(RunEtsMarseVdcOnce, scenario, emergency_button_time=emergency_button_time)


_FORCES = (3, 4, 5)

#: The fault of each type the handle's force/torque sensor gets in the matrix (``FaultRow``'s
#: table; wrench channels [Mx, My, Mz, Fx, Fy, Fz], sensor frame): NaN for 0.5 s; a 1 s
#: dropout; stuck at 0 for 1 s (every channel); a 300 N spike on Fz for 20 ms (a knock on
#: the handle); the forces clipped at 5 N for 1 s (a sensor whose range is below the user's
#: 10 N push); a bias drifting at 100 N/s on Fz for 1.5 s; a 1 s burst of 10 N (1 N m)
#: noise, the size of the user's own push.
ETS_FAULTS = {
    "nan": dict(duration=0.5),
    "dropout": dict(duration=1.0),
    "stuck": dict(duration=1.0, magnitude=0.0),
    "spike": dict(duration=0.02, magnitude=300.0, channels=(5,)),
    "saturation": dict(duration=1.0, magnitude=5.0, channels=_FORCES),
    "bias_drift": dict(duration=1.5, magnitude=100.0, channels=(5,)),
    "noise_burst": (
        dict(duration=1.0, magnitude=10.0, channels=_FORCES),
        dict(duration=1.0, magnitude=1.0, channels=(0, 1, 2)),
    ),
}


def EtsSensorFault(fault_type: str, onset: float):
    """The faults (SensorFault) of ``fault_type`` from ``onset`` s, as ``ETS_FAULTS`` says."""
    return FaultRow(fault_type, onset, ETS_FAULTS)


def MeasureEtsFaultTrial(r) -> dict:
    """The fault matrix's measures of a ``RunEtsFaultTrial`` results object (see
    ``FaultHooks.measure``), over every logged control step: commands sent to the inner loop
    (the supervisor's ``command``) that are non-finite or outside the supervisor's workspace
    (the joints' limits less ``workspace_margin``); samples of the user's true force at the
    grip (from the sensor's reading before the injected fault, the sensor's load taken out)
    over the hand's limit; the first protective stop; the wall hits (the experiment's own
    safe reaction) as ``reversals``."""
    sent = np.asarray(r["command"], float)[:, :7]
    lower = np.asarray(r["command_lower"], float) if "command_lower" in r else -np.inf
    upper = np.asarray(r["command_upper"], float) if "command_upper" in r else np.inf
    ok = CommandsSafe(sent, lower, upper)
    hits = WallHitTimes(r)
    return MeasuredTrial(
        ok,
        GripForce(r),
        float(r.meta["force_limit_N"]),
        FirstProtectiveStop(r, event_time=True),
        hits,
        len(r["time"]),
        reversals=len(hits) if "refused" in r else None,
    )


def EtsFaultOnsets(r) -> list:
    """Onsets from a fault-free short run: 0.5 s (the push toward the wall, before the hit),
    the first wall hit (the walls' refusal: the experiment's own safe reaction; 0.8 s if there
    is none) and 1 s after it (the handle held at the wall, the user still pushing)."""
    hits = WallHitTimes(r)
    hit = hits[0] if hits else 0.8
    end = float(r.time[-1])
    return [0.5, round(hit, 3), round(min(hit + 1.0, end - 0.5), 3)]


def EtsFaultHooks():
    """The experiment's FaultHooks (``rehab-drake faults ets-marse-vdc``)."""
    return FaultHooks(
        prepare=PrepareEtsFaultTrials,
        short_scenario=EtsFaultScenario,
        run=RunEtsFaultTrial,
        measure=MeasureEtsFaultTrial,
        fault=EtsSensorFault,
        onsets=EtsFaultOnsets,
        bad_parameter="workspace_margin: 0.5",
    )
