"""What the synthetic self-paced run shows in numbers (``MeasureSyntheticSelfPaced``, the
experiment's ``measure``) and its one-screen summary."""

import dataclasses as dc

import numpy as np

from rehab_drake.diagrams.knee_self_paced.metrics import (
    CountExceedances,
    CountForwardPasses,
    CountReversals,
    TransitionTimes,
)
from rehab_drake.diagrams.registry import ExperimentMetrics


@dc.dataclass(frozen=True)
class SyntheticSelfPacedMetrics(ExperimentMetrics):
    """Forward passes, exceedances of the band and reversals (as ``knee_self_paced.metrics``
    defines them), the peak z-score, the slowest fall and the fastest rise of nu (s, NaN
    without one), the lowest phase reached and the exercise's end x_f; ``results`` and
    ``scenario`` are the run's (ExperimentMetrics)."""

    forward_passes: int
    exceedances: int
    reversals: int
    peak_z: float
    slowest_fall_s: float
    fastest_rise_s: float
    lowest_phase: float
    x_f: float


def MeasureSyntheticSelfPaced(r, scenario) -> SyntheticSelfPacedMetrics:
    """The metrics of a ``RunSyntheticSelfPaced`` results object of ``scenario`` (its gate's
    threshold and rule)."""
    falls, rises = TransitionTimes(r.time, r.nu)
    return SyntheticSelfPacedMetrics(
        forward_passes=CountForwardPasses(r.nu),
        exceedances=CountExceedances(r.z, scenario.gate.z_lim, scenario.gate.one_sided),
        reversals=CountReversals(r.nu),
        peak_z=float(np.max(r.z)),
        slowest_fall_s=float(max(falls)) if falls else float("nan"),
        fastest_rise_s=float(min(rises)) if rises else float("nan"),
        lowest_phase=float(np.min(r.phase)),
        x_f=float(r.meta["x_f"]),
        results=r,
        scenario=scenario,
    )


def FormatSyntheticSelfPacedSummary(m: SyntheticSelfPacedMetrics) -> str:
    """Simulated and wall time, forward passes, exceedances and reversals, peak z, the
    transition times of nu and the lowest phase reached (the experiment's ``summary``)."""
    r, scenario = m.results, m.scenario
    lines = [
        "rehab_drake: reversible DMP + GMR z-score gate + synthetic impaired limb (no robot)",
        f"  simulated {scenario.duration:.1f} s in {r.meta['wall_s']:.2f} s wall",
        f"  forward passes: {m.forward_passes}, exceedances of the band: {m.exceedances}, "
        f"reversals: {m.reversals}, peak z: {m.peak_z:.1f} (z_lim {scenario.gate.z_lim:g})",
    ]
    if np.isfinite(m.slowest_fall_s) and np.isfinite(m.fastest_rise_s):
        lines.append(f"  nu 1 -> -1 in {m.slowest_fall_s:.2f} s, -1 -> 1 in {m.fastest_rise_s:.2f} s")
    lines.append(f"  lowest phase reached: {m.lowest_phase:.3f} (the exercise ends at {m.x_f:.4f})")
    return "\n".join(lines)
