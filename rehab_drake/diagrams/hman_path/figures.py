"""The H-MAN path run's figure (paper 003, Figs. 6-9) as a PNG file."""

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.diagrams.hman_path.metrics import CycleRows, HmanPathMetrics
from rehab_drake.diagrams.hman_path.scenario import HmanPathScenario


def WriteHmanPathFigures(r: Results, scenario: HmanPathScenario, m: HmanPathMetrics, out) -> list:
    """One PNG, ``hman_path_<mode>_<controller>.png``, in the style of Figs. 6-8: (a) the
    handle's trajectory per cycle, (b) the normal error, (c) the tangential velocity, (d)
    the tangential force over the cycle's time, coloured from blue (cycle 1) to red (last);
    (e, f) the normal and tangential stiffness over time; (g) the cycle means."""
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
    return [path]
