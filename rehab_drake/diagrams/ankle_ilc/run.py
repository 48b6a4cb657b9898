"""Runs paper 001's framework on the 3-PRS with the patient's foot (``RunAnkleIlc``) and the
command line's run to files (``RunAnkleIlcToFiles``)."""

import time
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from rehab_drake.common.progress import Progress
from rehab_drake.common.results import Results
from rehab_drake.diagrams.ankle_ilc.diagram import MakeAnkleIlcDiagram
from rehab_drake.diagrams.ankle_ilc.scenario import AnkleIlcScenario, LoadAnkleIlcScenario
from rehab_drake.models.ankle_3prs.kinematics import PRISMATIC_JOINTS, PlatformPoseFromPlant


def RunAnkleIlc(scenario: AnkleIlcScenario = None, meshcat=None, progress: bool = False) -> Results:
    """Runs ``scenario`` (default the packaged ``ankle_ilc.yaml``) from the robot's home pose
    until the DMP's last repetition ends (a short tail after it). Returns the logged signals
    every 10 ms (``time``; ``phase``, ``q_dmp``, ``q_c``, ``offset``, ``error_norm``,
    ``repetition``, ``force`` and ``force_error`` per degree of freedom [z, beta, gamma];
    ``pose_command`` after the workspace clamp, ``joint_command`` after the emergency stop,
    ``estop_mode``, ``button``, ``nu``; the measured ``joints`` q1, q6, q8 and ``pose``) and in
    ``meta`` the counts of every safety action and the run's speed."""
    scenario = LoadAnkleIlcScenario() if scenario is None else scenario
    built = MakeAnkleIlcDiagram(scenario, meshcat=meshcat)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    built.diagram.SetRandomContext(root, RandomGenerator(scenario.random_seed))
    limit = scenario.run_limit
    bar = Progress("ankle ILC", scenario.duration, progress)
    if meshcat is not None:
        meshcat.StartRecording(
            frames_per_second=scenario.record_fps, set_visualizations_while_recording=False
        )
    start = time.perf_counter()
    simulator.Initialize()
    dmp_context = built.dmp.GetMyContextFromRoot(root)
    finished = False
    while root.get_time() < limit - 1e-9:
        simulator.AdvanceTo(min(root.get_time() + 1.0, limit))
        if root.get_time() < scenario.duration:
            bar(root.get_time())
        if built.dmp.IsFinished(dmp_context):
            finished = True
            simulator.AdvanceTo(root.get_time() + 0.5)  # the last boundary reaches the memory
            break
    wall = time.perf_counter() - start
    if meshcat is not None:
        meshcat.StopRecording()
    bar(scenario.duration)
    r = Results()
    for name, logger in built.loggers.items():
        log = logger.FindLog(root)
        r["time"] = log.sample_times()
        if name != "plant_state":
            r[name] = log.data().T.copy()
    station = built.station
    plant, robot = station.plant, station.robot
    states = built.loggers["plant_state"].FindLog(root).data().T
    rows = [plant.GetJointByName(n, robot).position_start() for n in PRISMATIC_JOINTS]
    r["joints"] = states[:, rows]
    plant_context = plant.CreateDefaultContext()
    poses = np.empty((states.shape[0], 3))
    for k, x in enumerate(states):
        plant.SetPositions(plant_context, x[: plant.num_positions()])
        poses[k] = PlatformPoseFromPlant(plant, plant_context, robot)[0]
    r["pose"] = poses
    for name in ("repetition", "estop_mode"):
        r[name] = r[name][:, 0].astype(int)
    ilc_context = built.ilc.GetMyContextFromRoot(root)
    command_context = built.command.GetMyContextFromRoot(root)
    r.meta.update(
        finished=finished,
        simulated_s=float(root.get_time()),
        wall_s=float(wall),
        realtime_factor=float(root.get_time() / wall),
        ilc_faults=built.ilc.GetFaultCount(ilc_context),
        ilc_clips=built.ilc.GetClipCount(ilc_context),
        workspace_clamps=built.command.GetClampCount(command_context),
        rate_limits=built.command.GetRateLimitCount(command_context),
        command_faults=built.command.GetFaultCount(command_context),
        dmp_faults=built.dmp.GetFaultCount(dmp_context),
        estop_faults=built.estop.GetFaultCount(built.estop.GetMyContextFromRoot(root)),
        plant_time_step=float(plant.time_step()),
    )
    return r


def RunAnkleIlcToFiles(scenario: AnkleIlcScenario, out, record: bool = True, progress: bool = False) -> str:
    """What ``rehab-drake simulate ankle-ilc`` does: runs the scenario and writes
    ``out/ankle_ilc/``: ``results.npz``, the figures and, when ``record``, the meshcat
    recording. Returns the one-screen summary."""
    from rehab_drake.common.visualization import MakeMeshcat, SaveRecording
    from rehab_drake.diagrams.ankle_ilc.figures import WriteAnkleIlcFigures
    from rehab_drake.diagrams.ankle_ilc.metrics import FormatAnkleIlcSummary, MeasureAnkleIlc

    out = Path(out) / "ankle_ilc"
    meshcat = MakeMeshcat() if record else None
    r = RunAnkleIlc(scenario, meshcat=meshcat, progress=progress)
    metrics = MeasureAnkleIlc(r, scenario)
    files = [r.save(out / "results.npz")]
    files += WriteAnkleIlcFigures(r, scenario, metrics, out)
    if meshcat is not None:
        files.append(SaveRecording(meshcat, out / "recording.html"))
    return FormatAnkleIlcSummary(r, metrics, files)
