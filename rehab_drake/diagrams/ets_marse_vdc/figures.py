"""Paper 002's figures (PNG) from the runs of ``RunEtsMarseVdc``, in the paper's style:
desired trajectory dotted, actual solid, in frame 0 (cm); forces and torques against time.

- ``fig10_passive_square.png``: the square, desired vs actual (3-D), and the error.
- ``fig11_high_help.png``, ``fig12_low_help.png``: the square deflected by the band.
- ``fig13_band_forces.png``: the sensed force and torque, high vs low help.
- ``fig14_wall_mode1.png`` / ``fig15_wall_mode2.png``: the handle's path and the wall (top
  view), the y force and the y position against time (mode 2 with its phases shaded).
- ``comparison_rms.png``: RMS error per subject (arm-mass scale) and controller.

A protective stop of the supervisor shows as a red dashed line in the plots against time.
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from rehab_drake.systems import (
    PHASE_RETURNING,
    PHASE_STOPPED,
    PHASE_WAITING,
)

_COLORS = {"vdc": "tab:blue", "pid": "tab:orange", "computed_torque": "tab:green"}
_LABELS = {"vdc": "VDC", "pid": "PID", "computed_torque": "computed torque"}


def _mark_stop(ax, r):
    """A red dashed line at the supervisor's protective stop, if the run had one."""
    from rehab_drake.diagrams.faults import FirstProtectiveStop

    reason, when = FirstProtectiveStop(r, event_time=True)
    if reason is not None:
        ax.axvline(when, color="r", ls="--", lw=1.2, label=f"protective stop: {reason}")


