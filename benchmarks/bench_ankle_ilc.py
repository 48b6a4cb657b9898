"""Speed of paper 001's ankle ILC run on the 3-PRS with the foot, against the bare plant,
measured in one run.

    .venv/bin/python benchmarks/bench_ankle_ilc.py [--repetitions 15]

Runs the default scenario (``ankle_ilc.yaml``: 15 repetitions of the three-degree-of-freedom
exercise, 2 ms plant), then its peer: the same station (robot, foot, passive ankle moments,
sensor) and joint control replaying, from a C++ TrajectorySource, the joint command the full
run sent, so the plant does the same work without the Python controllers (DMP, ILC, workspace
command, emergency stop, force profile). Prints simulated seconds per wall second of both,
their ratio, the controllers' share of the full run's wall time, and the largest loop-closure
gap over the run (from the logged states). Targets (issue 9): at least 10x real time, the
controllers at most a quarter of the wall time, the gap at most 10 um at the 2 ms step.
"""

import argparse
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.diagrams.ankle_ilc import LoadAnkleIlcScenario, MakeAnkleIlcDiagram
from rehab_drake.diagrams.stations import AddAnkle3PrsStation
from rehab_drake.models.ankle_3prs.kinematics import LoopClosureGap
from rehab_drake.systems import AddAnkle3PrsJointControl


def RunFull(scenario):
    built = MakeAnkleIlcDiagram(scenario)
    sim = Simulator(built.diagram)
    sim.Initialize()
    root = sim.get_mutable_context()
    dmp_context = built.dmp.GetMyContextFromRoot(root)
    start = time.perf_counter()
    while not built.dmp.IsFinished(dmp_context) and root.get_time() < scenario.run_limit:
        sim.AdvanceTo(root.get_time() + 1.0)
    wall = time.perf_counter() - start
    log = built.loggers["joint_command"].FindLog(root)
    states = built.loggers["plant_state"].FindLog(root).data().T
    return root.get_time(), wall, log.sample_times(), log.data(), states, built.station


def RunBare(scenario, times, commands, duration):
    b = DiagramBuilder()
    station = AddAnkle3PrsStation(b, scenario.plant_config, scenario.foot, sensor_params=scenario.sensor)
    rate = np.gradient(commands, times, axis=1)
    source = b.AddNamedSystem(
        "replayed_command",
        TrajectorySource(PiecewisePolynomial.FirstOrderHold(times, np.vstack([commands, rate]))),
    )
    split = b.AddNamedSystem("split", Demultiplexer([3, 3]))
    b.Connect(source.get_output_port(), split.get_input_port())
    AddAnkle3PrsJointControl(
        b, station, split.get_output_port(0), split.get_output_port(1), scenario.joint_control
    )
    sim = Simulator(b.Build())
    sim.Initialize()
    start = time.perf_counter()
    sim.AdvanceTo(duration)
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=15)
    args = parser.parse_args()
    scenario = LoadAnkleIlcScenario(data=f"dmp: {{repetitions: {args.repetitions}}}")
    sim_s, wall_full, times, commands, states, station = RunFull(scenario)
    wall_bare = RunBare(scenario, times, commands, sim_s)
    plant, robot = station.plant, station.robot
    context = plant.CreateDefaultContext()
    gaps = []
    for x in states[::10]:
        plant.SetPositions(context, x[: plant.num_positions()])
        gaps.append(LoopClosureGap(plant, context, robot, station.kinematics))
    step = plant.time_step()
    print(
        f"ankle ILC (paper 001), {args.repetitions} repetitions, {sim_s:.1f} s simulated, "
        f"plant step {step * 1e3:g} ms"
    )
    print(f"  full diagram:  {sim_s / wall_full:6.1f}x real time ({wall_full:.1f} s wall)   target >= 10x")
    print(
        f"  bare plant:    {sim_s / wall_bare:6.1f}x real time ({wall_bare:.1f} s wall)   "
        "(station + joint control, the command replayed)"
    )
    print(f"  full / bare wall time: {wall_full / wall_bare:.2f}")
    share = (wall_full - wall_bare) / wall_full
    print(
        f"  controllers, sensing and loggers: {100 * share:.0f} % of the full run's wall time   "
        "target <= 25 %"
    )
    print(f"  largest loop-closure gap: {max(gaps):.2e} m   target <= 1e-5 m")


if __name__ == "__main__":
    main()
