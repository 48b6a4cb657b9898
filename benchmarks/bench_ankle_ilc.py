"""Speed of paper 001's ankle ILC run on the 3-PRS with the foot, against the bare plant,
measured in one run.

    .venv/bin/python benchmarks/bench_ankle_ilc.py [--repetitions 15] [--time-step 0.002]

Runs the default scenario (``ankle_ilc.yaml``: 15 repetitions of the three-degree-of-freedom
exercise, 2 ms plant), then two peers replaying, from a C++ TrajectorySource, the joint
command the full run sent, so the plant does the same work:

- the bare plant: the robot and the foot (with its passive ankle moments, part of the
  patient model) under the plant's own PD, the command on its desired-state port;
- the station: the same plus the sensor and the 100 Hz joint control (the integral).

Prints simulated seconds per wall second of each, the full run's wall time against the bare
plant's, the share of the full run's wall time that the controllers, sensing and loggers take
(1 - bare / full), the largest loop-closure gap (from the logged states), and where the
Python time goes (a profiled 10 s of the full diagram, per system callback). Targets (issue
9): at least 10x real time, the controllers, sensing and loggers at most a quarter of the
wall time, the gap at most 10 um at the 2 ms step.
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


def RunPeer(scenario, times, commands, duration, with_station: bool):
    """The replayed command into the bare plant (``with_station`` False: robot and foot under
    the plant's PD) or into the station (its sensor and the 100 Hz joint control)."""
    b = DiagramBuilder()
    sensor = scenario.sensor if with_station else None
    station = AddAnkle3PrsStation(b, scenario.plant_config, scenario.foot, sensor_params=sensor)
    rate = np.gradient(commands, times, axis=1)
    trajectory = PiecewisePolynomial.FirstOrderHold(times, np.vstack([commands, rate]))
    source = b.AddNamedSystem("replayed_command", TrajectorySource(trajectory))
    if with_station:
        split = b.AddNamedSystem("split", Demultiplexer([3, 3]))
        b.Connect(source.get_output_port(), split.get_input_port())
        AddAnkle3PrsJointControl(
            b, station, split.get_output_port(0), split.get_output_port(1), scenario.joint_control
        )
    else:
        b.Connect(source.get_output_port(), station.ports["desired_state"])
    sim = Simulator(b.Build())
    sim.Initialize()
    start = time.perf_counter()
    sim.AdvanceTo(duration)
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=15)
    parser.add_argument(
        "--time-step", type=float, default=None, help="plant step, s (default the scenario's)"
    )
    parser.add_argument("--no-profile", action="store_true", help="skip the profiled breakdown")
    args = parser.parse_args()
    text = f"dmp: {{repetitions: {args.repetitions}}}"
    if args.time_step is not None:
        text += f"\nplant_config: {{time_step: {args.time_step}}}"
    scenario = LoadAnkleIlcScenario(data=text)
    sim_s, wall_full, times, commands, states, station = RunFull(scenario)
    wall_bare = RunPeer(scenario, times, commands, sim_s, with_station=False)
    wall_station = RunPeer(scenario, times, commands, sim_s, with_station=True)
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
        "(robot + foot under the plant's PD, the command replayed)"
    )
    print(
        f"  station:       {sim_s / wall_station:6.1f}x real time ({wall_station:.1f} s wall)   "
        "(+ sensor and 100 Hz joint control)"
    )
    print(f"  full / bare wall time: {wall_full / wall_bare:.2f}")
    share = (wall_full - wall_bare) / wall_full
    print(
        f"  controllers, sensing and loggers: {100 * share:.0f} % of the full run's wall time   "
        "target <= 25 %"
    )
    print(f"  largest loop-closure gap: {max(gaps):.2e} m   target <= 1e-5 m")
    if not args.no_profile:
        Profile(scenario)


def Profile(scenario, duration=10.0):
    """Where the full diagram's Python time goes: cumulative seconds per system callback over
    ``duration`` s (under cProfile, which slows everything about 1.3x)."""
    import cProfile
    import pstats

    built = MakeAnkleIlcDiagram(scenario)
    sim = Simulator(built.diagram)
    sim.Initialize()
    profile = cProfile.Profile()
    profile.enable()
    sim.AdvanceTo(duration)
    profile.disable()
    stats = pstats.Stats(profile).stats
    total = sum(v[2] for v in stats.values())  # tottime of everything
    rows = []
    for (path, _, name), (_, _, _, cum, _) in stats.items():
        if (
            name in ("_update", "_calc", "_calc_generalized", "_CalcError", "_calc_torque")
            and "rehab_drake" in path
        ):
            rows.append((cum, f"{path.split('rehab_drake/')[-1]}:{name}"))
    print(f"  profiled {duration:g} s of the full diagram: {total:.2f} s in all")
    for cum, where in sorted(rows, reverse=True):
        print(f"    {cum:6.3f} s  {where}")


if __name__ == "__main__":
    main()
