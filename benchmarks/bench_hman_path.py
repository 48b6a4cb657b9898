"""Speed of paper 003's H-MAN path control (the 20-cycle adaptive run) against the bare
plant, measured in one run.

    .venv/bin/python benchmarks/bench_hman_path.py [--cycles 20] [--mode assistive]
        [--controller adaptive] [--no-breakdown]

Runs the scenario (default ``hman_path.yaml``: 20 cycles of eq. 25's circle, assistive,
adaptive impedance and trajectory learning, 1 kHz control, 1 ms plant) through
``RunHmanPath``, then the bare plant in the same process: the H-MAN station with nothing but
its plant (no user, no controller, no loggers; no visual geometry, as the run without
meshcat), the total
force the run applied to the joints x, y (the clamped controller force u plus the user's
f_h + f_d, replayed from a C++ TrajectorySource through the ForceSelector gain) on its
applied generalized force, at the same 1 ms step, so the plant does the same work.

Prints simulated seconds per wall second of each (``RunHmanPath``'s own timing:
Initialize and AdvanceTo, not the diagram's construction), their ratio, and where the full
run's wall time goes: each Python system's callbacks (PathFrame's cache and outputs, the
controller's and the learner's updates), timed by wrapping them (``time.perf_counter``
around each call, nested calls counted once, in the innermost system; the time inside
includes the C++ ports they evaluate, not pybind's dispatch into them), in a second,
instrumented run of the same scenario. Target: the full run at least 20x real time.
"""

import argparse
import collections
import functools
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.diagrams.hman_path import LoadHmanPathScenario, RunHmanPath
from rehab_drake.diagrams.hman_path.diagram import ForceSelector
from rehab_drake.diagrams.stations import AddHmanStation
from rehab_drake.systems import AdaptiveImpedanceController, PathFrame, PathTrajectoryLearner

#: The Python systems' callbacks the breakdown times (class, method names).
CALLBACKS = (
    (PathFrame, ("_calc_cache", "_error", "_error_rate", "_rotation_and_errors")),
    (AdaptiveImpedanceController, ("_update",)),
    (PathTrajectoryLearner, ("_update", "_initialize")),
)


def RunBare(scenario, r, duration):
    """The bare plant under the run's total joint force (from its logs, first-order hold),
    for ``duration`` s. Returns the wall time, s."""
    b = DiagramBuilder()
    station = AddHmanStation(b, scenario.plant_config, hand_visual=False)  # as the run without meshcat
    plant, robot = station.plant, station.robot
    limit = np.array(
        [plant.get_joint_actuator(a).effort_limit() for a in plant.GetJointActuatorIndices(robot)]
    )
    force = np.clip(r["u"], -limit, limit) + r["f_h"] + r["f_d"]
    source = b.AddNamedSystem(
        "replayed_force", TrajectorySource(PiecewisePolynomial.FirstOrderHold(r["time"], force.T))
    )
    to_joints = b.AddNamedSystem("joint_force", MatrixGain(ForceSelector(plant, robot)))
    b.Connect(source.get_output_port(), to_joints.get_input_port())
    b.Connect(to_joints.get_output_port(), plant.get_applied_generalized_force_input_port())
    simulator = Simulator(b.Build())
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start


class CallbackTimer:
    """Wraps the CALLBACKS (on their classes, before the diagram is built) with wall-clock
    timing, exclusive of the nested timed calls: ``seconds[(class, method)]``."""

    def __init__(self):
        self.seconds = collections.Counter()
        self.calls = collections.Counter()
        self._stack = []
        self._saved = []

    def __enter__(self):
        for cls, names in CALLBACKS:
            for name in names:
                original = getattr(cls, name, None)
                if original is None:  # not in this version of the system
                    continue
                self._saved.append((cls, name, original))
                setattr(cls, name, self._Wrap(f"{cls.__name__}.{name}", original))
        return self

    def __exit__(self, *args):
        for cls, name, original in self._saved:
            setattr(cls, name, original)

    def _Wrap(self, key, function):
        stack, seconds, calls = self._stack, self.seconds, self.calls

        @functools.wraps(function)
        def timed(*args, **kwargs):
            stack.append(0.0)  # time of the nested timed calls
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                total = time.perf_counter() - start
                nested = stack.pop()
                seconds[key] += total - nested
                calls[key] += 1
                if stack:
                    stack[-1] += total

        return timed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=20)
    parser.add_argument("--mode", default="assistive")
    parser.add_argument("--controller", default="adaptive")
    parser.add_argument("--no-breakdown", action="store_true", help="skip the instrumented run")
    args = parser.parse_args()
    scenario = LoadHmanPathScenario(
        data=f"cycles: {args.cycles}\nmode: {args.mode}\ncontroller: {args.controller}"
    )
    r = RunHmanPath(scenario)
    sim_s, wall_full = r.meta["simulated_s"], r.meta["wall_s"]
    wall_bare = RunBare(scenario, r, sim_s)
    full, bare = sim_s / wall_full, sim_s / wall_bare
    step = scenario.plant_config.time_step
    print(
        f"H-MAN path (paper 003), {args.mode} {args.controller}, {args.cycles} cycles: {sim_s:.1f} s "
        f"simulated, plant step {step * 1e3:g} ms, control {1 / scenario.time_step:g} Hz"
    )
    print(f"  full run:    {full:6.1f}x real time ({wall_full:.2f} s wall)   target >= 20x")
    print(
        f"  bare plant:  {bare:6.1f}x real time ({wall_bare:.2f} s wall)   "
        "(the station's plant alone, the run's joint force replayed)"
    )
    print(f"  full / bare wall time: {wall_full / wall_bare:.2f}")
    if not args.no_breakdown:
        with CallbackTimer() as timer:
            r2 = RunHmanPath(scenario)
        wall = r2.meta["wall_s"]
        python = sum(timer.seconds.values())
        print(
            f"  instrumented run ({sim_s / wall:.1f}x real time, {wall:.2f} s wall): Python systems' "
            f"callbacks {100 * python / wall:.0f} % of the wall time ({python:.2f} s), "
            f"the bare plant's share {100 * wall_bare / wall:.0f} %, the rest (C++ primitives, "
            f"loggers, the framework and pybind's dispatch) {100 * (wall - python - wall_bare) / wall:.0f} %"
        )
        for key, seconds in timer.seconds.most_common():
            per = 1e6 * seconds / max(timer.calls[key], 1)
            print(f"    {seconds:6.3f} s  {timer.calls[key]:6d} calls  {per:5.1f} us/call  {key}")
    print(f"  full run >= 20x real time: {'met' if full >= 20.0 else 'not met'}")


if __name__ == "__main__":
    main()
