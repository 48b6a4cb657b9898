"""What the self-paced gate on the 3-PRS shows in numbers (``MeasureAnkleSelfPaced``, the
experiment's ``measure``) and its one-screen summary (``FormatAnkleSelfPacedSummary``): the
reversals, the z-scores, the furthest phase, the peak moments, the force on the foot
against its body region's limit and the protective stop."""

import dataclasses as dc

import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.registry import ExperimentMetrics

__all__ = [
    "AnkleForceOnFoot",
    "AnkleReversalTimes",
    "AnkleSelfPacedMetrics",
    "FormatAnkleSelfPacedSummary",
    "FormatAnkleStops",
    "MeasureAnkleSelfPaced",
]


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


@dc.dataclass(frozen=True)
class AnkleSelfPacedMetrics(ExperimentMetrics):
    """What a run of the gate on the 3-PRS measured (N m, N, s); ``results`` and
    ``scenario`` are the run's (ExperimentMetrics).

    reversals: stage 3's reversals (nu crossing below 0).
    healthy_min_nu, healthy_peak_z: the healthy check's least nu and largest z-score.
    healthy_finished: the healthy check reached the end of the exercise.
    check_reversals: the healthy check's reversals (a healthy foot the gate turns back).
    peak_z, furthest_phase: stage 3's largest z-score and furthest (smallest) phase.
    healthy_peak_moment, injured_peak_moment: the peak dorsiflexion moments.
    first_reversal_s: stage 3's first reversal (NaN if none).
    max_force_N: stage 3's largest force on the foot (``AnkleForceOnFoot``, the
        supervisor's quantity; NaN without a finite one).
    safety_stops: the protective stops of all stages.
    """

    reversals: int
    healthy_min_nu: float
    healthy_peak_z: float
    healthy_finished: bool
    check_reversals: int
    peak_z: float
    furthest_phase: float
    healthy_peak_moment: float
    injured_peak_moment: float
    first_reversal_s: float
    max_force_N: float
    safety_stops: int


def MeasureAnkleSelfPaced(r: Results, scenario=None) -> AnkleSelfPacedMetrics:
    """The metrics of a ``RunAnkleSelfPaced`` results object (``scenario``: the one it ran,
    kept with the metrics)."""
    nu = np.asarray(r["nu"], float)
    check_nu = np.asarray(r["check_nu"], float)
    reversals = AnkleReversalTimes(r["time"], nu)
    force = AnkleForceOnFoot(r["wrench"]) if "wrench" in r else np.array([])
    finite = force[np.isfinite(force)]
    return AnkleSelfPacedMetrics(
        reversals=int(np.sum((nu[1:] < 0) & (nu[:-1] >= 0))),
        healthy_min_nu=float(np.min(check_nu)),
        healthy_peak_z=float(np.max(r["check_z"])),
        healthy_finished=bool(r["check_phase"][-1] <= np.min(r["demo_phase"]) + 1e-9),
        check_reversals=int(np.sum((check_nu[:-1] >= 0) & (check_nu[1:] < 0))),
        peak_z=float(np.max(r["z"])),
        furthest_phase=float(np.min(r["phase"])),
        healthy_peak_moment=float(np.max(r["demo_force"])),
        injured_peak_moment=float(np.max(r["force"])),
        first_reversal_s=reversals[0] if reversals else float("nan"),
        max_force_N=float(finite.max()) if finite.size else float("nan"),
        safety_stops=int(r.meta["safety_stops"]),
        results=r,
        scenario=scenario,
    )


def FormatAnkleStops(r: Results) -> str:
    """Stage 3's protective stop as text: "supervisor off", "none", or its reason and time."""
    from rehab_drake.systems import StopReason

    if not r.meta.get("safety_enabled", False) or "safety" not in r:
        return "supervisor off (safety.enabled: false)"
    stopped = np.flatnonzero(r["safety"][:, 0] == 1.0)
    if not stopped.size:
        return f"none in stage 3 ({int(r.meta.get('safety_stops', 0))} in all stages)"
    k = stopped[0]
    reason = StopReason(int(r["safety"][k, 1])).label
    return f"{reason} at {r['time'][k]:.2f} s in stage 3, the robot came softly to its rest pose"


def FormatAnkleSelfPacedSummary(m: AnkleSelfPacedMetrics) -> str:
    """The one-screen summary of a run (the experiment's ``summary``)."""
    r = m.results
    lines = [
        f"paper 000's gate on the 3-PRS (paper 001's robot and foot), {r.meta['wall_s']:.1f} s wall",
        f"healthy peak dorsiflexion moment {m.healthy_peak_moment:.2f} N m, "
        f"injured {m.injured_peak_moment:.2f} N m",
        f"healthy run through the gate: min nu {m.healthy_min_nu:.3f}, peak z {m.healthy_peak_z:.1f}, "
        f"{'reached' if m.healthy_finished else 'did not reach'} the end",
        f"stage 3 (injured): {m.reversals} reversals, peak z {m.peak_z:.1f}, "
        f"furthest phase {m.furthest_phase:.3f}",
        f"protective stop (supervisor, limit {r.meta['force_limit_N']:g} N): {FormatAnkleStops(r)}",
    ]
    return "\n".join(lines)
