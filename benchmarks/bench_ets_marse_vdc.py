"""Speed of paper 002's virtual decomposition controller on the ETS-MARSE (7 DOF, 1 ms),
measured in one run against the bare plant.

    .venv/bin/python benchmarks/bench_ets_marse_vdc.py [--repetitions 7] [--duration 10.5]
        [--no-experiment]

(a) One VDC update (``CalcForcedDiscreteVariableUpdate``: ports, eqs. 1-20, the adaptation,
    the validity check, the state writes) and its maths alone (``ComputeTorque``) against
    one ``plant.CalcInverseDynamics`` of the same plant, same process, best of
    ``--repetitions`` blocks of 300 calls each, alternated. The state is a point of the
    passive square with a small tracking error, where no validity repair runs; the repair
    (when an adaptation step would leave a link physically invalid, a few % to a fifth of
    the samples) is timed apart, on a large error. Target (issue 11): the update at most 10x
    the inverse dynamics.
(b) Simulated seconds per wall second of the VDC loop at 1 ms: the station's plant (SAP,
    1 ms) + the square's planner + the VDC on the applied generalized force, against the
    PD-only plant (the same station and planner, the plant's own PD on the desired state,
    no VDC) in the same run, best of three alternated runs of ``--duration`` s each; and
    the experiment itself (``RunEtsMarseVdcOnce``, the default scenario: the passive square,
    10.5 s, with its loggers). Target: the VDC loop at least 5x real time.
(c) The share of the VDC loop's wall time in Python systems (the VDC is the only one): its
    updates timed by ``time.perf_counter`` around each call (a subclass's ``_update``), in
    a separate instrumented run.
"""

import argparse
import time

import numpy as np
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource

from rehab_drake.diagrams.ets_marse_vdc import RunEtsMarseVdcOnce
from rehab_drake.diagrams.ets_marse_vdc.diagram import NominalPlantContext
from rehab_drake.diagrams.ets_marse_vdc.scenario import LoadEtsMarseVdcScenario
from rehab_drake.diagrams.stations import AddEtsMarseStation
from rehab_drake.models.ets_marse.exercises import REST_POSTURE, MakeSquareJointTrajectory
from rehab_drake.systems.vdc import VirtualDecompositionController


class _TimedVdc(VirtualDecompositionController):
    """The controller with its update timed (the callback is bound at construction, so the
    subclass's method is the one the event calls)."""

    seconds = 0.0
    calls = 0

    def _update(self, context, discrete_state):
        start = time.perf_counter()
        super()._update(context, discrete_state)
        self.seconds += time.perf_counter() - start
        self.calls += 1


def _Best(f, repetitions, number=300):
    best = np.inf
    for _ in range(repetitions):
        start = time.perf_counter()
        for _ in range(number):
            f()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def _Loop(scenario, with_vdc: bool, timed: bool = False):
    """(simulator, vdc or None, q0) of the station + planner + VDC (or the plant's PD)."""
    b = DiagramBuilder()
    station = AddEtsMarseStation(b, scenario.plant_config)
    plant, robot, kin = station.plant, station.robot, station.kinematics
    sq = scenario.square
    plan = MakeSquareJointTrajectory(kin, sq.segment_time, sq.approach_time, sq.hold_time)
    source = b.AddNamedSystem("planner", TrajectorySource(plan, output_derivative_order=1))
    vdc = None
    if with_vdc:
        accel = b.AddNamedSystem("planner_acceleration", TrajectorySource(plan.MakeDerivative(2)))
        nominal = NominalPlantContext(plant, robot, scenario.arm)
        cls = _TimedVdc if timed else VirtualDecompositionController
        vdc = b.AddNamedSystem("vdc", cls(plant, robot, scenario.vdc.Params(), plant_context=nominal))
        b.Connect(station.ports["state"], vdc.GetInputPort("state"))
        b.Connect(source.get_output_port(), vdc.GetInputPort("desired_state"))
        b.Connect(accel.get_output_port(), vdc.GetInputPort("desired_acceleration"))
        b.Connect(vdc.GetOutputPort("torque"), plant.get_applied_generalized_force_input_port())
    else:
        b.Connect(source.get_output_port(), plant.get_desired_state_input_port(robot))
    diagram = b.Build()
    sim = Simulator(diagram)
    root = sim.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), robot, np.asarray(REST_POSTURE, float))
    return sim, vdc, plant


def _Run(scenario, with_vdc, duration, timed=False):
    sim, vdc, _ = _Loop(scenario, with_vdc, timed)
    start = time.perf_counter()
    sim.Initialize()
    sim.AdvanceTo(duration)
    return time.perf_counter() - start, vdc


