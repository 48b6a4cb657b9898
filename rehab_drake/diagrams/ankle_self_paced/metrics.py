"""Measures of the self-paced gate on the 3-PRS for the fault matrix: the commands sent to
the robot, the force on the foot against its body region's limit, the protective stop and
the gate's reversals (``MeasureAnkleFaultTrial``); a sweep's per-run metrics
(``AnkleSelfPacedRunMetrics``, the experiment's ``Experiment.metrics``)."""

import numpy as np

from rehab_drake.diagrams.faults import FirstProtectiveStop, MeasuredTrial

__all__ = ["AnkleForceOnFoot", "AnkleReversalTimes", "AnkleSelfPacedRunMetrics", "MeasureAnkleFaultTrial"]


def AnkleForceOnFoot(wrench) -> np.ndarray:
    """|[Fx, Fy, Fz]| of the sensor's (tared) wrenches, N: the force the supervisor compares
    with the body region's limit (the moments are the gate's signal, not a contact force)."""
    w = np.asarray(wrench, float)
    return np.linalg.norm(w[..., 3:6], axis=-1)


def AnkleReversalTimes(t, nu) -> list:
    """The times (s) of the gate's reversals: the first sample after each downward zero
    crossing of nu."""
    nu = np.asarray(nu, float)
    return [float(x) for x in np.asarray(t)[np.flatnonzero((nu[:-1] >= 0) & (nu[1:] < 0)) + 1]]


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
    ok = np.all(np.isfinite(sent), axis=1) & np.all(sent >= lower, axis=1) & np.all(sent <= upper, axis=1)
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


def AnkleSelfPacedRunMetrics(scenario, results_path=None) -> dict:
    """``Experiment.metrics`` for sweeps: one headless run of ``scenario``
    (``RunAnkleSelfPaced``: the healthy demonstrations, the GMR, the healthy check through
    the gate and stage 3 with the injured foot) as plain scalars: ``MeasureAnkleSelfPaced``'s
    measures (stage 3's ``reversals``, ``peak_z``, ``furthest_phase``; the healthy check's
    ``healthy_min_nu``, ``healthy_peak_z``, ``healthy_finished``; the peak dorsiflexion
    moments), the healthy check's reversals ``check_reversals`` (a healthy foot the gate
    turns back), stage 3's first reversal ``first_reversal_s`` (NaN if none) and largest
    force on the foot ``max_force_N`` (``AnkleForceOnFoot``, the supervisor's quantity), the
    protective stops of all stages ``safety_stops`` and the run's ``wall_s``. It writes
    nothing unless given ``results_path``, where it saves the run's Results
    (``Results.save``: atomic)."""
    import time

    from rehab_drake.diagrams.ankle_self_paced.run import MeasureAnkleSelfPaced, RunAnkleSelfPaced

    start = time.perf_counter()
    r, _ = RunAnkleSelfPaced(scenario)
    if results_path is not None:
        r.save(results_path)
    out = MeasureAnkleSelfPaced(r)
    check_nu = np.asarray(r["check_nu"], float)
    reversals = AnkleReversalTimes(r["time"], r["nu"])
    force = AnkleForceOnFoot(r["wrench"]) if "wrench" in r else np.array([])
    finite = force[np.isfinite(force)]
    out.update(
        check_reversals=int(np.sum((check_nu[:-1] >= 0) & (check_nu[1:] < 0))),
        first_reversal_s=reversals[0] if reversals else float("nan"),
        max_force_N=float(finite.max()) if finite.size else float("nan"),
        safety_stops=int(r.meta["safety_stops"]),
        wall_s=time.perf_counter() - start,
    )
    return out
