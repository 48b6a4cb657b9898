"""Figures of a sweep's table: each metric against each varied field, and for the knee the
gate study (false reversals of healthy legs, missed impaired ones, per gate setting)."""

from pathlib import Path

import numpy as np
import pandas as pd

#: Columns that are bookkeeping, not metrics.
_NOT_METRICS = {"key", "experiment", "index", "seed", "status", "error", "run_wall_s", "wall_s"}
_NOT_METRICS |= {"results_path"}


def _metric_columns(table, varied):
    ok = table[table.status == "ok"]
    out = []
    for c in table.columns:
        if c in _NOT_METRICS or c in varied or c.startswith("patient."):
            continue
        values = ok[c]
        if not pd.api.types.is_numeric_dtype(values):  # text (object or a pyarrow string)
            continue
        v = values.astype(float).to_numpy()
        if np.isfinite(v).any() and np.nanstd(v) > 0:
            out.append(c)
    return out


def _x_fields(table, varied):
    if varied:
        return list(varied)
    shown = (
        "patient.height",
        "patient.tone_scale",
        "patient.injured_range_fraction",
        "patient.arm_scale",
        "patient.stiffness_x",
        "patient.period",
    )
    return [c for c in shown if c in table.columns]


def WriteSweepFigures(table, varied, out) -> list:
    """One PNG per varied field (without a grid: per patient stature, and the leg's tone
    scale, the foot's injured range fraction, the ets-marse-vdc arm's mass scale or the
    hman-path user's stiffness in x and period): each metric that varies against it, every
    run a dot, the mean per value a line. Returns the paths (the gate study's too, when the
    table has its columns)."""
    import matplotlib.pyplot as plt

    out = Path(out)
    files = []
    ok = table[table.status == "ok"]
    metrics = _metric_columns(table, varied)[:12]
    if len(ok) and metrics:
        for field in _x_fields(table, varied):
            cols = min(4, len(metrics))
            rows = int(np.ceil(len(metrics) / cols))
            fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
            x = ok[field].astype(float).to_numpy()
            for ax, name in zip(axes.flat, metrics, strict=False):
                y = ok[name].astype(float).to_numpy()
                ax.plot(x, y, "o", ms=3, alpha=0.5, color="tab:blue")
                xs = np.unique(x)
                if len(xs) < len(x):
                    means = [np.nanmean(y[x == v]) for v in xs]
                    ax.plot(xs, means, "-", color="tab:red", lw=1.5, label="mean")
                ax.set_xlabel(field)
                ax.set_title(name, fontsize=9)
                ax.grid(alpha=0.3)
            for ax in list(axes.flat)[len(metrics) :]:
                ax.axis("off")
            n_failed = int((table.status != "ok").sum())
            fig.suptitle(
                f"{table.experiment.iloc[0]}: {len(ok)} runs ({n_failed} failed), metrics against {field}"
            )
            fig.tight_layout()
            path = out / f"metrics_vs_{field.replace('.', '_')}.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            files.append(path)
    study = GateStudyTable(table, varied)
    if study is not None:
        files.append(WriteGateStudyFigure(study, varied, out / "gate_study.png"))
    return files


def _has_gate_columns(table):
    return all(c in table.columns for c in ("check_reversals", "reversals", "attempts", "patient.impaired"))


def GateStudyTable(table, varied):
    """Per gate setting (the varied fields): the fraction of healthy runs that reversed
    (``false_rate``: each patient's healthy check through the gate and a healthy patient's
    stage 3), of the impaired patients whose knee met its limit but were never reversed
    (``missed_rate``), with the counts, and the farthest an impaired knee went past its
    limit (``worst_overshoot_deg``: what a late reversal costs). None when the table is not
    the knee's."""
    import pandas as pd

    if not _has_gate_columns(table):
        return None
    ok = table[table.status == "ok"].copy()
    if not len(ok):
        return None
    impaired = ok["patient.impaired"].astype(bool)
    ok["false_reversal"] = (ok.check_reversals > 0) | (~impaired & (ok.reversals > 0))
    ok["engaged"] = impaired & (ok.attempts > 0)
    ok["missed"] = ok.engaged & (ok.reversals == 0)
    keys = list(varied) or [lambda _: 0]
    rows = []
    for setting, group in ok.groupby(keys if varied else np.zeros(len(ok)), sort=True):
        setting = setting if isinstance(setting, tuple) else (setting,)
        engaged = int(group.engaged.sum())
        row = dict(zip(varied, setting, strict=False))
        row.update(
            runs=len(group),
            false_reversals=int(group.false_reversal.sum()),
            false_rate=float(group.false_reversal.mean()),
            impaired_engaged=engaged,
            missed=int(group.missed.sum()),
            missed_rate=float(group.missed.sum() / engaged) if engaged else float("nan"),
            worst_overshoot_deg=(
                float(group[group.engaged].knee_overshoot_deg.max())
                if engaged and "knee_overshoot_deg" in group
                else float("nan")
            ),
            reversed_patients=",".join(str(i) for i in group[group.reversals > 0]["index"]),
        )
        rows.append(row)
    return pd.DataFrame(rows)


def WriteGateStudyFigure(study, varied, path) -> Path:
    """False-reversal and missed rates and the worst overshoot of an impaired knee past its
    limit against the first varied field (a log axis when it spans more than a decade), a
    line per value of the second."""
    import matplotlib.pyplot as plt
    from matplotlib import ticker

    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
    x_name = varied[0] if varied else None
    groups = study.groupby(varied[1]) if len(varied) > 1 else [(None, study)]
    for value, group in groups:
        x = group[x_name].to_numpy(float) if x_name else np.zeros(len(group))
        label = f"{varied[1]} = {value:g}" if value is not None else "all runs"
        axes[0].plot(x, 100 * group.false_rate, "o-", label=label)
        axes[1].plot(x, 100 * group.missed_rate, "s-", label=label)
        axes[2].plot(x, group.worst_overshoot_deg, "^-", label=label)
    axes[0].set_title("false reversals of healthy legs (%)")
    axes[1].set_title("impaired knees never reversed (%)")
    axes[2].set_title("worst impaired knee past its limit (deg)")
    values = study[x_name].to_numpy(float) if x_name else np.zeros(1)
    for k, ax in enumerate(axes):
        ax.set_xlabel(x_name or "setting")
        if k < 2:
            ax.set_ylim(-5, 105)
        if values.min() > 0 and values.max() > 10 * values.min():
            ax.set_xscale("log")
            ax.set_xticks(np.unique(values))
            ax.xaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
            ax.xaxis.set_minor_formatter(ticker.NullFormatter())
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    n = int(study.runs.iloc[0]) if len(study) else 0
    fig.suptitle(f"gate study: {n} patients per setting")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def GateStudySummary(table, varied) -> list:
    """Lines of the gate study for the sweep's summary (none for other experiments)."""
    study = GateStudyTable(table, varied)
    if study is None:
        return []
    lines = ["  gate study (false: healthy runs that reversed; missed: impaired knees never reversed):"]
    for _, row in study.iterrows():
        setting = ", ".join(f"{f} = {row[f]:g}" for f in varied) or "all runs"
        lines.append(
            f"    {setting}: false {row.false_reversals}/{row.runs}, missed {row.missed}/"
            f"{row.impaired_engaged}, worst overshoot {row.worst_overshoot_deg:.2f} deg; "
            f"reversed patients [{row.reversed_patients}]"
        )
    return lines
