"""The multiple-trial study of paper 003 (section 4.6, Figs. 10-13): trials of the adaptive
scheme in the three modes with the user varying from trial to trial, per-trial averages,
their means and standard deviations, and a one-way ANOVA across the modes."""

import csv
import dataclasses as dc
import math
import typing
from pathlib import Path

import numpy as np
from scipy import stats

from rehab_drake.common.results import Results
from rehab_drake.diagrams.hman_path.metrics import MeasureHmanPath
from rehab_drake.diagrams.hman_path.run import RunHmanPath
from rehab_drake.diagrams.hman_path.scenario import MODES, HmanPathScenario, HmanTrialsParams, HumanArmParams
from rehab_drake.diagrams.registry import ExperimentMetrics

#: The per-trial averages the study compares (Figs. 10-12 show the first four), with units.
TRIAL_METRICS = {
    "normal_error": "cm",
    "tangential_force": "N",
    "K_nn": "N/m",
    "K_tt": "N/m",
    "D_nn": "N s/m",
    "D_tt": "N s/m",
}
#: The user's variation recorded per trial.
TRIAL_FIELDS = ("stiffness_x", "stiffness_y", "period", "phase", "k_d1_x", "k_d1_y", "k_d2_x", "k_d2_y")


def _Scale(rng: np.random.Generator, spread: float) -> float:
    return 1.0 + spread * rng.uniform(-1.0, 1.0)


def DrawTrialUser(
    rng: np.random.Generator, scenario: HmanPathScenario, spreads: HmanTrialsParams = None
) -> typing.Tuple[float, HumanArmParams]:
    """One user as a trial of the multiple-trial study draws it, from ``rng``, around
    ``scenario``'s user and with ``spreads``' spreads (default ``scenario.trials``; its
    disturbance spread and count are not used): ``(period, human)``, the user's period
    in s, within (1 +- period_spread) of 2 pi / omega and a whole number of the control
    step (the robot's circle runs at it: omega = 2 pi / period), and their arm
    (``HumanArmParams``: stiffness x and y within (1 +- stiffness_spread) of the
    scenario's, the phase within +- phase_spread rad of it, the offset and sign kept).

    ``TrialScenario`` draws each trial's user with it (then the disturbance, from the same
    generator) and ``rehab_drake.population.Population.HumanArmPatient`` a virtual
    patient's arm, each from a generator of its own."""
    p = scenario.trials if spreads is None else spreads
    h = scenario.time_step
    period = round(2 * math.pi / scenario.omega * _Scale(rng, p.period_spread) / h) * h
    human = dc.replace(
        scenario.human,
        stiffness_x=scenario.human.stiffness_x * _Scale(rng, p.stiffness_spread),
        stiffness_y=scenario.human.stiffness_y * _Scale(rng, p.stiffness_spread),
        phase=scenario.human.phase + p.phase_spread * rng.uniform(-1.0, 1.0),
    )
    return period, human


def TrialScenario(scenario: HmanPathScenario, mode: str, trial: int) -> HmanPathScenario:
    """The single run of ``trial`` (0-based) in ``mode``: the adaptive scheme with the user
    drawn as ``scenario.trials`` says (``DrawTrialUser``, then the disturbance),
    reproducible from (random_seed, mode, trial)."""
    p = scenario.trials
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if not 0 <= trial < p.count:
        raise ValueError(f"trial must be in [0, {p.count - 1}] (trials.count = {p.count}), got {trial}")
    rng = np.random.default_rng([scenario.random_seed, MODES.index(mode), trial])
    period, human = DrawTrialUser(rng, scenario)
    d = scenario.disturbance
    gains = ("k_d1_x", "k_d1_y", "k_d2_x", "k_d2_y")
    disturbance = dc.replace(
        d, **{name: getattr(d, name) * _Scale(rng, p.disturbance_spread) for name in gains}
    )
    return dc.replace(
        scenario,
        study="single",
        mode=mode,
        controller="adaptive",
        omega=2 * math.pi / period,
        human=human,
        disturbance=disturbance,
        random_seed=int(rng.integers(2**32)),
    )


#: Each row's columns that are text (the others are numbers).
_TEXT_COLUMNS = ("mode",)