def _square_figure(r, title, path, start):
    """The square from point A on (``start`` s; the approach from the rest posture left out
    of the 3-D view, as the paper's figures start at A) and the error over the whole run."""
    fig = plt.figure(figsize=(11, 4.8))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    keep = r["time"] >= start - 1e-9
    pd, p = 100 * r["p_plan"][keep], 100 * r["p"][keep]
    ax.plot(pd[:, 0], pd[:, 1], pd[:, 2], "k:", lw=2, label="desired")
    ax.plot(p[:, 0], p[:, 1], p[:, 2], "b-", lw=1.2, label="actual")
    ax.set_xlabel("X (cm)")
    ax.set_ylabel("Y (cm)")
    ax.set_zlabel("Z (cm)")
    ax.invert_zaxis()  # frame 0's z points down
    ax.legend(loc="upper left")
    ax.set_title(title)
    ax2 = fig.add_subplot(1, 2, 2)
    e = 1000 * np.linalg.norm(r["p"] - r["p_plan"], axis=1)
    for k, name in enumerate("XYZ"):
        ax2.plot(r["time"], 1000 * (r["p"][:, k] - r["p_plan"][:, k]), lw=1, label=f"{name} actual - desired")
    ax2.plot(r["time"], e, "k-", lw=1.5, label="|error|")
    _mark_stop(ax2, r)
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("Cartesian error (mm)")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _band_forces(runs, path):
    fig, axes = plt.subplots(2, 3, figsize=(12, 5.5), sharex=True)
    for help, style in (("high", "b-"), ("low", "r--")):
        r = runs.get(help)
        if r is None:
            continue
        for k, name in enumerate("XYZ"):
            axes[0, k].plot(r["time"], r["wrench"][:, 3 + k], style, lw=1.2, label=f"{help} help")
            axes[1, k].plot(r["time"], r["wrench"][:, k], style, lw=1.2, label=f"{help} help")
            axes[0, k].set_title(f"force {name} (N)")
            axes[1, k].set_title(f"torque {name} (N m)")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend()
    fig.suptitle("Fig. 13: the band's force and torque at the grip centre (frame 0), high vs low help")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _wall_figure(r, scenario, metrics, path):
    w = scenario.walls
    fig = plt.figure(figsize=(11, 7))
    top = fig.add_subplot(2, 1, 1)
    p = 100 * r["p"]
    top.plot(
        100 * np.array([w.line_start[0], w.line_end[0]]),
        100 * np.array([w.line_start[1], w.line_end[1]]),
        "k:",
        lw=2,
        label="line to track",
    )
    y_wall = 100 * w.wall.point[1]
    top.axhline(y_wall, color="r", lw=3, alpha=0.6, label="virtual wall")
    top.plot(p[:, 0], p[:, 1], "b-", lw=1.2, label="handle")
    top.set_xlabel("X (cm)")
    top.set_ylabel("Y (cm, + the user's right)")
    top.set_title(
        f"Fig. {14 if w.mode == 1 else 15}: active mode (eq. 27), wall mode {w.mode} "
        f"(largest penetration {1000 * metrics.values['max_penetration']:.1f} mm)"
    )
    top.legend(fontsize=8, loc="lower right")
    top.grid(True, alpha=0.3)
    bottom = fig.add_subplot(2, 1, 2)
    t = r["time"]
    bottom.plot(t, r["wrench"][:, 4], "g-", lw=1.2, label="sensed force Y (N, frame 0)")
    bottom.set_ylabel("force Y (N)")
    bottom.set_xlabel("time (s)")
    right = bottom.twinx()
    right.plot(t, r["p"][:, 1], "b-", lw=1.2, label="handle Y (m)")
    right.axhline(w.wall.point[1], color="r", lw=2, alpha=0.6)
    right.set_ylabel("Y (m)")
    shades = {
        PHASE_STOPPED: ("0.85", "stopped"),
        PHASE_RETURNING: ("tab:orange", "return"),
        PHASE_WAITING: ("tab:cyan", "wait"),
    }
    for phase, (color, label) in shades.items():
        on = r["phase"] == phase
        if on.any() and (w.mode == 2 or phase == PHASE_STOPPED):
            bottom.fill_between(
                t, 0, 1, where=on, color=color, alpha=0.3, transform=bottom.get_xaxis_transform(), label=label
            )
    _mark_stop(bottom, r)
    lines = bottom.get_legend_handles_labels()
    more = right.get_legend_handles_labels()
    bottom.legend(lines[0] + more[0], lines[1] + more[1], fontsize=8, loc="upper right")
    bottom.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _comparison(metrics, scenario, path):
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    for kind in scenario.comparison.controllers:
        rows = sorted((row for row in metrics.table if row[2] == kind), key=lambda row: row[1])
        scale = [row[1] for row in rows]
        rms = [1000 * row[3] for row in rows]
        ax.plot(scale, rms, "o-", color=_COLORS[kind], label=_LABELS[kind])
    ax.set_xlabel("subject's arm mass / nominal")
    ax.set_ylabel("RMS Cartesian error (mm)")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    ax.set_title("square of Table 2, per subject")
    kinds = list(scenario.comparison.controllers)
    std = [1000 * metrics.values[f"{k}_std"] for k in kinds]
    ax2.bar([_LABELS[k] for k in kinds], std, color=[_COLORS[k] for k in kinds])
    ax2.set_yscale("log")
    ax2.set_ylabel("spread of RMS error over subjects, std (mm)")
    for i, s in enumerate(std):
        ax2.text(i, s, f"{s:.3g}", ha="center", va="bottom")
    ax2.set_title("spread (section 1: PID > 3x VDC, computed torque > 10x)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def WriteEtsMarseVdcFigures(results, metrics, out) -> list:
    """Writes the experiment's figures under ``out`` (the experiment's ``write_figures``; the
    runs and the scenario are the metrics'); returns their paths."""
    runs, scenario = metrics.runs, metrics.scenario
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    at_a = scenario.square.hold_time + scenario.square.approach_time  # the handle reaches A
    if scenario.experiment == "passive":
        v = metrics.values
        rms, peak = 1000 * v["rms_error"], 1000 * v["max_error"]
        title = f"Fig. 10: passive square (RMS {rms:.2f} mm, max {peak:.2f} mm)"
        return [_square_figure(runs["run"], title, out / "fig10_passive_square.png", at_a)]
    if scenario.experiment == "band":
        files = []
        for help, fig in (("high", 11), ("low", 12)):
            if help in runs:
                rms = 1000 * metrics.values[f"{help}_deflection_rms"]
                title = f"Fig. {fig}: {help} help, band (deflection RMS {rms:.1f} mm)"
                files.append(_square_figure(runs[help], title, out / f"fig{fig}_{help}_help.png", at_a))
        files.append(_band_forces(runs, out / "fig13_band_forces.png"))
        return files
    if scenario.experiment == "walls":
        mode = scenario.walls.mode
        name = "fig14_wall_mode1.png" if mode == 1 else "fig15_wall_mode2.png"
        return [_wall_figure(runs["run"], scenario, metrics, out / name)]
    return [_comparison(metrics, scenario, out / "comparison_rms.png")]