def UpdateTiming(scenario, repetitions):
    sim, vdc, plant = _Loop(scenario, True)
    root = sim.get_mutable_context()
    sim.Initialize()
    sim.AdvanceTo(2.0)  # on the square's approach, estimates adapting
    ctx = vdc.GetMyContextFromRoot(root)
    fixed = vdc.CreateDefaultContext()
    fixed.SetDiscreteState(ctx.get_discrete_state().Clone())
    x = vdc.GetInputPort("state").Eval(ctx)
    x_d = vdc.GetInputPort("desired_state").Eval(ctx)
    qdd = vdc.GetInputPort("desired_acceleration").Eval(ctx)
    for name, value in (("state", x), ("desired_state", x_d), ("desired_acceleration", qdd)):
        vdc.GetInputPort(name).FixValue(fixed, value)
    state = vdc.AllocateDiscreteVariables()
    vdc.CalcForcedDiscreteVariableUpdate(fixed, state)
    repaired = state.get_vector(4).get_value()[2] > fixed.get_discrete_state(4).get_value()[2]
    theta, theta_a = vdc.GetParameterArrays(fixed)
    # the repair path: a large tracking error, from the same estimates
    big = vdc.CreateDefaultContext()
    big.SetDiscreteState(ctx.get_discrete_state().Clone())
    rng = np.random.default_rng(0)
    vdc.GetInputPort("state").FixValue(big, x)
    vdc.GetInputPort("desired_state").FixValue(big, x + 0.05 * rng.standard_normal(x.size))
    vdc.GetInputPort("desired_acceleration").FixValue(big, qdd)
    vdc.CalcForcedDiscreteVariableUpdate(big, state)
    big_repaired = state.get_vector(4).get_value()[2] > big.get_discrete_state(4).get_value()[2]

    pc = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(pc, x)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(pc, forces)
    calls = {
        "inverse dynamics": lambda: plant.CalcInverseDynamics(pc, qdd, forces),
        "VDC update": lambda: vdc.CalcForcedDiscreteVariableUpdate(fixed, state),
        "VDC maths": lambda: vdc.ComputeTorque(x, x_d, qdd, theta, theta_a),
        "VDC update, repair": lambda: vdc.CalcForcedDiscreteVariableUpdate(big, state),
    }
    best = dict.fromkeys(calls, np.inf)
    for _ in range(repetitions):
        for name, f in calls.items():
            best[name] = min(best[name], _Best(f, 1))
    return best, repaired, big_repaired


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repetitions", type=int, default=7)
    parser.add_argument("--duration", type=float, default=10.5, help="simulated s of each loop run")
    parser.add_argument("--no-experiment", action="store_true", help="skip RunEtsMarseVdcOnce")
    args = parser.parse_args()
    scenario = LoadEtsMarseVdcScenario()

    best, repaired, big_repaired = UpdateTiming(scenario, args.repetitions)
    id_ = best["inverse dynamics"]
    print(f"ETS-MARSE VDC (paper 002), 7 DOF, {scenario.vdc.time_step * 1e3:g} ms")
    print(f"(a) best of {args.repetitions} x 300 calls")
    print(f"  CalcInverseDynamics:  {id_ * 1e6:7.1f} us")
    for name in ("VDC update", "VDC maths", "VDC update, repair"):
        note = {
            "VDC update": " (no repair)" if not repaired else " (repair ran)",
            "VDC maths": " (ComputeTorque)",
        }
        note["VDC update, repair"] = " (large error, repair ran)" if big_repaired else " (no repair)"
        print(f"  {name + ':':21s} {best[name] * 1e6:7.1f} us = {best[name] / id_:5.1f}x{note[name]}")
    ratio = best["VDC update"] / id_
    print(f"  update / inverse dynamics: {ratio:.1f}x   target <= 10x: {'met' if ratio <= 10 else 'not met'}")

    walls = {True: np.inf, False: np.inf}
    for _ in range(3):
        for with_vdc in (True, False):
            walls[with_vdc] = min(walls[with_vdc], _Run(scenario, with_vdc, args.duration)[0])
    rtf_vdc, rtf_pd = args.duration / walls[True], args.duration / walls[False]
    print(f"(b) {args.duration:g} s simulated, best of 3 alternated runs")
    print(f"  plant + planner + VDC:   {rtf_vdc:6.1f}x real time ({walls[True]:.2f} s wall)")
    print(f"  PD-only plant + planner: {rtf_pd:6.1f}x real time ({walls[False]:.2f} s wall)")
    print(f"  VDC loop / PD-only wall time: {walls[True] / walls[False]:.2f}")
    print(f"  VDC loop {rtf_vdc:.1f}x real time   target >= 5x: {'met' if rtf_vdc >= 5 else 'not met'}")
    if not args.no_experiment:
        r = RunEtsMarseVdcOnce(scenario)
        print(
            f"  experiment (RunEtsMarseVdcOnce, passive square, {r.meta['duration']:g} s, loggers): "
            f"{r.meta['realtime_rate']:.1f}x real time; validity-limited samples "
            f"{r.meta['vdc_validity_limited']} of {round(r.meta['duration'] / scenario.vdc.time_step)}"
        )

    wall, vdc = _Run(scenario, True, args.duration, timed=True)
    print("(c) instrumented run of the VDC loop")
    print(
        f"  VDC updates: {vdc.calls} calls, {vdc.seconds / vdc.calls * 1e6:.1f} us each, "
        f"{100 * vdc.seconds / wall:.0f} % of the wall time ({wall:.2f} s); the rest is C++ "
        "(plant, planner, simulator) and pybind's dispatch"
    )


if __name__ == "__main__":
    main()
