"""What paper 002's experiments measure (``MeasureEtsMarseVdc``) and the one-screen summary
(``FormatEtsMarseVdcSummary``).

- Fig. 10 (passive): the Cartesian tracking error of the grip centre against the planned
  square (p(q) - p(q_d)), RMS and largest, over the whole run and from point A on.
- Figs. 11-13 (band): per help level, the deflection of the grip centre from the planned
  square (RMS and largest), the inner loop's error against the admittance's command, and
  the band's force at the handle (largest).
- Figs. 14-15 (walls): the handle's largest penetration through the wall (measured, and of
  the command), the hits, and in mode 2 the phases' start times and lengths and the user's
  force during them.
- Comparison: the RMS Cartesian error of each controller and subject, its mean, standard
  deviation and range per controller, and the spreads' ratios to VDC's.
- The supervisor: the protective stops (``protective_stops``; the summary names each one's
  reason and time); the user's force at the grip and the wall hits, which the fault matrix
  (``faults.py``) measures too.
"""

import dataclasses as dc
import typing

import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.ets_marse_vdc.scenario import EtsMarseVdcScenario
from rehab_drake.diagrams.faults import FirstProtectiveStop
from rehab_drake.diagrams.registry import ExperimentMetrics
from rehab_drake.systems import (
    PHASE_FREE,
    PHASE_RETURNING,
    PHASE_STOPPED,
    PHASE_WAITING,
)


@dc.dataclass(frozen=True)
class EtsMarseVdcMetrics(ExperimentMetrics):
    """Named numbers of the experiment (``values``: name -> float, lengths in m, times in s)
    and, for the comparison, ``table``: rows (subject, arm scale, controller, RMS error m,
    largest error m); ``results`` and ``scenario`` are the run's (ExperimentMetrics)."""

    experiment: str
    values: typing.Dict[str, float] = dc.field(default_factory=dict)
    table: typing.List[tuple] = dc.field(default_factory=list)

    @property
    def runs(self) -> dict:
        """The runs measured, by name (``EtsMarseVdcRuns``)."""
        return EtsMarseVdcRuns(self.results)

    def scalars(self) -> dict:
        """What a sweep tabulates: every named number (``values``) as a float."""
        return {k: float(v) for k, v in self.values.items()}


def EtsMarseVdcRuns(results: Results) -> dict:
    """The runs {name: Results} of an experiment's Results (``RunEtsMarseVdc``'s): its parts
    (band: ``high``, ``low``; comparison: ``<controller>_<subject>``) or ``{"run": results}``
    for a single run (passive, walls)."""
    return results.Parts() or {"run": results}


def _rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def TrackingError(r, start: float = 0.0) -> tuple:
    """(RMS, largest) of |p - p_plan| (m) from ``start`` s on."""
    keep = r["time"] >= start - 1e-9
    e = np.linalg.norm(r["p"][keep] - r["p_plan"][keep], axis=1)
    return _rms(e), float(e.max()) if e.size else float("nan")


def PhaseStarts(time, phase) -> typing.Dict[int, float]:
    """The first logged time of each phase after the first hit (mode 2), s."""
    out = {}
    for p in (PHASE_STOPPED, PHASE_RETURNING, PHASE_WAITING):
        hits = np.flatnonzero(phase == p)
        if hits.size:
            out[p] = float(time[hits[0]])
    stopped = out.get(PHASE_STOPPED)
    if stopped is not None:
        free = np.flatnonzero((phase == PHASE_FREE) & (time > stopped))
        if free.size:
            out[PHASE_FREE] = float(time[free[0]])
    return out