@dc.dataclass(frozen=True)
class HmanTrialStudy(ExperimentMetrics):
    """What the multiple-trial study measured (``MeasureHmanPathTrials``); ``results`` and
    ``scenario`` are the study's (ExperimentMetrics).

    Attributes:
        rows: one dict per run (mode, trial, the user's variation ``TRIAL_FIELDS``, the
            per-trial averages ``TRIAL_METRICS``, ``realtime_factor`` and the safety counts).
        anova: per metric, the one-way ANOVA across the three modes (scipy's ``f_oneway``):
            {"F": ..., "p": ...}; NaN where the metric is constant within every mode.
        cycles: cycles per trial.
    """

    rows: list
    anova: dict
    cycles: int

    def Values(self, metric: str, mode: str) -> np.ndarray:
        """The per-trial averages of ``metric`` in ``mode``, in trial order."""
        return np.array([row[metric] for row in self.rows if row["mode"] == mode])

    def scalars(self) -> dict:
        """What a sweep tabulates: per mode and metric the mean over the trials
        (``<mode>_<metric>``) and per metric the ANOVA's p-value (``anova_p_<metric>``)."""
        out = {}
        for mode in MODES:
            for n in TRIAL_METRICS:
                v = self.Values(n, mode)
                out[f"{mode}_{n}"] = float(v.mean()) if v.size else float("nan")
        out.update({f"anova_p_{n}": float(self.anova[n]["p"]) for n in TRIAL_METRICS})
        return out

    def Format(self) -> str:
        """The per-trial table, the means and standard deviations per mode, and the ANOVA."""
        names = list(TRIAL_METRICS)
        width = {n: max(len(n) + 2, 10) for n in names}
        head = f"{'mode':>10}{'trial':>6}{'K_h x N/m':>10}{'T s':>7}"
        head += "".join(f"{n:>{width[n]}}" for n in names)
        title = f"paper 003, section 4.6: {len(self.rows)} runs of {self.cycles} cycles, cycle means"
        lines = [title, head]
        for row in self.rows:
            lines.append(
                f"{row['mode']:>10}{row['trial'] + 1:>6}{row['stiffness_x']:>10.1f}{row['period']:>7.3f}"
                + "".join(f"{row[n]:>{width[n]}.4f}" for n in names)
            )
        lines.append("mean +- SD per mode:")
        for mode in MODES:
            cells = []
            for n in names:
                v = self.Values(n, mode)
                cells.append(f"{n} {v.mean():.4f} +- {v.std(ddof=1) if v.size > 1 else 0.0:.4f}")
            lines.append(f"{mode:>10}: " + ", ".join(cells))
        lines.append("one-way ANOVA across the modes (scipy.stats.f_oneway):")
        for n in names:
            a = self.anova[n]
            lines.append(f"  {n:>16} ({TRIAL_METRICS[n]}): F = {a['F']:.4g}, p = {a['p']:.3g}")
        return "\n".join(lines)

    def WriteCsv(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(self.rows[0]))
            writer.writeheader()
            writer.writerows(self.rows)
        return path


def Anova(groups) -> dict:
    """One-way ANOVA of ``groups`` (arrays): {"F", "p"}, NaN when it is undefined (fewer than
    two values in a group, or no spread within the groups)."""
    groups = [np.asarray(g, float) for g in groups]
    if min(len(g) for g in groups) < 2 or all(np.ptp(g) == 0.0 for g in groups):
        return {"F": math.nan, "p": math.nan}
    result = stats.f_oneway(*groups)
    return {"F": float(result.statistic), "p": float(result.pvalue)}


def RunHmanPathTrials(scenario: HmanPathScenario, *, progress: bool = False) -> Results:
    """Runs ``scenario.trials.count`` trials in each mode (``TrialScenario``), each the
    single experiment (``RunHmanPath``) of its own scenario reduced to its averages as it
    ends (a trial's logs are not kept). Returns the study's Results: one array per column
    of the rows (``trial_<column>``: the mode, the trial, the user's variation, the
    per-trial averages, the speed and the safety counts), ``meta["cycles"]``.

    Interrupted (an exception in a system, KeyboardInterrupt, ``Terminated``), the
    exception leaves with ``partial_results``: the finished trials' rows,
    ``meta["incomplete"]``."""
    rows = []
    try:
        for mode in MODES:
            for trial in range(scenario.trials.count):
                s = TrialScenario(scenario, mode, trial)
                r = RunHmanPath(s, progress=progress)
                means = MeasureHmanPath(r, s).Means()
                h, d = s.human, s.disturbance
                rows.append(
                    dict(
                        mode=mode,
                        trial=trial,
                        stiffness_x=h.stiffness_x,
                        stiffness_y=h.stiffness_y,
                        period=s.period,
                        phase=h.phase,
                        k_d1_x=d.k_d1_x,
                        k_d1_y=d.k_d1_y,
                        k_d2_x=d.k_d2_x,
                        k_d2_y=d.k_d2_y,
                        **{n: means[n] for n in TRIAL_METRICS},
                        realtime_factor=r.meta["realtime_factor"],
                        learner_stops=r.meta["learner_stops"],
                        learner_clips=r.meta["learner_clips"],
                        gain_limits=r.meta["gain_limits"],
                    )
                )
    except BaseException as e:
        e.partial_results = _RowsResults(rows, scenario)
        e.partial_results.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500])
        raise
    return _RowsResults(rows, scenario)


def _RowsResults(rows: list, scenario: HmanPathScenario) -> Results:
    r = Results(meta=dict(cycles=int(scenario.cycles), study="trials", trials=len(rows)))
    for key in rows[0] if rows else ():
        values = [row[key] for row in rows]
        r[f"trial_{key}"] = np.array(values, dtype="U16") if key in _TEXT_COLUMNS else np.array(values)
    return r


def TrialRows(r: Results) -> list:
    """The rows (one dict per run) of a study's Results (``RunHmanPathTrials``), with plain
    Python values."""
    columns = [k[len("trial_") :] for k in r if k.startswith("trial_")]
    n = len(r[f"trial_{columns[0]}"]) if columns else 0
    return [{c: r[f"trial_{c}"][i].item() for c in columns} for i in range(n)]


def MeasureHmanPathTrials(r: Results, scenario: HmanPathScenario) -> HmanTrialStudy:
    """The study's metrics from its Results: the rows, the ANOVA of each per-trial average
    across the modes, the cycles per trial."""
    rows = TrialRows(r)
    by_mode = {mode: [row for row in rows if row["mode"] == mode] for mode in MODES}
    anova = {n: Anova([np.array([row[n] for row in by_mode[mode]]) for mode in MODES]) for n in TRIAL_METRICS}
    return HmanTrialStudy(rows=rows, anova=anova, cycles=int(r.meta["cycles"]), results=r, scenario=scenario)
