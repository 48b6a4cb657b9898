"""The H-MAN path figures as PNG files: a run (paper 003, Figs. 6-9), its learning's
convergence (appendix, eqs. 31-34), and the multiple-trial study (Figs. 10-13)."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.hman_path.metrics import CycleRows, HmanPathMetrics
from rehab_drake.diagrams.hman_path.scenario import MODES, HmanPathScenario
from rehab_drake.diagrams.hman_path.trials import TRIAL_METRICS, HmanTrialStudy
from rehab_drake.systems import (
    PAPER_003_DESIRED_FORCES,
)


def WriteHmanPathFigures(r: Results, m: HmanPathMetrics, out) -> list:
    """Two PNGs. ``hman_path_<mode>_<controller>.png``, in the style of Figs. 6-8: (a) the
    handle's trajectory per cycle, (b) the normal error, (c) the tangential velocity, (d)
    the tangential force over the cycle's time, coloured from blue (cycle 1) to red (last);
    (e, f) the normal and tangential stiffness over time; (g, h) the cycle means.
    ``hman_path_<mode>_<controller>_learning.png``: the learning's convergence
    (``WriteLearningFigure``). The scenario is the metrics'."""
    scenario = m.scenario
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = CycleRows(r)
    colors = plt.cm.jet(np.linspace(0.0, 1.0, len(rows)))
    t, T = r["time"], scenario.period
    R = r["rotation"]
    v_t = R[:, 0] * r["Xdot"][:, 0] + R[:, 1] * r["Xdot"][:, 1]
    fig, ax = plt.subplots(2, 4, figsize=(18, 8), layout="constrained")
    ax = ax.ravel()
    for j, (k, c) in enumerate(zip(rows, colors, strict=True)):
        tc = t[k] - j * T
        ax[0].plot(100 * r["X"][k, 0], 100 * r["X"][k, 1], color=c, lw=0.8)
        ax[1].plot(tc, 100 * r["contouring_error"][k, 0], color=c, lw=0.8)
        ax[2].plot(tc, v_t[k], color=c, lw=0.8)
        ax[3].plot(tc, r["f_ht"][k], color=c, lw=0.8)
    ax[0].plot(100 * r["X_od"][:, 0], 100 * r["X_od"][:, 1], "k--", lw=0.8, label="eq. 25")
    ax[0].set(xlabel="x (cm)", ylabel="y (cm)", title="(a) trajectory", aspect="equal")
    ax[0].legend(loc="upper right")
    ax[1].set(xlabel="time in cycle (s)", ylabel="e_n (cm)", title="(b) normal error")
    ax[2].set(xlabel="time in cycle (s)", ylabel="v_t (m/s)", title="(c) tangential velocity")
    ax[3].axhline(scenario.desired_force, color="k", ls=":", label=f"f_hdt = {scenario.desired_force:g} N")
    ax[3].set(xlabel="time in cycle (s)", ylabel="f_ht (N)", title="(d) tangential force")
    ax[3].legend(loc="upper right")
    ax[4].plot(t, r["K"][:, 3], label="K_nn")
    ax[4].plot(t, r["D"][:, 3], label="D_nn")
    ax[4].set(xlabel="t (s)", ylabel="N/m, N s/m", title="(e) normal stiffness, damping")
    ax[5].plot(t, r["K"][:, 0], label="K_tt")
    ax[5].plot(t, r["D"][:, 0], label="D_tt")
    ax[5].set(xlabel="t (s)", ylabel="N/m, N s/m", title="(f) tangential stiffness, damping")
    for a in ax[4:6]:
        a.legend(loc="upper left")
    n = np.arange(1, len(rows) + 1)
    ax[6].plot(n, m.tangential_force, "o-", label="mean f_ht (N)")
    ax[6].axhline(scenario.desired_force, color="k", ls=":")
    ax[6].set(xlabel="cycle", ylabel="N", title="(g) cycle mean tangential force")
    ax[7].plot(n, m.normal_error, "o-")
    ax[7].set(xlabel="cycle", ylabel="cm", title="(h) cycle mean |e_n|")
    sm = plt.cm.ScalarMappable(cmap="jet", norm=plt.Normalize(1, len(rows)))
    fig.colorbar(sm, ax=ax[:4].tolist(), label="cycle", shrink=0.8)
    fig.suptitle(
        f"paper 003, {scenario.mode} mode, {scenario.controller} impedance "
        f"(f_hdt = {scenario.desired_force:g} N, robot omega = {scenario.robot_omega:.3f} rad/s)"
    )
    path = out / f"hman_path_{scenario.mode}_{scenario.controller}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path, WriteLearningFigure(scenario, m, out)]


