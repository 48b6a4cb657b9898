"""What the H-MAN path run measured, per cycle (paper 003, Figs. 6-9)."""

import dataclasses as dc

import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.hman_path.scenario import HmanPathScenario


@dc.dataclass
class HmanPathMetrics:
    """Per cycle j of the robot's circle (arrays of length ``cycles``): ``normal_error`` the
    mean |e_n| (cm; e_n the contouring error against eq. 25's circle), ``tangential_force``
    the mean human force along the tangent f_ht (N, physical sign), ``force_error`` its mean
    |f_ht - f_hdt| (N), ``K_tt``, ``K_nn``, ``D_tt``, ``D_nn`` the adapted gains at the
    cycle's end (N/m, N s/m), ``max_force`` the largest |u| commanded (N, before the 50 N
    clamp); ``desired_force`` f_hdt."""

    normal_error: np.ndarray
    tangential_force: np.ndarray
    force_error: np.ndarray
    K_tt: np.ndarray
    K_nn: np.ndarray
    D_tt: np.ndarray
    D_nn: np.ndarray
    max_force: np.ndarray
    desired_force: float


def CycleRows(r: Results) -> list:
    """The logged samples of each cycle."""
    return [np.flatnonzero(r["cycle"] == j) for j in range(int(r["cycle"].max()) + 1)]


def MeasureHmanPath(r: Results, scenario: HmanPathScenario) -> HmanPathMetrics:
    rows = CycleRows(r)
    f_ht, K, D = r["f_ht"], r["K"], r["D"]
    last = [k[-1] for k in rows]
    return HmanPathMetrics(
        normal_error=np.array([100 * np.abs(r["contouring_error"][k, 0]).mean() for k in rows]),
        tangential_force=np.array([f_ht[k].mean() for k in rows]),
        force_error=np.array([np.abs(f_ht[k] - scenario.desired_force).mean() for k in rows]),
        K_tt=K[last, 0],
        K_nn=K[last, 3],
        D_tt=D[last, 0],
        D_nn=D[last, 3],
        max_force=np.array([np.abs(r["u"][k]).max() for k in rows]),
        desired_force=float(scenario.desired_force),
    )


def FormatHmanPathSummary(r: Results, m: HmanPathMetrics, files=()) -> str:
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
    lines += [f"wrote {f}" for f in files]
    return "\n".join(lines)
