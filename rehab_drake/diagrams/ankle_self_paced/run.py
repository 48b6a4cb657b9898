"""Runs paper 000's three stages on the 3-PRS with the foot (``RunAnkleSelfPaced``) and the
command line's run to files (``RunAnkleSelfPacedToFiles``)."""

import dataclasses as dc
import time
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.diagrams.ankle_self_paced.diagram import FitAnkleRdmp, MakeAnkleSelfPacedDiagram
from rehab_drake.diagrams.ankle_self_paced.scenario import AnkleSelfPacedScenario, LoadAnkleSelfPacedScenario
from rehab_drake.learning import fit_gmr

_MOMENTS = ("dorsiflexion_moment", "plantarflexion_moment", "inversion_moment", "eversion_moment")


def _Simulate(built, duration, seed, progress):
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    built.diagram.SetRandomContext(root, RandomGenerator(seed))
    simulator.Initialize()
    t = 0.0
    while t < duration - 1e-9:
        t = min(t + 1.0, duration)
        simulator.AdvanceTo(t)
        progress(t)
    logs = {name: logger.FindLog(root).data().T.copy() for name, logger in built.loggers.items()}
    logs["time"] = built.loggers["phase"].FindLog(root).sample_times()
    return logs


def RunAnkleSelfPaced(scenario: AnkleSelfPacedScenario = None, progress: bool = False):
    """Stage 1 (``n_demonstrations`` healthy runs at nu = 1, each foot's passive moments
    scaled by a seeded 1 +- moment_spread), stage 2 (the GMR of the dorsiflexion moment over
    the phase), stage 3 (the injured foot with the gate closing the loop). Returns
    (Results, gmr): ``demo_phase``, ``demo_force`` (n, T); ``check_phase``, ``check_nu``,
    ``check_z`` of a healthy run through the gate; ``time``, ``phase``, ``force``, ``nu``,
    ``z`` of stage 3; in ``meta`` the wall time."""
    scenario = LoadAnkleSelfPacedScenario() if scenario is None else scenario
    start = time.perf_counter()
    _, model = FitAnkleRdmp(scenario)
    rng = np.random.default_rng(scenario.random_seed)
    r = Results()
    phases, forces = [], []
    for k in range(scenario.n_demonstrations):
        scale = 1.0 + scenario.moment_spread * rng.standard_normal()
        foot = dc.replace(scenario.foot, **{m: getattr(scenario.foot, m) * scale for m in _MOMENTS})
        built = MakeAnkleSelfPacedDiagram(scenario, model, foot=foot)
        bar = Progress(f"healthy demonstration {k + 1}", scenario.duration, progress)
        logs = _Simulate(built, scenario.duration, scenario.random_seed + k, bar)
        phases.append(logs["phase"][:, 0])
        forces.append(logs["force"][:, 0])
    T = min(len(p) for p in phases)
    r["demo_phase"] = np.array([p[:T] for p in phases])
    r["demo_force"] = np.array([f[:T] for f in forces])
    gmr = fit_gmr(r["demo_phase"], r["demo_force"], n_components=scenario.n_components)
    # a healthy run through the gate (its foot unscaled, its own noise) must never reverse
    built = MakeAnkleSelfPacedDiagram(scenario, model, gmr=gmr, injured=False)
    bar = Progress("healthy foot, gate on", scenario.duration + 1.0, progress)
    check = _Simulate(
        built, scenario.duration + 1.0, scenario.random_seed + scenario.n_demonstrations + 1, bar
    )
    r["check_phase"], r["check_nu"], r["check_z"] = check["phase"][:, 0], check["nu"][:, 0], check["z"][:, 0]
    built = MakeAnkleSelfPacedDiagram(scenario, model, gmr=gmr, injured=True)
    bar = Progress("injured foot, gate on", scenario.stage3_duration, progress)
    logs = _Simulate(built, scenario.stage3_duration, scenario.random_seed + scenario.n_demonstrations, bar)
    for key in ("time", "phase", "force", "nu", "z"):
        r[key] = logs[key] if key == "time" else logs[key][:, 0]
    r.meta.update(wall_s=float(time.perf_counter() - start))
    return r, gmr


def MeasureAnkleSelfPaced(r: Results) -> dict:
    """Reversals (nu crossing below 0), the largest z-score, the furthest phase reached (the
    smallest), the healthy and injured peak moments."""
    nu = r["nu"]
    reversals = int(np.sum((nu[1:] < 0) & (nu[:-1] >= 0)))
    return dict(
        reversals=reversals,
        healthy_min_nu=float(np.min(r["check_nu"])),
        healthy_peak_z=float(np.max(r["check_z"])),
        healthy_finished=bool(r["check_phase"][-1] <= np.min(r["demo_phase"]) + 1e-9),
        peak_z=float(np.max(r["z"])),
        furthest_phase=float(np.min(r["phase"])),
        healthy_peak_moment=float(np.max(r["demo_force"])),
        injured_peak_moment=float(np.max(r["force"])),
    )


def RunAnkleSelfPacedToFiles(
    scenario: AnkleSelfPacedScenario, out, record: bool = True, progress: bool = False
):
    """What ``rehab-drake simulate ankle-self-paced`` does: writes ``out/ankle_self_paced/``:
    ``results.npz`` and ``ankle_self_paced.png``; returns the summary. (No recording: the
    3-PRS's recordings are the ankle ILC's and the robot's tour.)"""
    from rehab_drake.diagrams.ankle_self_paced.figures import WriteAnkleSelfPacedFigure

    out = Path(out) / "ankle_self_paced"
    r, gmr = RunAnkleSelfPaced(scenario, progress=progress)
    m = MeasureAnkleSelfPaced(r)
    files = [r.save(out / "results.npz"), WriteAnkleSelfPacedFigure(r, gmr, out / "ankle_self_paced.png")]
    lines = [
        f"paper 000's gate on the 3-PRS (paper 001's robot and foot), {r.meta['wall_s']:.1f} s wall",
        f"healthy peak dorsiflexion moment {m['healthy_peak_moment']:.2f} N m, "
        f"injured {m['injured_peak_moment']:.2f} N m",
        f"healthy run through the gate: min nu {m['healthy_min_nu']:.3f}, peak z {m['healthy_peak_z']:.1f}, "
        f"{'reached' if m['healthy_finished'] else 'did not reach'} the end",
        f"stage 3 (injured): {m['reversals']} reversals, peak z {m['peak_z']:.1f}, "
        f"furthest phase {m['furthest_phase']:.3f}",
    ]
    return "\n".join(lines + [f"wrote {f}" for f in files])
