"""What the H-MAN path run measured, per cycle (paper 003, Figs. 6-9)."""

import dataclasses as dc

import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.faults import FirstProtectiveStop
from rehab_drake.diagrams.hman_path.scenario import HmanPathScenario
from rehab_drake.diagrams.registry import ExperimentMetrics


@dc.dataclass(frozen=True)
class HmanPathMetrics(ExperimentMetrics):
    """Per cycle j of the robot's circle (arrays of length ``cycles``): ``normal_error`` the
    mean |e_n| (cm; e_n the contouring error against eq. 25's circle), ``tangential_force``
    the mean human force along the tangent f_ht (N, physical sign), ``force_error`` its mean
    |f_ht - f_hdt| (N), ``K_tt``, ``K_nn``, ``D_tt``, ``D_nn`` the adapted gains at the
    cycle's end (N/m, N s/m), ``max_force`` the largest |u| commanded (N, before the 50 N
    clamp); ``desired_force`` f_hdt.

    The learning's convergence (appendix, eqs. 31-34): ``J_rt`` = 1/(2 phi) int over the
    cycle of (X_dt - X_vt)^2 (N m s), X_dt the robot's reference along the tangent and X_vt
    the virtual trajectory that would give f_hdt (eq. 21; with the physical sign of the
    arm's force, X_vt = X_hdt - f_hdt / K_ht, K_ht = m^T K_h m the user's stiffness along
    the tangent); ``delta_J_rt`` its change from the previous cycle (eq. 32; NaN for the
    first). With the learner's update X_dt <- X_dt + phi Delta f (Delta f = f_ht - f_hdt)
    and X_t - X_vt = -Delta f / K_ht, eq. 33 is, before the appendix lets e_t -> 0, exactly

        Delta J_rt = -int (1 / K_ht - phi / 2) Delta f^2 - int e_t Delta f,

    both integrals over the previous cycle (e_t = X_t - X_dt, the tracking error along the
    tangent): ``delta_J_rt_expected``, and ``tracking_term`` the second integral. Eq. 34's
    bound, ``J_rt_bound`` = -int Delta f^2 / K_ht over the previous cycle, holds once the
    tracking term is small; it is what makes Delta J_rt positive in a cycle where the robot
    lags its reference as much as the reference misses X_vt. ``tangential_error`` is the
    RMS of e_t (cm). ``results`` and ``scenario`` are the run's (ExperimentMetrics)."""

    normal_error: np.ndarray
    tangential_force: np.ndarray
    force_error: np.ndarray
    K_tt: np.ndarray
    K_nn: np.ndarray
    D_tt: np.ndarray
    D_nn: np.ndarray
    max_force: np.ndarray
    desired_force: float
    J_rt: np.ndarray
    delta_J_rt: np.ndarray
    delta_J_rt_expected: np.ndarray
    tracking_term: np.ndarray
    J_rt_bound: np.ndarray
    tangential_error: np.ndarray

    def Means(self) -> dict:
        """The trial's averages as Figs. 10-12 give them: the mean over the cycles of each
        cycle's mean (|e_n| cm, f_ht N) or end value (K, D)."""
        return {
            name: float(np.mean(getattr(self, name)))
            for name in ("normal_error", "tangential_force", "force_error", "K_nn", "K_tt", "D_nn", "D_tt")
        }

    def scalars(self) -> dict:
        """What a sweep tabulates: the cycle averages (``Means``), the last cycle's mean f_ht
        and |e_n|, the learner's stops and the controller's gain limits."""
        out = dict(self.Means())
        out.update(
            last_tangential_force=float(self.tangential_force[-1]),
            last_normal_error=float(self.normal_error[-1]),
            learner_stops=int(self.results.meta["learner_stops"]),
            gain_limits=int(self.results.meta["gain_limits"]),
        )
        return out


def CycleRows(r: Results) -> list:
    """The logged samples of each cycle."""
    return [np.flatnonzero(r["cycle"] == j) for j in range(int(r["cycle"].max()) + 1)]


