"""The ankle ILC run's figures (paper 001, Figs. 8-10, 11 and 14-15) as PNG files."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.ankle_ilc.metrics import DOF, UNITS, AnkleIlcMetrics, RepetitionRows
from rehab_drake.diagrams.ankle_ilc.scenario import AnkleIlcScenario

_LABEL = {
    "z": "heave z (m)",
    "beta": "pitch beta, inversion (rad)",
    "gamma": "roll gamma, dorsiflexion (rad)",
}


def AdaptationFigure(r: Results, scenario: AnkleIlcScenario, path) -> Path:
    """Figs. 8-10: per active degree of freedom, the learned offset, the force and the
    commanded trajectory over the phase, one line per repetition; the phase over time."""
    dofs = [k for k in range(3) if scenario.amplitude[k] != 0.0] or [0]
    rows = RepetitionRows(r)
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(rows)))
    fig = plt.figure(figsize=(13, 3.0 * len(dofs) + 2.6))
    grid = fig.add_gridspec(len(dofs) + 1, 3)
    for i, d in enumerate(dofs):
        axes = [fig.add_subplot(grid[i, j]) for j in range(3)]
        for n, (k, c) in enumerate(zip(rows, colors, strict=True)):
            label = f"repetition {n + 1}" if n in (0, len(rows) - 1) or len(rows) <= 4 else None
            x = r["phase"][k, 0]
            axes[0].plot(x, r["offset"][k, d], color=c, label=label)
            axes[1].plot(x, r["force"][k, d], color=c, label=label)
            axes[2].plot(x, r["q_c"][k, d], color=c, label=label)
        k0 = rows[0]
        axes[2].plot(r["phase"][k0, 0], r["q_dmp"][k0, d], "r--", label="q_DMP (reference)")
        th = scenario.ilc.threshold[d]
        axes[1].axhline(th, color="k", ls=":", label=f"threshold {th:g} {UNITS[d]}")
        axes[1].axhline(-th, color="k", ls=":")
        axes[0].set_ylabel(f"offset phi, {_LABEL[DOF[d]]}")
        axes[1].set_ylabel(f"force F_{DOF[d]} on the foot ({UNITS[d]})")
        axes[2].set_ylabel(f"command q_c, {_LABEL[DOF[d]]}")
        for ax in axes:
            ax.set_xlim(1.0, np.exp(-scenario.dmp.alpha_x))
            ax.set_xlabel("phase chi (runs from 1 down)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[len(dofs), :])
    for n, (k, c) in enumerate(zip(rows, colors, strict=True)):
        t = r["time"][k] - r["time"][k[0]]
        ax.plot(
            t, r["phase"][k, 0], color=c, label=f"repetition {n + 1}" if n in (0, len(rows) - 1) else None
        )
    ax.set_xlabel("time from the repetition's start (s)")
    ax.set_ylabel("phase chi")
    ax.set_title("phase per repetition: the phase stops while the force passes the threshold (eq. 15)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(
        f"Paper 001, ILC offset memory on the 3-PRS with the foot: {len(rows)} repetitions, "
        "desired force zero"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def EmergencyStopFigure(r: Results, scenario: AnkleIlcScenario, path) -> Path:
    """Figs. 14-15: heave and dorsiflexion over time with the button's presses shaded: the
    exercise's command, the pose commanded through the soft stop and the platform's pose."""
    fig, axes = plt.subplots(3, 1, figsize=(12, 8), sharex=True)
    t = r["time"]
    for ax, d in zip(axes[:2], (0, 2), strict=True):
        ax.plot(t, r["q_c"][:, d], "r--", lw=1, label="exercise command q_c (ILC)")
        ax.plot(t, r["pose"][:, d], "b", lw=1.2, label="platform (measured)")
        ax.set_ylabel(_LABEL[DOF[d]])
    axes[2].plot(t, 1e3 * r["joint_command"][:, 2], "g", label="q8 command through the soft stop (mm)")
    axes[2].plot(t, r["nu"][:, 0] * 10, "k:", label="exercise relative velocity nu x 10")
    axes[2].set_ylabel("q8 (mm)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        for k, press in enumerate(scenario.button_presses):
            ax.axvspan(
                press.start, press.end, color="orange", alpha=0.25, label="button pressed" if k == 0 else None
            )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(
        "Paper 001, Figs. 14-15: soft emergency stop to rest (heave 0.3 m, roll = pitch = 0) and back"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def TrackingFigure(r: Results, m: AnkleIlcMetrics, path) -> Path:
    """Fig. 11 and Table 2: the joints against their command and the error."""
    t = r["time"]
    fig, axes = plt.subplots(2, 1, figsize=(12, 6), sharex=True)
    for j, name in enumerate(("q1", "q6", "q8")):
        axes[0].plot(t, 1e3 * r["joint_command"][:, j], "--", lw=1, label=f"{name} command")
        axes[0].plot(t, 1e3 * r["joints"][:, j], lw=1, label=f"{name} measured")
        axes[1].plot(
            t,
            1e6 * (r["joint_command"][:, j] - r["joints"][:, j]),
            lw=1,
            label=f"{name}: RMSE {1e3 * m.tracking.rmse[j]:.3f} mm (paper: 3.4-4.1 mm simulated)",
        )
    axes[0].set_ylabel("joint (mm from home)")
    axes[1].set_ylabel("command - measured (um)")
    axes[1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=3)
    fig.suptitle("Paper 001, Fig. 11 and Table 2: joint tracking at 100 Hz with the foot")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def WriteAnkleIlcFigures(r: Results, m: AnkleIlcMetrics, out) -> list:
    """Writes the run's figures under ``out`` (the experiment's ``write_figures``; the
    scenario is the metrics'); returns their paths."""
    scenario = m.scenario
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [AdaptationFigure(r, scenario, out / "ankle_ilc_adaptation.png")]
    files.append(TrackingFigure(r, m, out / "ankle_ilc_tracking.png"))
    if scenario.button_presses:
        files.append(EmergencyStopFigure(r, scenario, out / "ankle_ilc_estop.png"))
    return files
