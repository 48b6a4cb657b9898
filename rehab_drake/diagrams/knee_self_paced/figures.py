"""Figures of paper 000 (self-paced passive rehabilitation), drawn from a run's signals.

Figs. 6-8 are shared by both self-paced runs (the knee experiment and the synthetic limb);
Fig. 5 is the knee's platform tracking. ``PlotFig<N><What>`` draws a figure and returns
it (for a notebook, or a test), ``SaveFigure`` writes one, ``Write<Experiment>Figures``
writes an experiment's set and returns the paths. The module sets no matplotlib backend: a
script chooses one (``MPLBACKEND=Agg`` headless; the command line does).
"""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from rehab_drake.systems import (
    CanonicalSystem,
)

BAND = "#8fd19e"
ELLIPSE = "#c0392b"
FORWARD, BACKWARD = "#e8f1fb", "#fde8e8"


def SaveFigure(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _shade_directions(ax, t, nu, letters: bool = False):
    """Shades forward (nu >= 0) and backward (nu < 0) stretches, black lines at each change;
    with ``letters``, F and B over the stretches as in the paper's Fig. 8."""
    t = np.asarray(t)
    back = np.asarray(nu) < 0
    edges = np.flatnonzero(np.diff(back.astype(int))) + 1
    bounds = np.r_[0, edges, len(t) - 1]
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        ax.axvspan(t[a], t[b], color=BACKWARD if back[a] else FORWARD, lw=0, zorder=0)
        if letters and t[b] - t[a] > 0.02 * (t[-1] - t[0]):
            ax.text(
                0.5 * (t[a] + t[b]),
                0.97,
                "B" if back[a] else "F",
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="top",
                fontsize=9,
                fontweight="bold",
                color="#b03a2e" if back[a] else "#2e5f8a",
            )
    for e in edges:
        ax.axvline(t[e], color="k", lw=0.8, zorder=1)


def _direction_legend_handles():
    """Legend entries for the shading of _shade_directions (one per meaning)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    return [
        Patch(color=FORWARD, label=r"forward, F ($\nu \geq 0$)"),
        Patch(color=BACKWARD, label=r"backward, B ($\nu < 0$)"),
        Line2D([], [], color="k", lw=0.8, label="change of direction"),
    ]


def _legend(ax, extra=()):
    """A legend of ``ax``'s labelled artists followed by ``extra`` handles, to the right of
    the panel (so it never covers the data or the F/B letters)."""
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=list(handles) + list(extra), fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def _plot_tracking_error(ax, t, pose_ref, pose_meas):
    """Tracking error of X_m and Z_m in mm; returns the RMS and max of each."""
    err = 1e3 * (np.asarray(pose_meas)[:, :2] - np.asarray(pose_ref)[:, :2])
    stats = []
    for i, name in enumerate(("X", "Z")):
        rms, peak = float(np.sqrt(np.mean(err[:, i] ** 2))), float(np.abs(err[:, i]).max())
        ax.plot(t, err[:, i], f"C{i}", lw=0.9, label=f"${name}_m$ (RMS {rms:.2f} mm, max {peak:.2f} mm)")
        stats.append((rms, peak))
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_ylabel("error (mm)")
    return stats


def PlotFig6Demonstrations(demo_time, demo_phase, demo_force, gmr, z_lim, alpha_x=2.0, tau=None):
    """Fig. 6: a) the force demonstrations over time with the GMR mean, the z_lim sigma band
    and the Gaussians as ellipses (mapped from phase to time with the canonical system's
    alpha_x and tau, default the demonstration's length); b) the phase over time."""
    demo_time, demo_phase = np.asarray(demo_time), np.asarray(demo_phase)
    tau = demo_time[-1] if tau is None else tau
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, height_ratios=[2.2, 1])
    mu, sigma = gmr.predict(demo_phase)
    ax.fill_between(
        demo_time,
        mu - z_lim * sigma,
        mu + z_lim * sigma,
        color=BAND,
        alpha=0.45,
        label=rf"$\mu_F \pm z_{{lim}}\sigma_F$ ($z_{{lim}}$ = {z_lim:g})",
    )
    for i, f in enumerate(np.atleast_2d(demo_force)):
        ax.plot(
            demo_time, f, lw=0.6, alpha=0.55, color=f"C{i % 10}", label="demonstrations" if i == 0 else None
        )
    ax.plot(demo_time, mu, "k", lw=1.6, label=r"GMR mean $\mu_F$")
    gm = gmr.mixture
    angles = np.linspace(0, 2 * np.pi, 80)
    for m, c in zip(gm.means_, gm.covariances_, strict=True):
        vals, vecs = np.linalg.eigh(c)
        pts = m + (vecs @ (np.sqrt(vals)[:, None] * np.vstack([np.cos(angles), np.sin(angles)]))).T
        pts = pts[pts[:, 0] > 0]
        xy = np.column_stack([CanonicalSystem.Nominal(alpha_x).time_at(pts[:, 0], tau), pts[:, 1]])
        ax.add_patch(Polygon(xy, closed=True, fill=False, ec=ELLIPSE, lw=2.0, zorder=5))
        ax.plot(*xy.mean(axis=0), "+", color=ELLIPSE, ms=8, mew=2, zorder=5)
    ax.plot([], [], color=ELLIPSE, lw=2, label="Gaussians (1 sigma, phase mapped to time)")
    ax.set_ylabel("F (N)")
    ax.set_title("a) Force demonstrations (stage 1) and GMR (stage 2)")
    ax.legend(loc="upper left", fontsize=8)
    bx.plot(demo_time, demo_phase, "k")
    bx.set_ylabel("phase x")
    bx.set_xlabel("t (s)")
    bx.set_title("b) Phase")
    fig.tight_layout()
    return fig


