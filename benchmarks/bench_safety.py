"""Cost of the safety layer (issue 12) in the self-paced knee experiment (paper 000).

    .venv/bin/python benchmarks/bench_safety.py [--repeats N]

Times the whole experiment (``RunKneeSelfPaced``: five demonstrations, the GMR fit, the
healthy check and 60 s of stage 3) in three versions, interleaved, the best of
``--repeats`` of each:

- "before": the supervisor off (``safety.enabled: false``), no faults: the bare loop;
- "default": the default scenario: the supervisor on, no faults (an empty fault list adds
  no system at all, ``AddSensorFaults``);
- "idle injector": the supervisor on and an injector holding a fault whose onset lies
  beyond the run (in every stage's diagram, never acting).

Target (issue 12): the supervisor and an idle injector together cost at most 5 % of the
experiment's wall time. The simulations' share is printed too (the supervisor runs once
per 10 ms control step, the plant's step being about 0.25 ms of wall time). The figures
are CPU times of this process (``time.process_time``), steadier than wall time on a shared
machine; the machine's load still moves them by several per cent between runs.

    .venv/bin/python benchmarks/bench_safety.py --instructions

counts instructions instead (valgrind's callgrind, ``benchmarks/instructions.py``: the
same figures whatever the machine's load, about 5 minutes): one stage-1 demonstration's
simulation (21.5 s, 2150 control steps; Initialize and AdvanceTo, not the diagram's
construction) in each version, built in one process, and the same ratio against the
target.
"""

import argparse
import dataclasses as dc
import math
import time

import instructions

from rehab_drake.diagrams.knee_self_paced import LoadKneeSelfPacedScenario, RunKneeSelfPaced
from rehab_drake.systems.fault_injection import SensorFault

#: Largest allowed extra wall time of the supervisor plus an idle injector.
TARGET_OVERHEAD = 0.05


def _Experiment(scenario):
    """Wall times of one whole run (``RunKneeSelfPaced``): total, and its simulations."""
    start = time.process_time()
    r = RunKneeSelfPaced(scenario)
    total = time.process_time() - start
    sims = r.meta["wall_stage1"] + r.meta.get("wall_check", 0.0) + r.meta["wall_stage3"]
    return total, sims


def _Versions():
    base = LoadKneeSelfPacedScenario()
    before = dc.replace(base, safety=dc.replace(base.safety, enabled=False), faults=())
    idle = SensorFault(type="noise_burst", onset=1e4, duration=1.0, magnitude=1.0)  # never acts
    after = dc.replace(base, faults=(idle,))
    return (("before", before), ("default", base), ("idle injector", after))


def _CountedChild():
    """Under callgrind: one demonstration's simulation per version, each between two marks."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    from rehab_drake.diagrams.knee_self_paced import MakeKneeSelfPacedDiagram
    from rehab_drake.diagrams.knee_self_paced.diagram import FitKneeRdmp
    from rehab_drake.models.lower_limb_pr4.kinematics import LowerLimbPr4Kinematics

    versions = _Versions()
    t_path, _, _, model = FitKneeRdmp(versions[0][1], LowerLimbPr4Kinematics())
    for name, scenario in versions:
        built = MakeKneeSelfPacedDiagram(scenario, "demonstration", model)
        simulator = Simulator(built.diagram)
        ApplySimulatorConfig(scenario.simulator_config, simulator)
        instructions.Mark(f"build {name}")
        simulator.Initialize()
        simulator.AdvanceTo(t_path[-1])
        instructions.Mark(name)


def _Instructions():
    counts = instructions.RunCounted([__file__, "--counted-child"])
    names = [name for name, _ in _Versions()]
    n0 = counts["before"]
    print("safety layer cost in one knee demonstration's simulation (instructions, callgrind)")
    for name in names:
        print(f"  {name:<14s} {counts[name] / 1e9:8.3f} G ({(counts[name] - n0) / n0:+6.1%})")
    overhead = (counts["idle injector"] - n0) / n0
    verdict = "meets" if overhead <= TARGET_OVERHEAD else "MISSES"
    print(f"  supervisor + idle injector: {overhead:+.1%} ({verdict} the {TARGET_OVERHEAD:.0%} target)")
    return overhead


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--instructions", action="store_true", help="count instructions (valgrind) instead")
    parser.add_argument("--counted-child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.counted_child:
        return _CountedChild()
    if args.instructions:
        return _Instructions()
    versions = _Versions()
    best = {name: (math.inf, math.inf) for name, _ in versions}
    for _ in range(args.repeats):  # interleaved, so the machine's load moves all alike
        for name, scenario in versions:
            total, sims = _Experiment(scenario)
            best[name] = (min(best[name][0], total), min(best[name][1], sims))
    t0, s0 = best["before"]
    print(f"safety layer cost in the knee experiment, best of {args.repeats} (CPU s)")
    print(f"  {'version':<14s} {'experiment':>10s} {'simulations':>12s}")
    for name, _ in versions:
        t, sims = best[name]
        print(f"  {name:<14s} {t:8.2f} s ({(t - t0) / t0:+6.1%}) {sims:7.2f} s ({(sims - s0) / s0:+6.1%})")
    overhead = (best["idle injector"][0] - t0) / t0
    verdict = "meets" if overhead <= TARGET_OVERHEAD else "MISSES"
    print(
        f"  supervisor + idle injector: {overhead:+.1%} of the experiment "
        f"({verdict} the {TARGET_OVERHEAD:.0%} target)"
    )
    return overhead


if __name__ == "__main__":
    main()