def WriteLearningFigure(scenario: HmanPathScenario, m: HmanPathMetrics, out) -> Path:
    """The appendix's argument, measured: per cycle, (a) J_rt of eq. 31 and the RMS
    tangential tracking error e_t; (b) Delta J_rt of eq. 32, measured, against eq. 33's
    exact form -int (1/K_ht - phi/2) Delta f^2 - int e_t Delta f and eq. 34's bound
    -int Delta f^2 / K_ht, on a symmetric log scale."""
    n = np.arange(1, len(m.J_rt) + 1)
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5), layout="constrained")
    ax[0].semilogy(n, m.J_rt, "o-", label="J_rt (N m s), eq. 31")
    ax[0].semilogy(n, m.tangential_error, "s--", label="RMS e_t (cm)")
    ax[0].set(xlabel="cycle", title="(a) the learning's Lyapunov function and the tracking error")
    ax[0].legend()
    ax[1].plot(n, m.delta_J_rt, "o-", label="Delta J_rt measured, eq. 32")
    ax[1].plot(
        n, m.delta_J_rt_expected, "x:", ms=9, label="eq. 33 exact: -int (1/K - phi/2) Df^2 - int e_t Df"
    )
    ax[1].plot(n, m.J_rt_bound, "s--", label="eq. 34 bound: -int Df^2 / K_ht")
    ax[1].axhline(0.0, color="k", lw=0.6)
    values = np.abs(np.concatenate([m.delta_J_rt, m.J_rt_bound]))
    values = values[np.isfinite(values) & (values > 0)]
    ax[1].set_yscale("symlog", linthresh=max(float(values.min()) if values.size else 1e-9, 1e-9))
    ax[1].set(
        xlabel="cycle", ylabel="N m s", title="(b) change per cycle (Df = f_ht - f_hdt, previous cycle)"
    )
    ax[1].legend(fontsize=8)
    fig.suptitle(
        f"paper 003, appendix: the trajectory learning's convergence ({scenario.mode}, {scenario.controller})"
    )
    path = Path(out) / f"hman_path_{scenario.mode}_{scenario.controller}_learning.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def WriteHmanPathTrialFigures(study: HmanTrialStudy, out) -> list:
    """Figs. 10-12 (one PNG per mode, ``hman_path_trials_<mode>.png``): the per-trial
    averages of the normal error, tangential force, stiffness and damping, one bar per
    trial; Fig. 13 (``hman_path_trials_modes.png``): their means and standard deviations per
    mode with the one-way ANOVA's p-value in each title."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(TRIAL_METRICS)
    paths = []
    for number, mode in enumerate(MODES, start=10):
        fig, ax = plt.subplots(2, 3, figsize=(13, 7), layout="constrained")
        for a, name in zip(ax.ravel(), names, strict=True):
            values = study.Values(name, mode)
            a.bar(np.arange(1, len(values) + 1), values, color="tab:blue")
            a.set(xlabel="trial", ylabel=TRIAL_METRICS[name], title=name)
            a.axhline(0.0, color="k", lw=0.6)
            if name == "tangential_force":
                f_d = PAPER_003_DESIRED_FORCES[mode]
                a.axhline(f_d, color="k", ls=":", label=f"f_hdt = {f_d:g} N")
                a.legend(loc="best")
        fig.suptitle(f"paper 003, Fig. {number}: averages of {study.cycles} cycles per trial, {mode} mode")
        paths.append(out / f"hman_path_trials_{mode}.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    fig, ax = plt.subplots(2, 3, figsize=(13, 7), layout="constrained")
    for a, name in zip(ax.ravel(), names, strict=True):
        groups = [study.Values(name, mode) for mode in MODES]
        means = [g.mean() for g in groups]
        sds = [g.std(ddof=1) if len(g) > 1 else 0.0 for g in groups]
        a.bar(MODES, means, yerr=sds, capsize=6, color=["tab:gray", "tab:green", "tab:red"])
        a.axhline(0.0, color="k", lw=0.6)
        p = study.anova[name]["p"]
        a.set(ylabel=TRIAL_METRICS[name], title=f"{name}: ANOVA p = {p:.3g}")
    fig.suptitle(f"paper 003, Fig. 13: mean and SD over {len(groups[0])} trials per mode")
    paths.append(out / "hman_path_trials_modes.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def WriteHmanPathTrialFiles(r: Results, study: HmanTrialStudy, out) -> list:
    """The study's files under ``out``: ``trials.csv`` (one row per run) and Figs. 10-13
    (``WriteHmanPathTrialFigures``)."""
    out = Path(out)
    return [study.WriteCsv(out / "trials.csv")] + WriteHmanPathTrialFigures(study, out)
