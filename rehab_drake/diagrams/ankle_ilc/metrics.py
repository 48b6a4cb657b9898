"""What the ankle ILC run measured, per repetition (paper 001, Figs. 8-10, 14-15, Table 2)."""

import dataclasses as dc
import typing

import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.ankle_ilc.scenario import AnkleIlcScenario
from rehab_drake.diagrams.registry import ExperimentMetrics
from rehab_drake.systems import CalcJointTrackingStatistics, JointTrackingStatistics

DOF = ("z", "beta", "gamma")
UNITS = ("N", "N m", "N m")


@dc.dataclass(frozen=True)
class AnkleIlcMetrics(ExperimentMetrics):
    """Per repetition r (arrays of length R): ``duration`` s, ``peak_force`` (R, 3) the
    largest |F| per degree of freedom, ``passed`` whether |e_q| passed a threshold,
    ``peak_offset`` (R, 3) the largest |phi|, ``peak_error_norm`` the largest phase-stopping
    epsilon; ``first_under`` the first repetition wholly under every threshold (None if
    none); ``tracking`` Table 2's statistics of the joints against their command;
    ``max_command_jerk`` (m/s^3) of the joint command over the run (third differences);
    ``thresholds`` the memory's; ``results`` and ``scenario`` the run's (ExperimentMetrics).
    The loop-closure gap is the benchmark's to report."""

    duration: np.ndarray
    peak_force: np.ndarray
    passed: np.ndarray
    peak_offset: np.ndarray
    peak_error_norm: np.ndarray
    first_under: typing.Optional[int]
    tracking: JointTrackingStatistics
    max_command_jerk: float
    thresholds: tuple

    def scalars(self) -> dict:
        """What a sweep tabulates: the repetitions, those passed, the first wholly under the
        thresholds (-1 if none), the last repetition's peak force per degree of freedom
        (``last_peak_force_<k>``), the command's jerk and the supervisor's protective stops
        (0 or 1: a stop ends the session)."""
        peak = np.atleast_2d(np.asarray(self.peak_force, float))
        out = dict(
            repetitions=int(len(self.duration)),
            passed=int(np.sum(self.passed)),
            first_under=-1 if self.first_under is None else int(self.first_under),
            max_command_jerk=float(self.max_command_jerk),
            safety_stops=int(self.results.meta["safety_stops"]),
        )
        for k in range(peak.shape[1]):
            out[f"last_peak_force_{k}"] = float(peak[-1, k])
        return out


def RepetitionRows(r: Results) -> list:
    """The samples of each repetition while the exercise is under way (nu > 0), split where
    the logged phase jumps back up (the memory's own ``repetition`` output is one sample
    behind the phase)."""
    phase = r["phase"][:, 0]
    reps = np.concatenate([[0], np.cumsum(np.diff(phase) > 1e-9)])
    moving = r["nu"][:, 0] > 0  # not the settle, not held by the emergency stop
    rows = [np.flatnonzero((reps == k) & moving) for k in range(int(reps.max()) + 1)]
    return [k for k in rows if k.size > 1]


def MeasureAnkleIlc(r: Results, scenario: AnkleIlcScenario) -> AnkleIlcMetrics:
    """The metrics of a ``RunAnkleIlc`` results object of ``scenario`` (its thresholds and
    settle time)."""
    rows = RepetitionRows(r)
    moving = r["nu"][:, 0] > 0
    t = r["time"]
    th = np.array(scenario.ilc.threshold)
    duration = np.array([t[k[-1]] - t[k[0]] for k in rows])
    peak_force = np.array([np.abs(r["force"][k]).max(axis=0) for k in rows])
    passed = np.array([bool(np.any(np.abs(r["force_error"][k]) > th)) for k in rows])
    peak_offset = np.array([np.abs(r["offset"][k]).max(axis=0) for k in rows])
    peak_eps = np.array([r["error_norm"][k, 0].max() for k in rows])
    under = np.flatnonzero(~passed)
    after = moving & (t >= scenario.settle_time)
    h = t[1] - t[0]
    jerk = np.abs(np.diff(r["joint_command"][after], n=3, axis=0)).max() / h**3 if after.sum() > 4 else 0.0
    return AnkleIlcMetrics(
        duration=duration,
        peak_force=peak_force,
        passed=passed,
        peak_offset=peak_offset,
        peak_error_norm=peak_eps,
        first_under=int(under[0]) if under.size else None,
        tracking=CalcJointTrackingStatistics(r["joint_command"][after], r["joints"][after]),
        max_command_jerk=float(jerk),
        thresholds=tuple(th),
        results=r,
        scenario=scenario,
    )


