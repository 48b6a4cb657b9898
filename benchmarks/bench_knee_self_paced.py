"""Speed of the self-paced knee experiment (paper 000), measured in one run.

    .venv/bin/python benchmarks/bench_knee_self_paced.py

Prints the real-time factor (simulated seconds per wall second) of each stage, of the
simulations together and of the whole experiment (offline fits and post-processing
included), the loop-closure gap, and the share of the wall time spent in the plant (robot +
leg model + force/torque sensor under a C++ trajectory source, timed in the same run as its
peer) against the Python systems of the controller (RDMP, gate, representative force, PID
integral), at the scenario's plant step and at 5 ms. Target: the simulations ("simulation
only") at least 45x real time at the scenario's step, with the loop-closure gap at most 10
micrometres. The machine's load moves every figure together; the plant's share is the
steadier comparison between two versions.
"""

import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource

from rehab_drake.diagrams.knee_self_paced import (
    FitKneeRdmp,
    LoadKneeSelfPacedScenario,
    MakeKneeSelfPacedDiagram,
    MeasureKneeSelfPaced,
    RunKneeSelfPaced,
)
from rehab_drake.diagrams.stations import AddLowerLimbPr4Station
from rehab_drake.models.lower_limb_pr4.exercises import KneePathJointTrajectory
from rehab_drake.models.lower_limb_pr4.kinematics import LowerLimbPr4Kinematics

#: Simulations (stages 1 and 3 and the healthy check) per wall second, at least.
TARGET_RTF = 45.0


def _Timed(diagram, duration):
    """Wall time of ``duration`` simulated seconds of ``diagram`` from its default context."""
    sim = Simulator(diagram)
    sim.Initialize()
    start = time.perf_counter()
    sim.AdvanceTo(duration)
    return time.perf_counter() - start


def _plant_only(scenario):
    """The robot + leg + sensor under a C++ trajectory source along the knee path (21.51 s),
    no Python controller: the peer each demonstration is timed against."""
    b = DiagramBuilder()
    station = AddLowerLimbPr4Station(
        b,
        plant_config=scenario.plant_config,
        leg_params=scenario.leg,
        sensor_params=scenario.sensor,
    )
    traj = KneePathJointTrajectory(station.kinematics, path=scenario.path)
    src = b.AddSystem(TrajectorySource(traj, output_derivative_order=1))
    b.Connect(src.get_output_port(), station.plant.get_desired_state_input_port(station.robot))
    return b.Build()


def _PlantShare(scenario, rdmp_model, rounds=3):
    """(plant s, demonstration s): the best of ``rounds`` alternated timings of the bare plant
    and of one demonstration's diagram over the knee path, so that both see the same load."""
    plant = _plant_only(scenario)
    demo = MakeKneeSelfPacedDiagram(scenario, "demonstration", rdmp_model).diagram
    duration = scenario.path.duration
    times = [(_Timed(plant, duration), _Timed(demo, duration)) for _ in range(rounds)]
    return min(t for t, _ in times), min(t for _, t in times)


def _report(label, scenario):
    start = time.perf_counter()
    r = RunKneeSelfPaced(scenario)
    total = time.perf_counter() - start
    m = MeasureKneeSelfPaced(r)
    meta = r.meta
    demo = meta["demo_duration"]
    n = r.demo_force.shape[0]
    sims = {
        "stage 1": (n * demo, meta["wall_stage1"]),
        "healthy check": (demo, meta.get("wall_check", np.nan)),
        "stage 3": (meta["stage3_duration"], meta["wall_stage3"]),
    }
    simulated = sum(s for s, _ in sims.values())
    sim_wall = sum(w for _, w in sims.values())
    plant, demo_wall = _PlantShare(scenario, FitKneeRdmp(scenario, LowerLimbPr4Kinematics())[3])
    config = scenario.plant_config
    print(f"{label}: plant step {1e3 * config.time_step:g} ms ({config.discrete_contact_approximation})")
    for name, (sim, wall) in sims.items():
        print(f"  {name:<15s} {sim:7.2f} s simulated in {wall:6.2f} s: {sim / wall:6.1f}x real time")
    print(f"  {'stage 2':<15s} GMR fit {meta['wall_stage2']:.2f} s")
    print(f"  simulation only {simulated:7.2f} s in {sim_wall:6.2f} s: {simulated / sim_wall:6.1f}x")
    rtf = simulated / total
    print(f"  whole experiment (fits, post-processing included) {total:.2f} s wall: {rtf:.1f}x")
    share = plant / demo_wall
    print(
        f"  one demonstration, best of 3 alternated with its peer: {demo / demo_wall:.1f}x real time; "
        f"the plant (robot + leg + sensor under a C++ trajectory source, {demo / plant:.1f}x alone) "
        f"takes {100 * share:.0f} % of it, the Python controller systems, loggers and wiring "
        f"{100 * (1 - share):.0f} %"
    )
    print(
        f"  loop-closure gap, max over all runs: {1e6 * m.max_gap:.2f} um; tracking RMS "
        f"{1e3 * max(m.tracking_rms):.2f} mm"
    )
    sim_rtf = simulated / sim_wall
    ok = sim_rtf >= TARGET_RTF and m.max_gap <= 1e-5
    print(
        f"  target: simulations >= {TARGET_RTF:g}x with gap <= 10 um: {'meets' if ok else 'MISSES'} "
        f"(ratio {sim_rtf / TARGET_RTF:.2f}, gap ratio {m.max_gap / 1e-5:.2f})"
    )


def main():
    scenario = LoadKneeSelfPacedScenario()
    # warm-up (imports, BLAS threads); each measured run fits its own RDMP and GMR
    RunKneeSelfPaced(
        LoadKneeSelfPacedScenario(data="n_demonstrations: 2\nstage3_duration: 1.0\nhealthy_check: false\n")
    )
    _report("scenario default", scenario)
    _report("5 ms step", LoadKneeSelfPacedScenario(data="plant_config: {time_step: 0.005}\n"))


if __name__ == "__main__":
    main()
