"""The figure of paper 000's gate on the 3-PRS: the healthy band and the injured run."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from rehab_drake.common.results import Results


def WriteAnkleSelfPacedFigures(r: Results, metrics, out) -> list:
    """The experiment's ``write_figures``: ``ankle_self_paced.png`` under ``out``
    (``WriteAnkleSelfPacedFigure``, stage 2's GMR from the run's ``gmr_*``)."""
    from rehab_drake.diagrams.ankle_self_paced.run import AnkleGmr

    return [WriteAnkleSelfPacedFigure(r, AnkleGmr(r), Path(out) / "ankle_self_paced.png")]


def WriteAnkleSelfPacedFigure(r: Results, gmr, path) -> Path:
    """Top: the dorsiflexion moment over the phase, the healthy demonstrations, the GMR's
    mean +- z_lim sigma band and the injured run; bottom: the injured run's phase and nu."""
    fig, axes = plt.subplots(2, 1, figsize=(11, 7))
    ax = axes[0]
    for k, (x, f) in enumerate(zip(r["demo_phase"], r["demo_force"], strict=True)):
        ax.plot(x, f, color="0.6", lw=0.8, label="healthy demonstrations" if k == 0 else None)
    x = np.linspace(r["demo_phase"].min(), 1.0, 300)
    mu, sd = gmr.predict(x)
    ax.fill_between(x, mu - 5 * sd, mu + 5 * sd, color="tab:green", alpha=0.2, label="GMR mean +- 5 sigma")
    ax.plot(x, mu, "g", label="GMR mean")
    ax.plot(r["phase"], r["force"], "r", lw=1, label="injured foot, gate on")
    ax.set_xlabel("phase x")
    ax.set_ylabel("dorsiflexion moment on the foot (N m)")
    ax.invert_xaxis()
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[1]
    ax.plot(r["time"], r["phase"], label="phase x")
    ax.plot(r["time"], r["nu"], label="relative velocity nu (eq. 21)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(
        "Paper 000's self-paced gate on paper 001's 3-PRS: the injured ankle turns the exercise back"
    )
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)