def FormatAnkleIlcSummary(m: AnkleIlcMetrics) -> str:
    """The one-screen summary of a run (the experiment's ``summary``): the repetitions'
    table, the thresholds, Table 2's tracking, the safety counts and the protective stop."""
    r = m.results
    lines = [
        f"ankle ILC on the 3-PRS: {len(m.duration)} repetitions, {r.meta['simulated_s']:.1f} s simulated "
        f"in {r.meta['wall_s']:.1f} s ({r.meta['realtime_factor']:.1f}x real time)"
        + ("" if r.meta["finished"] else ", STOPPED before the last repetition ended"),
        f"{'rep':>4}{'time s':>8}"
        + "".join(f"{'|F_' + d + '| ' + u:>13}" for d, u in zip(DOF, UNITS, strict=True))
        + "".join(f"{'|phi_' + d + '|':>11}" for d in DOF)
        + f"{'eps':>7}{'passed':>8}",
    ]
    for k in range(len(m.duration)):
        lines.append(
            f"{k:>4}{m.duration[k]:>8.2f}"
            + "".join(f"{v:>13.2f}" for v in m.peak_force[k])
            + "".join(f"{v:>11.4f}" for v in m.peak_offset[k])
            + f"{m.peak_error_norm[k]:>7.2f}{'yes' if m.passed[k] else 'no':>8}"
        )
    lines.append(
        "thresholds "
        + ", ".join(f"{d} {v:g} {u}" for d, v, u in zip(DOF, m.thresholds, UNITS, strict=True))
        + "; first repetition wholly under them: "
        + (str(m.first_under) if m.first_under is not None else "none")
    )
    lines.append("joint tracking against the command (paper 001, Table 2):")
    lines.append(m.tracking.Format())
    meta = r.meta
    lines.append(
        f"safety: {meta['workspace_clamps']} workspace clamps, {meta['rate_limits']} rate limits, "
        f"{meta['ilc_clips']} correction clips, faults ilc {meta['ilc_faults']} / dmp {meta['dmp_faults']} / "
        f"command {meta['command_faults']} / stop {meta['estop_faults']}; max command jerk "
        f"{m.max_command_jerk:.3g} m/s^3"
    )
    lines.append(ProtectiveStopLine(r))
    return "\n".join(lines)


def ProtectiveStopLine(r: Results) -> str:
    """One line on the supervisor: off, no stop, or the stop's reason and time and what the
    robot did (it came to the soft stop's rest pose; the session ended there)."""
    meta = r.meta
    if not meta.get("safety_enabled", False):
        return "protective stop: supervisor off (safety.enabled false)"
    limit = meta.get("force_limit_N", float("nan"))
    if meta.get("protective_stop", "none") == "none":
        return f"protective stop: none (force limit {limit:g} N, the lower leg's)"
    return (
        f"protective stop: {meta['protective_stop']} at {meta['stop_time_s']:.2f} s; the robot came "
        f"softly to rest (heave 0.3 m, roll = pitch = 0), the phase held, and the session ended at "
        f"{meta['simulated_s']:.1f} s"
    )


# -- the fault matrix (rehab_drake.diagrams.faults) ---------------------------------------------
def AnkleForceOnLimb(wrench) -> np.ndarray:
    """|[f_x, f_y, f_z]| of the sensor's (tared) wrenches, N: the force the supervisor
    compares with the lower leg's limit (the moments are not part of it)."""
    return np.linalg.norm(np.asarray(wrench, float)[..., 3:6], axis=-1)


def PhaseStops(r) -> list:
    """The episodes in which the memory's excess over the threshold (``error_norm`` > 0)
    slows or holds the phase (eq. 15), the experiment's own reaction to a force passing
    the therapist's threshold: [(start s, end s)], the end the last sample's time for an
    episode still under way."""
    t = np.asarray(r["time"], float)
    on = np.asarray(r["error_norm"], float)[:, 0] > 0.0  # inf (a non-finite input) holds too
    edges = np.diff(np.concatenate([[0], on.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in zip(starts, ends, strict=True)]