def PlotFig5Tracking(time, pose_ref, pose_meas):
    """Fig. 5: a) X_m and b) Z_m, reference and measured, in one demonstration; c) their
    tracking error in mm (measured - reference), which the position plots cannot show."""
    t = np.asarray(time)
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, height_ratios=[1, 1, 0.8])
    for ax, i, name in zip(axes[:2], (0, 1), ("X", "Z"), strict=True):
        ax.plot(t, pose_ref[:, i], "k--", lw=1.4, label="reference")
        ax.plot(t, pose_meas[:, i], "C0", lw=1.0, label="measured")
        ax.set_ylabel(f"${name}_m$ (m)")
        ax.set_title(f"{'ab'[i]}) ${name}_m$")
        ax.legend(loc="best", fontsize=8)
    _plot_tracking_error(axes[2], t, pose_ref, pose_meas)
    axes[2].set_title("c) Tracking error, measured - reference")
    axes[2].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    return fig


def PlotFig7Force(time, force, mu, sigma, z, z_lim, phase, nu, one_sided=False):
    """Fig. 7: a) the stage-3 force F against the GMR mean mu_F and its band mu_F +-
    z_lim sigma_F, b) the z-score with both thresholds +-z_lim, c) the phase; the forward
    (F) and backward (B) stretches shaded, explained in a legend. mu_F is drawn over F.
    Under the one-sided rule the gate acts only above +z_lim; -z_lim is drawn dotted."""
    t = np.asarray(time)
    fig, (ax, bx, cx) = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    for a in (ax, bx, cx):
        _shade_directions(a, t, nu, letters=a is ax)
    valid = np.asarray(sigma) > 0
    lo = np.where(valid, mu - z_lim * sigma, np.nan)
    hi = np.where(valid, mu + z_lim * sigma, np.nan)
    ax.fill_between(t, lo, hi, color=BAND, alpha=0.5, zorder=2, label=r"$\mu_F \pm z_{lim}\sigma_F$")
    ax.plot(t, force, "C0", lw=1.0, zorder=3, label="F (impaired limb)")
    ax.plot(t, np.where(valid, mu, np.nan), "k", lw=1.3, zorder=4, label=r"$\mu_F$ (GMR mean)")
    ax.set_ylabel("F (N)")
    ax.set_title("a) Representative force and the GMR band")
    _legend(ax, _direction_legend_handles())
    bx.plot(t, z, "C3", lw=1.0, zorder=3, label=r"$z_F$")
    bx.axhline(z_lim, color="k", ls="--", lw=1, zorder=2, label=rf"$+z_{{lim}}$ = {z_lim:g}")
    bx.axhline(
        -z_lim,
        color="k",
        ls=":" if one_sided else "--",
        lw=1,
        zorder=2,
        label=r"$-z_{lim}$" + (" (one-sided rule: not acted on)" if one_sided else ""),
    )
    bx.set_ylabel(r"$z_F$")
    bx.set_title(f"b) z-score (peak {np.max(z):.1f})")
    _legend(bx)
    cx.plot(t, phase, "k")
    cx.set_ylabel("phase x")
    cx.set_xlabel("t (s)")
    cx.set_title("c) Phase (falls forward, rises backward)")
    fig.tight_layout()
    return fig