def MeasureEtsMarseVdc(results: Results, scenario: EtsMarseVdcScenario) -> EtsMarseVdcMetrics:
    """The metrics of ``results`` (RunEtsMarseVdc's) for ``scenario``."""
    m = EtsMarseVdcMetrics(scenario.experiment, results=results, scenario=scenario)
    runs = m.runs
    v = m.values
    sq = scenario.square
    at_a = sq.hold_time + sq.approach_time
    if scenario.experiment == "passive":
        r = runs["run"]
        v["rms_error"], v["max_error"] = TrackingError(r)
        v["rms_error_from_A"], v["max_error_from_A"] = TrackingError(r, at_a)
        v["max_joint_error_rad"] = float(np.abs(r["q"] - r["plan"][:, :7]).max())
        v["realtime_rate"] = float(r.meta["realtime_rate"])
    elif scenario.experiment == "band":
        for help, r in runs.items():
            v[f"{help}_deflection_rms"], v[f"{help}_deflection_max"] = TrackingError(r, at_a)
            e = np.linalg.norm(r["p"] - r["p_command"], axis=1)
            v[f"{help}_command_error_rms"], v[f"{help}_command_error_max"] = _rms(e), float(e.max())
            v[f"{help}_force_max"] = float(np.linalg.norm(r["wrench"][:, 3:], axis=1).max())
            v[f"{help}_delta_q_max"] = float(np.abs(r["delta_q"]).max())
            v[f"{help}_realtime_rate"] = float(r.meta["realtime_rate"])
        if "high" in runs and "low" in runs:
            v["deflection_rms_high_minus_low"] = v["high_deflection_rms"] - v["low_deflection_rms"]
    elif scenario.experiment == "walls":
        r = runs["run"]
        v["max_penetration"] = float(max(r["wall_distance"].max(), 0.0))
        v["max_command_penetration"] = float(max(r["command_wall_distance"].max(), 0.0))
        v["hits"] = float(r.meta["wall_hits"])
        refused = np.flatnonzero(r["refused"] > 0.5)
        v["first_hit_time"] = float(r["time"][refused[0]]) if refused.size else float("nan")
        v["max_user_force"] = float(np.linalg.norm(r["user_force"], axis=1).max())
        v["realtime_rate"] = float(r.meta["realtime_rate"])
        y = r["p"][:, 1]
        v["max_y"] = float(y.max())
        if scenario.walls.mode == 2:
            starts = PhaseStarts(r["time"], r["phase"])
            names = {PHASE_STOPPED: "stopped", PHASE_RETURNING: "returning", PHASE_WAITING: "waiting"}
            for p, name in names.items():
                v[f"{name}_start"] = starts.get(p, float("nan"))
            v["free_again"] = starts.get(PHASE_FREE, float("nan"))
            v["stopped_time"] = v["returning_start"] - v["stopped_start"]
            v["return_time"] = v["waiting_start"] - v["returning_start"]
            v["wait_time"] = v["free_again"] - v["waiting_start"]
            during = (r["phase"] != PHASE_FREE) & (r["time"] > v["stopped_start"] + 0.5)
            f = np.linalg.norm(r["user_force"][during], axis=1)
            v["user_force_during_phases_max"] = float(f.max()) if f.size else float("nan")
            waiting = r["p"][r["phase"] == PHASE_WAITING]
            v["reset_error"] = (
                float(np.linalg.norm(waiting[-1] - r["reset_point"])) if len(waiting) else float("nan")
            )
    elif scenario.experiment == "comparison":
        for name, r in runs.items():
            kind, subject = name.rsplit("_", 1)
            rms, peak = TrackingError(r)
            m.table.append((int(subject), float(r.meta["arm_scale"]), kind, rms, peak))
        for kind in scenario.comparison.controllers:
            rms = np.array([row[3] for row in m.table if row[2] == kind])
            v[f"{kind}_mean"] = float(rms.mean())
            v[f"{kind}_std"] = float(rms.std())
            v[f"{kind}_range"] = float(rms.max() - rms.min())
        if "vdc" in scenario.comparison.controllers:
            for kind in scenario.comparison.controllers:
                if kind != "vdc" and v["vdc_std"] > 0:
                    v[f"{kind}_std_over_vdc"] = v[f"{kind}_std"] / v["vdc_std"]
    if any(r.meta.get("safety_enabled") for r in runs.values()):
        v["protective_stops"] = float(sum(int(r.meta.get("safety_stops", 0)) for r in runs.values()))
    return m


def FormatComparisonTable(metrics: EtsMarseVdcMetrics) -> str:
    """The comparison's table: one row per subject and controller, RMS and largest error in mm."""
    lines = [f"{'subject':>7} {'arm scale':>9} {'controller':>16} {'RMS mm':>9} {'max mm':>9}"]
    for subject, scale, kind, rms, peak in sorted(metrics.table, key=lambda row: (row[0], row[2])):
        lines.append(f"{subject:>7d} {scale:>9.3f} {kind:>16} {1e3 * rms:>9.4f} {1e3 * peak:>9.4f}")
    return "\n".join(lines)


def FormatEtsMarseVdcSummary(metrics: EtsMarseVdcMetrics) -> str:
    """The one-screen summary (the experiment's ``summary``): the metrics (lengths in mm),
    the comparison's table, the protective stops."""
    lines = [f"ETS-MARSE (paper 002), experiment {metrics.experiment}"]
    for name, value in metrics.values.items():
        keys = ("error", "deflection", "penetration", "max_y", "_mean", "_std", "_range")
        length = any(k in name for k in keys) and not any(k in name for k in ("over", "joint"))
        lines.append(f"  {name}: {1e3 * value:.4g} mm" if length else f"  {name}: {value:.4g}")
    if metrics.table:
        lines.append(FormatComparisonTable(metrics))
    lines += FormatEtsStops(metrics.runs)
    return "\n".join(lines)


def FormatEtsStops(runs: dict) -> list:
    """One summary line per run on the supervisor: off, no stop, or its reason and time."""
    lines = []
    for name, r in runs.items():
        label = "" if len(runs) == 1 else f" ({name})"
        if not r.meta.get("safety_enabled", False):
            if "safety_enabled" in r.meta:
                lines.append(f"  protective stop{label}: supervisor off (safety.enabled: false)")
            continue
        reason, when = FirstProtectiveStop(r, event_time=True)
        limit = f"limit {r.meta['force_limit_N']:g} N"
        if reason is None:
            lines.append(f"  protective stop{label} (supervisor, {limit}): none")
        else:
            lines.append(
                f"  protective stop{label} (supervisor, {limit}): {reason} at {when:.3f} s, the robot held"
            )
    return lines


# -- the protective stop and the fault matrix ---------------------------------------------------
def WallHitTimes(r) -> list:
    """The times (s) the walls began refusing the command (``refused`` rising): the hits."""
    if "refused" not in r:
        return []
    refused = np.asarray(r["refused"], float) > 0.5
    starts = np.flatnonzero(refused[1:] & ~refused[:-1]) + 1
    if refused.size and refused[0]:
        starts = np.concatenate([[0], starts])
    return [float(r["time"][k]) for k in starts]


def GripForce(r, true: bool = True) -> np.ndarray:
    """|f| of the user's wrench at the grip (N): the true one (``true_wrench`` when faults were
    injected, else ``wrench``) or, with ``true`` False, the one the admittance and the
    supervisor got."""
    key = "true_wrench" if true and "true_wrench" in r else "wrench"
    return np.linalg.norm(np.asarray(r[key], float)[:, 3:6], axis=1)
