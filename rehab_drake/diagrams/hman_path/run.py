"""Runs paper 003's path control on the H-MAN: one run (``RunHmanPath``); the experiment's
``run`` (``RunHmanPathExperiment``, ``experiment.py``) runs it or the multiple-trial study."""

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from rehab_drake.common.results import Results
from rehab_drake.common.simulation import SimulateTo
from rehab_drake.diagrams.hman_path.diagram import MakeHmanPathDiagram
from rehab_drake.diagrams.hman_path.scenario import HmanPathScenario, LoadHmanPathScenario


def RunHmanPath(
    scenario: HmanPathScenario = None,
    *,
    meshcat=None,
    progress: bool = False,
    emergency_button_time=None,
    reset_time=None,
) -> Results:
    """Runs ``scenario`` (default the packaged ``hman_path.yaml``) from the handle at rest at
    the circle's start for ``scenario.cycles`` cycles of the robot's circle. Returns the
    signals every ``log_period`` (``time``; ``X``, ``Xdot``, ``X_d`` [X_d, Xdot_d] (4),
    ``X_od``, ``rotation``, ``e`` (the controller's error against X_d), ``e_path`` (against
    the circle), ``contouring_error``, ``f_h`` (the arm's true force), ``f_d``, ``u``, ``u1``,
    ``K``, ``D``; with the learner ``offset``, ``force_error``, ``cycle_rms``, ``learning``;
    with the supervisor ``X_ref`` [X_r, V_r] (the reference the controller tracked: X_d but
    on a stop) and ``safety`` (its ``status``, SafetySupervisor.STATUS_FIELDS first); with
    faults ``f_h_sensed``, the force as measured), ``f_ht`` the human's tangential force
    m . f_h, ``cycle`` the robot's cycle (from the time), ``command_lower`` and
    ``command_upper`` (the workspace the reference must stay in), and in ``meta`` the counts
    of the safety actions (``learner_faults`` counts the samples the learner rejected, the
    ones withheld from it during a stop among them; with the supervisor ``safety_stops``,
    ``safety_blocked``, ``safety_resets``) and the run's speed. ``emergency_button_time``
    and ``reset_time`` (s) as MakeHmanPathDiagram takes them.

    Interrupted (an exception in a system, KeyboardInterrupt, ``Terminated``), the exception
    leaves with ``partial_results``, the signals logged so far (``meta["incomplete"]``,
    ``meta["error"]``)."""
    scenario = LoadHmanPathScenario() if scenario is None else scenario
    built = MakeHmanPathDiagram(scenario, meshcat, emergency_button_time, reset_time)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    built.diagram.SetRandomContext(root, RandomGenerator(scenario.random_seed))
    end = scenario.duration
    try:
        wall = SimulateTo(
            simulator,
            end,
            f"H-MAN path {scenario.mode} {scenario.controller}",
            progress,
            meshcat,
            scenario.record_fps,
        )
        # collected inside the try: an interrupt now still leaves with the partial results
        r = _Results(built, root, scenario)
        r.meta.update(wall_s=float(wall), realtime_factor=float(root.get_time() / wall))
        return r
    except BaseException as e:
        partial = _Results(built, root, scenario)
        partial.meta.update(incomplete=True, error=f"{type(e).__name__}: {e}"[:500], wall_s=float("nan"))
        e.partial_results = partial
        raise


def _Results(built, root, scenario: HmanPathScenario) -> Results:
    """The logged signals and the counts of a run (see ``RunHmanPath``)."""
    times, logs = built.log.Read(root)
    r = Results(dict(time=times, **logs))
    R = r["rotation"]
    r["f_ht"] = R[:, 0] * r["f_h"][:, 0] + R[:, 1] * r["f_h"][:, 1]
    r["cycle"] = np.minimum(np.floor(r["time"] / scenario.period + 1e-9), scenario.cycles - 1).astype(int)
    controller = built.controller.GetMyContextFromRoot(root)
    meta = dict(
        mode=scenario.mode,
        controller=scenario.controller,
        desired_force=float(scenario.desired_force),
        period=float(scenario.period),
        simulated_s=float(root.get_time()),
        controller_faults=built.controller.GetFaultCount(controller),
        gain_limits=built.controller.GetLimitCount(controller),
        learner_faults=0,
        learner_clips=0,
        learner_stops=0,
    )
    if built.learner is not None:
        learner = built.learner.GetMyContextFromRoot(root)
        meta.update(
            learner_faults=built.learner.GetFaultCount(learner),
            learner_clips=built.learner.GetClipCount(learner),
            learner_stops=built.learner.GetStopCount(learner),
            learner_stop_message=built.learner.GetStopMessage(learner),
        )
    plant, robot = built.station.plant, built.station.robot
    lower, upper = built.workspace
    r["command_lower"], r["command_upper"] = np.asarray(lower), np.asarray(upper)
    meta.update(
        logged_samples=int(len(times)),
        duration=float(scenario.duration),
        safety_enabled=bool(scenario.safety.enabled),
        force_limit_N=float(scenario.safety.limit),
        effort_limit_N=float(
            max(plant.get_joint_actuator(a).effort_limit() for a in plant.GetJointActuatorIndices(robot))
        ),
    )
    if built.supervisor is not None:
        supervisor = built.supervisor.GetMyContextFromRoot(root)
        meta.update(
            safety_stops=built.supervisor.GetStopCount(supervisor),
            safety_blocked=built.supervisor.GetBlockedCount(supervisor),
            safety_resets=built.supervisor.GetResetCount(supervisor),
        )
    r.meta.update(meta)
    return r