def PlotFig8Motion(time, nu, pose_ref=None, pose_meas=None):
    """Fig. 8: a) X_m and b) Z_m, reference and measured, with the forward (F) and
    backward (B) stretches and black lines at each change; c) their tracking error in mm;
    d) the relative velocity nu. Without poses, only the relative velocity."""
    t = np.asarray(time)
    rows = 1 if pose_ref is None else 4
    heights = [1] if rows == 1 else [1, 1, 0.8, 0.8]
    fig, axes = plt.subplots(
        rows, 1, figsize=(11, 2.3 * rows + 0.8), sharex=True, squeeze=False, height_ratios=heights
    )
    axes = axes[:, 0]
    for a in axes:
        _shade_directions(a, t, nu, letters=a is axes[0])
    if pose_ref is not None:
        for ax, i, name in zip(axes[:2], (0, 1), ("X", "Z"), strict=True):
            ax.plot(t, pose_ref[:, i], "k--", lw=1.3, label="reference")
            ax.plot(t, pose_meas[:, i], "C0", lw=1.0, label="measured")
            ax.set_ylabel(f"${name}_m$ (m)")
            ax.set_title(f"{'ab'[i]}) ${name}_m$")
        _legend(axes[0], _direction_legend_handles())
        _legend(axes[1])
        _plot_tracking_error(axes[2], t, pose_ref, pose_meas)
        axes[2].set_title("c) Tracking error, measured - reference")
        _legend(axes[2])
    ax = axes[-1]
    ax.plot(t, nu, "C2", label=r"$\nu$")
    ax.set_ylim(-1.1, 1.1)
    ax.set_ylabel(r"$\nu$")
    ax.set_xlabel("t (s)")
    ax.set_title(("d) " if rows == 4 else "") + r"Relative velocity $\nu$")
    _legend(ax, _direction_legend_handles() if rows == 1 else ())
    fig.tight_layout()
    return fig


def WriteSelfPacedFigures(
    r, gmr, out, z_lim, one_sided=False, alpha_x=2.0, tau=None, pose_ref=None, pose=None
) -> list:
    """Figs. 6-8 of a self-paced run under ``out``: fig6_demonstrations.png (from
    ``r.demo_time``, ``r.demo_phase``, ``r.demo_force``), fig7_stage3_force.png and
    fig8_stage3_motion.png (from ``r.time``, ``force``, ``mu``, ``sigma``, ``z``, ``phase``,
    ``nu``; with ``pose_ref``/``pose``, X_m and Z_m too)."""
    out = Path(out)
    phase = np.asarray(r.demo_phase)
    return [
        SaveFigure(
            PlotFig6Demonstrations(
                r.demo_time,
                phase[0] if phase.ndim == 2 else phase,
                r.demo_force,
                gmr,
                z_lim,
                alpha_x=alpha_x,
                tau=tau,
            ),
            out / "fig6_demonstrations.png",
        ),
        SaveFigure(
            PlotFig7Force(r.time, r.force, r.mu, r.sigma, r.z, z_lim, r.phase, r.nu, one_sided=one_sided),
            out / "fig7_stage3_force.png",
        ),
        SaveFigure(
            PlotFig8Motion(r.time, r.nu, pose_ref=pose_ref, pose_meas=pose), out / "fig8_stage3_motion.png"
        ),
    ]


def WriteKneeSelfPacedFigures(r, metrics, out) -> list:
    """Figs. 5-8 of paper 000 drawn from the run ``r`` (stage 2's GMR from its ``gmr_*``), as
    PNG files under ``out`` (the experiment's ``write_figures``; ``metrics`` are not needed)."""
    from rehab_drake.diagrams.knee_self_paced.run import KneeGmr

    out = Path(out)
    gmr = KneeGmr(r)
    n_t = r.demo_pose.shape[1]
    fig5 = SaveFigure(
        PlotFig5Tracking(r.demo_time, r.path_pose[:n_t], r.demo_pose[0]), out / "fig5_tracking.png"
    )
    return [fig5] + WriteSelfPacedFigures(
        r,
        gmr,
        out,
        r.meta["z_lim"],
        one_sided=bool(r.meta["one_sided"]),
        alpha_x=float(r.meta["alpha_x"]),
        tau=float(r.meta["tau"]),
        pose_ref=r.pose_ref,
        pose=r.pose,
    )