def MeasureHmanPath(r: Results, scenario: HmanPathScenario) -> HmanPathMetrics:
    """The metrics of one run (``RunHmanPath``'s Results) of ``scenario``."""
    rows = CycleRows(r)
    f_ht, K, D = r["f_ht"], r["K"], r["D"]
    last = [k[-1] for k in rows]
    # eqs. 31-34 along the tangent m, from the logged reference and the user's own path
    human = scenario.human_params
    m = r["rotation"][:, :2]
    X_hd = np.array([human.path(t)[0] for t in r["time"]])
    K_ht = human.stiffness_x * m[:, 0] ** 2 + human.stiffness_y * m[:, 1] ** 2
    gap = np.einsum("ij,ij->i", r["X_d"][:, :2] - X_hd, m) + scenario.desired_force / K_ht  # X_dt - X_vt
    dt, phi = scenario.log_period, scenario.learner.phi
    df, e_t = f_ht - scenario.desired_force, r["e"][:, 0]
    J_rt = np.array([0.5 / phi * dt * np.sum(gap[k] ** 2) for k in rows])

    def previous(values):  # per cycle, the integral over the previous one (NaN for the first)
        return np.array([np.nan] + [dt * np.sum(values[k]) for k in rows[:-1]])

    tracking = previous(e_t * df)
    return HmanPathMetrics(
        J_rt=J_rt,
        delta_J_rt=np.concatenate([[np.nan], np.diff(J_rt)]),
        delta_J_rt_expected=-previous((1.0 / K_ht - 0.5 * phi) * df**2) - tracking,
        tracking_term=tracking,
        J_rt_bound=-previous(df**2 / K_ht),
        tangential_error=np.array([100 * np.sqrt(np.mean(r["e"][k, 0] ** 2)) for k in rows]),
        normal_error=np.array([100 * np.abs(r["contouring_error"][k, 0]).mean() for k in rows]),
        tangential_force=np.array([f_ht[k].mean() for k in rows]),
        force_error=np.array([np.abs(f_ht[k] - scenario.desired_force).mean() for k in rows]),
        K_tt=K[last, 0],
        K_nn=K[last, 3],
        D_tt=D[last, 0],
        D_nn=D[last, 3],
        max_force=np.array([np.abs(r["u"][k]).max() for k in rows]),
        desired_force=float(scenario.desired_force),
        results=r,
        scenario=scenario,
    )


def FormatHmanPathSummary(m: HmanPathMetrics) -> str:
    """The one-screen summary of one run: the cycles' table, the safety counts, the stop."""
    r = m.results
    meta = r.meta
    lines = [
        f"H-MAN path control, {meta['mode']} mode (f_hdt = {m.desired_force:g} N), {meta['controller']} "
        f"impedance: {len(m.normal_error)} cycles of {meta['period']:.3f} s, {meta['simulated_s']:.1f} s "
        f"simulated in {meta['wall_s']:.1f} s ({meta['realtime_factor']:.2f}x real time)",
        f"{'cycle':>6}{'|e_n| cm':>10}{'f_ht N':>9}{'|f_ht-f_hdt|':>14}"
        + "".join(f"{name:>9}" for name in ("K_tt", "K_nn", "D_tt", "D_nn")),
    ]
    for j in range(len(m.normal_error)):
        lines.append(
            f"{j + 1:>6}{m.normal_error[j]:>10.3f}{m.tangential_force[j]:>9.3f}{m.force_error[j]:>14.3f}"
            f"{m.K_tt[j]:>9.2f}{m.K_nn[j]:>9.2f}{m.D_tt[j]:>9.2f}{m.D_nn[j]:>9.2f}"
        )
    lines.append(
        f"safety: controller faults {meta['controller_faults']}, gain limits {meta['gain_limits']}, learner "
        f"faults {meta['learner_faults']} / clips {meta['learner_clips']} / stops {meta['learner_stops']}"
    )
    if meta.get("learner_stop_message"):
        lines.append(meta["learner_stop_message"])
    if meta.get("safety_enabled"):
        limit = meta["force_limit_N"]
        lines.append(f"protective stop (supervisor, hand limit {limit:g} N): {FormatHmanStops(r)}")
    elif "safety_enabled" in meta:
        lines.append("protective stop: supervisor off (safety.enabled: false)")
    return "\n".join(lines)


# -- the fault matrix and the protective stop -------------------------------------------------
def EffortClampEpisodes(r) -> list:
    """(start, end) times (s) of the logged stretches in which the controller asked more
    than the actuators' effort limit (``meta["effort_limit_N"]``) on an axis and the clamp
    acted: this experiment's own reaction to a demand it cannot meet."""
    limit = float(r.meta.get("effort_limit_N", 50.0))
    over = np.any(np.abs(np.asarray(r["u"], float)) > limit, axis=1)
    starts = np.flatnonzero(over & ~np.r_[False, over[:-1]])
    ends = np.flatnonzero(over & ~np.r_[over[1:], False])
    t = np.asarray(r["time"], float)
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends, strict=True)]


def FormatHmanStops(r) -> str:
    """The run's protective stop as text: "none", or its reason and time."""
    reason, t = FirstProtectiveStop(r)
    if reason is None:
        return "none"
    return f"{reason} at {t:.2f} s, the reference brought to rest and held"
