"""The self-paced knee extension of paper 000 on the 3UPS+RPU robot, end to end.

Section IV-B, Fig. 2: stage 1 runs the passive exercise n times with the healthy leg (the
gate bypassed, nu = 1), logging the phase and the representative force; stage 2 fits the
GMR of the force over the phase; stage 3 runs the impaired leg with the gate closing the
loop, so the leg's own resistance drives the trajectory back and forth. A sixth healthy run
through the gate checks that a healthy leg never triggers a reversal.

    plant (robot + leg) -> ForceTorqueSensor -> RepresentativeForce -> GmrZScoreGate
        -> ReversibleDmp -> joint PID (plant PD + JointPidIntegral) -> plant
"""

import copy
import dataclasses as dc
import math
import sys
import time
import typing
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from rehab_drake.analysis.results import Results
from rehab_drake.config import LoadConfig
from rehab_drake.diagrams.showcase_lower_limb_pr4 import AddLowerLimbPr4Station
from rehab_drake.exercises import KneeExtensionPath, KneeExtensionPathParams
from rehab_drake.learning import fit_gmr, fit_rdmp
from rehab_drake.limbs.leg import LegParams, SetLegStaticPosture
from rehab_drake.models.kinematics.lower_limb_pr4 import (
    LoopClosureBodies,
    LoopClosureGapsFromPoses,
    LowerLimbPr4Kinematics,
    PoseFromTransform,
)
from rehab_drake.systems import (
    ForceTorqueSensorParams,
    GateParams,
    GmrZScoreGate,
    RdmpParams,
    RepresentativeForce,
    ReversibleDmp,
)
from rehab_drake.systems.force_sensing import RepresentativeForceOf
from rehab_drake.systems.joint_control import AddJointPid, JointPidParams

SCENARIO_FILE = Path(__file__).resolve().parents[1] / "scenarios" / "knee_self_paced.yaml"

#: The force/torque sensor's noise of the lab's set-up, in SpatialForce order
#: [Mx, My, Mz, Fx, Fy, Fz] (shared/reference/lower_limb_pr4_facts.md).
SENSOR_NOISE_STD = [0.03, 0.03, 0.03, 0.5, 0.0675, 0.9]


@dc.dataclass(frozen=True)
class KneeSelfPacedScenario:
    """The knee-extension experiment of paper 000; defaults are section IV-C's values.

    Attributes:
        path: the knee-extension path in platform coordinates (21.51 s, T_s = 10 ms).
        rdmp: K = 1, D = 2, alpha_x = 2, T_s = 10 ms.
        n_basis: RDMP kernels N = 1000.
        gate: z_lim = 5, c1..c4 = 0.05, 0.01, 0.005, 0.001, nu_0 = 1, and the one-sided
            rule (z > z_lim) of the paper's authors' code. The rule as printed (|z| >= z_lim)
            is unsafe on a robot: when the force falls far below the band (the leg lets go,
            the strap slackens), -c2 (z - z_lim) is a large positive step and eq. 21 drives
            the exercise from full backward to full forward in about 0.1 s.
        n_demonstrations: healthy demonstrations n = 5 (stage 1).
        n_components: Gaussians M = 8 (stage 2).
        leg: the patient (seed 7, tone variation) and the impairment (knee range limit 62
            deg, strap stiffness 300 N m/rad: the force leaves the band with a peak z near
            13, the paper's about 15); stage 1 uses it healthy with each trial's tone, stage 3
            impaired with the patient's mean tone (the impairment is the only difference).
            l_eq (foot length, foot width, tibia length) comes from it.
        sensor: the force/torque sensor (start-up tare, the lab's noise).
        pid: the joint PID of the robot. The lab's gains (JointPidParams' defaults) let the
            modelled robot sag 20 mm under the leg at the start (kp = 27 kN/m on the UPS
            limbs: the real drives' friction and gearing hold what this model's ideal
            prismatic joints do not); the defaults here are stiffer (kp = 1 MN/m, kd =
            20 kN s/m, ki = 1 MN/(m s): a 1 s integral time), so the platform tracks within
            0.4 mm, as Fig. 5 shows the real robot doing.
        plant_time_step: the discrete plant's step, s. 10 ms (one step per control
            sample): loop gap below 4e-6 m with the impaired leg; measured here 31x real
            time for the whole experiment with its fits and post-processing, 36x for the
            simulations alone (5 ms: 1e-6 m, 20x; benchmarks/bench_knee_self_paced.py).
        discrete_contact_approximation: the plant's discrete solver: "sap", "similar" or
            "lagged" (all SAP-based: they take the closed chains' constraints and make the
            PD implicit; the model has no contact, so they give the same motion, "similar"
            10 % faster).
        stage3_duration: length of the impaired run, s (the paper leaves the end to the
            physiotherapist).
        healthy_check: run a sixth healthy trial through the gate (it must never reverse).
        knee_margin_deg: how far the impaired knee may be pushed past its range limit, deg.
            Once the force leaves the band, nu reaches 0 within about 0.3 s (eq. 21 with
            z well above z_lim); near the limit the knee extends at most 4 deg/s at the
            nominal speed (measured), so the robot carries it at most 1.2 deg further, and
            the strap's and the boot's compliance add less than another degree: 2.5 deg.
        record_fps: frames per second of the meshcat recording.
    """

    path: KneeExtensionPathParams = KneeExtensionPathParams()
    rdmp: RdmpParams = RdmpParams()
    n_basis: int = 1000
    gate: GateParams = GateParams(one_sided=True)
    n_demonstrations: int = 5
    n_components: int = 8
    leg: LegParams = LegParams(patient_seed=7, impairment_stiffness=300.0)
    sensor: ForceTorqueSensorParams = ForceTorqueSensorParams(
        tare=True, tare_samples=10, tare_start=0.0, noise_std=tuple(SENSOR_NOISE_STD)
    )
    pid: JointPidParams = JointPidParams(kp=[1.0e6] * 4, kd=[2.0e4] * 4, ki=[1.0e6] * 4, integral_limit=300.0)
    plant_time_step: float = 0.01
    discrete_contact_approximation: str = "similar"
    stage3_duration: float = 60.0
    healthy_check: bool = True
    knee_margin_deg: float = 2.5
    record_fps: float = 30.0

    def __post_init__(self):
        if not (math.isfinite(self.plant_time_step) and 0 < self.plant_time_step <= 0.01):
            raise ValueError(f"plant_time_step must be in (0, 0.01] s, got {self.plant_time_step}")
        ratio = self.rdmp.time_step / self.plant_time_step
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"rdmp.time_step ({self.rdmp.time_step}) must be a multiple of plant_time_step "
                f"({self.plant_time_step})"
            )
        if abs(self.path.dt - self.rdmp.time_step) > 1e-12:
            raise ValueError(f"path.dt ({self.path.dt}) must equal rdmp.time_step")
        for name in ("gate", "sensor", "pid"):
            if abs(getattr(self, name).time_step - self.rdmp.time_step) > 1e-12:
                raise ValueError(f"{name}.time_step must equal rdmp.time_step ({self.rdmp.time_step})")
        if self.discrete_contact_approximation not in ("sap", "similar", "lagged"):
            raise ValueError(
                "discrete_contact_approximation must be 'sap', 'similar' or 'lagged', got "
                f"{self.discrete_contact_approximation!r}"
            )
        if not self.n_demonstrations >= 2:
            raise ValueError(f"n_demonstrations must be >= 2, got {self.n_demonstrations}")
        if not self.n_components >= 1:
            raise ValueError(f"n_components must be >= 1, got {self.n_components}")
        samples = int(round(self.path.duration / self.path.dt)) + 1
        if not 2 <= self.n_basis <= samples:
            raise ValueError(f"n_basis must be in [2, {samples}] (the path's samples), got {self.n_basis}")
        if not (math.isfinite(self.stage3_duration) and 0 < self.stage3_duration <= 3600):
            raise ValueError(f"stage3_duration must be in (0, 3600] s, got {self.stage3_duration}")
        if not (math.isfinite(self.knee_margin_deg) and 0 <= self.knee_margin_deg <= 90):
            raise ValueError(f"knee_margin_deg must be in [0, 90] deg, got {self.knee_margin_deg}")
        if not (math.isfinite(self.record_fps) and 0 < self.record_fps <= 120):
            raise ValueError(f"record_fps must be in (0, 120] frames/s, got {self.record_fps}")


def LoadKneeSelfPacedScenario(filename=SCENARIO_FILE, data=None) -> KneeSelfPacedScenario:
    """The scenario: the packaged YAML (or ``filename``), then ``data`` overriding it."""
    return LoadConfig(KneeSelfPacedScenario, filename=filename, data=data)


@dc.dataclass
class KneeSelfPacedDiagram:
    """What ``MakeKneeSelfPacedDiagram`` built: the diagram, its parts and its loggers."""

    diagram: object
    station: object
    dmp: ReversibleDmp
    gate: typing.Optional[GmrZScoreGate]
    loggers: dict


def MakeKneeSelfPacedDiagram(
    scenario: KneeSelfPacedScenario,
    stage: str,
    rdmp_model,
    gmr=None,
    impaired: typing.Optional[bool] = None,
    meshcat=None,
):
    """Builds one stage's diagram.

    Args:
        scenario: the experiment (copied, never changed).
        stage: "demonstration" (stage 1: nu = 1, the gate bypassed) or "reproduction"
            (stage 3: the GMR gate closes the loop; needs ``gmr``).
        rdmp_model: the RDMP of the joint path (``FitKneeRdmp``).
        gmr: the fitted force model (stage 2), for "reproduction".
        impaired: the leg's impairment; default healthy for stage 1, impaired for stage 3.
        meshcat: a Meshcat to visualise the robot, the leg and the force arrow in.
    """
    if stage not in ("demonstration", "reproduction"):
        raise ValueError(f"stage must be 'demonstration' or 'reproduction', got {stage!r}")
    if stage == "reproduction" and gmr is None:
        raise ValueError("the reproduction stage needs the fitted gmr (stage 2)")
    scenario = copy.deepcopy(scenario)
    impaired = (stage == "reproduction") if impaired is None else bool(impaired)
    leg_params = dc.replace(scenario.leg, impaired=impaired)
    b = DiagramBuilder()
    station = AddLowerLimbPr4Station(
        b,
        time_step=scenario.plant_time_step,
        leg_params=leg_params,
        sensor_params=scenario.sensor,
        discrete_contact_approximation=scenario.discrete_contact_approximation,
    )
    plant = station.plant
    dmp = b.AddNamedSystem("rdmp", ReversibleDmp(rdmp_model, scenario.rdmp))
    AddJointPid(
        b, plant, station.robot, dmp.GetOutputPort("position"), dmp.GetOutputPort("velocity"), scenario.pid
    )
    force = b.AddNamedSystem("representative_force", RepresentativeForce(*leg_params.l_eq))
    b.Connect(station.sensor.GetOutputPort("wrench"), force.GetInputPort("wrench"))
    gate = None
    if stage == "reproduction":
        gate = b.AddNamedSystem("gate", GmrZScoreGate(gmr, scenario.gate))
        b.Connect(dmp.GetOutputPort("phase"), gate.GetInputPort("phase"))
        b.Connect(force.GetOutputPort("force"), gate.GetInputPort("force"))
        nu = gate.GetOutputPort("relative_velocity")
    else:
        nu = b.AddNamedSystem("nominal_velocity", ConstantVectorSource([1.0])).get_output_port()
    b.Connect(nu, dmp.GetInputPort("relative_velocity"))
    period = scenario.rdmp.time_step
    ports = {
        "phase": dmp.GetOutputPort("phase"),
        "q_ref": dmp.GetOutputPort("position"),
        "nu": nu,
        "wrench": station.sensor.GetOutputPort("wrench"),
        "plant_state": plant.get_state_output_port(),
    }
    if gate is not None:
        ports["z"] = gate.GetOutputPort("z_score")
        ports["expected_force"] = gate.GetOutputPort("expected_force")
        ports["gate_faults"] = gate.GetOutputPort("fault_count")
    loggers = {}
    for name, port in ports.items():
        loggers[name] = b.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), period))
        b.Connect(port, loggers[name].get_input_port())
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role

        from rehab_drake.diagrams.recording import ForceArrow, SetCamera

        MeshcatVisualizer.AddToBuilder(
            b,
            station.scene_graph,
            meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1 / scenario.record_fps),
        )
        arrow = b.AddNamedSystem(
            "force_arrow",
            ForceArrow(
                meshcat,
                plant,
                plant.GetJointByName("ft_sensor_weld", station.robot),
                plant.GetFrameByName("boot_strap", station.robot),
                publish_period=1 / scenario.record_fps,
                offset_W=(0.0, -0.12, 0.0),
            ),
        )
        b.Connect(station.sensor.GetOutputPort("wrench"), arrow.GetInputPort("wrench"))
        b.Connect(plant.get_body_poses_output_port(), arrow.GetInputPort("body_poses"))
        SetCamera(meshcat, [-0.05, -1.15, 1.2], [-0.2, 0.0, 0.85])
    return KneeSelfPacedDiagram(b.Build(), station, dmp, gate, loggers)


def FitKneeRdmp(scenario: KneeSelfPacedScenario, kinematics):
    """The joint path q_d = IK(p_d) (section IV-B) and its RDMP. Returns (t, pose, q, model)."""
    t, pose = KneeExtensionPath(scenario.path)
    q = kinematics.inverse(pose)
    model = fit_rdmp(q, scenario.path.dt, n_basis=scenario.n_basis, alpha_x=scenario.rdmp.alpha_x)
    return t, pose, q, model


class _Progress:
    """Progress over simulated time on stderr: a bar redrawn in place on a terminal, one
    line per finished stage otherwise (logs)."""

    def __init__(self, label: str, duration: float, enabled: bool):
        self.label, self.duration, self.enabled = label, duration, enabled
        self.tty = enabled and sys.stderr.isatty()

    def __call__(self, t: float):
        if not self.enabled:
            return
        frac = min(t / self.duration, 1.0)
        if self.tty:
            bar = "#" * int(30 * frac)
            sys.stderr.write(f"\r  {self.label:<28s} [{bar:<30s}] {t:6.1f}/{self.duration:.1f} s")
            if frac >= 1.0:
                sys.stderr.write("\n")
        elif frac >= 1.0:
            sys.stderr.write(f"  {self.label:<28s} done: {self.duration:.1f} s simulated\n")
        sys.stderr.flush()


#: Noise-table samples between two trials' noise (more than a trial's 100 Hz samples).
_NOISE_SAMPLES_PER_TRIAL = 8192


def _simulate(built: KneeSelfPacedDiagram, duration, tone, trial, progress, meshcat=None, fps=30.0):
    """Runs trial number ``trial`` from the leg's static posture under ``tone``, with that
    trial's own sensor noise. Returns (logs, wall s, counts): ``logs`` maps each logger's name
    to its samples, shape (T, size), and "time" to (T,); ``counts`` the RDMP's saturated
    and non-finite relative velocities."""
    simulator = Simulator(built.diagram)
    root = simulator.get_mutable_context()
    station = built.station
    station.sensor.SetNoiseStart(
        station.sensor.GetMyMutableContextFromRoot(root), trial * _NOISE_SAMPLES_PER_TRIAL
    )
    station.SetLegTone(root, tone)
    plant_context = station.plant.GetMyMutableContextFromRoot(root)
    SetLegStaticPosture(station.plant, plant_context, station.leg, tone)
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    start = time.perf_counter()
    simulator.Initialize()
    chunk = 1.0
    t = 0.0
    while t < duration - 1e-9:
        t = min(t + chunk, duration)
        simulator.AdvanceTo(t)
        progress(t)
    wall = time.perf_counter() - start
    if meshcat is not None:
        meshcat.StopRecording()
    logs = {}
    for name, logger in built.loggers.items():
        log = logger.FindLog(root)
        logs["time"] = log.sample_times()
        logs[name] = log.data().T.copy()
    # the force scalar of every logged wrench, as RepresentativeForce computes it for the gate
    # (computed here rather than logged: one Python callback less per control step)
    logs["force"] = RepresentativeForceOf(logs["wrench"], station.leg.params.l_eq)[:, None]
    dmp_context = built.dmp.GetMyContextFromRoot(root)
    counts = dict(
        nu_saturations=built.dmp.saturation_count(dmp_context),
        nu_faults=built.dmp.fault_count(dmp_context),
    )
    return logs, wall, counts


def _robot_signals(station, plant_states):
    """Platform pose, loop-closure gap and leg angles from the logged plant states."""
    plant, robot = station.plant, station.robot
    context = plant.CreateDefaultContext()
    nq = plant.num_positions()
    X_WP = np.empty((len(plant_states), 4, 4))
    p_WRods = np.empty((len(plant_states), 3, 3))
    for k, x in enumerate(plant_states):
        plant.SetPositions(context, x[:nq])
        X_WP[k], p_WRods[k] = LoopClosureBodies(plant, context, robot)
    legs = plant_states[:, [j.position_start() for j in station.leg.joints]]
    gaps = LoopClosureGapsFromPoses(X_WP, p_WRods).max(axis=-1)
    return PoseFromTransform(X_WP), gaps, legs


def RunKneeSelfPaced(scenario: KneeSelfPacedScenario = None, meshcat=None, progress: bool = False):
    """Runs stages 1-3 (and the healthy check); returns (results, gmr, rdmp_model).

    ``results`` (a Results; ``results.save(path)`` writes the .npz) holds every logged
    signal: ``demo_*`` arrays of shape (n, T, ...) for stage 1, ``check_*`` for the healthy
    run through the gate, and the stage-3 signals without prefix; ``meta`` holds the stage
    wall times and the safety counts. With ``meshcat``, stage 3 is recorded (call
    ``SaveRecording`` after).
    """
    scenario = LoadKneeSelfPacedScenario() if scenario is None else scenario
    start = time.perf_counter()
    kinematics = LowerLimbPr4Kinematics()
    t_path, pose_path, q_path, rdmp_model = FitKneeRdmp(scenario, kinematics)
    r = Results()
    r.meta["wall_fit_rdmp"] = time.perf_counter() - start
    counts = dict(nu_saturations=0, nu_faults=0)

    def run(built, duration, tone, trial, label, **kwargs):
        logs, wall, c = _simulate(
            built, duration, tone, trial, _Progress(label, duration, progress), **kwargs
        )
        for key, value in c.items():
            counts[key] += value
        return logs, wall

    # -- stage 1: demonstrations with the healthy leg, nu = 1 ------------------------------
    built = MakeKneeSelfPacedDiagram(scenario, "demonstration", rdmp_model)
    duration = t_path[-1]
    demos, wall1 = [], 0.0
    for k in range(scenario.n_demonstrations):
        logs, wall = run(built, duration, scenario.leg.trial_tone(k), k, f"stage 1: demonstration {k + 1}")
        wall1 += wall
        demos.append(logs)
    T = min(len(d["time"]) for d in demos)
    r["demo_time"] = demos[0]["time"][:T]
    r["demo_phase"] = np.array([d["phase"][:T, 0] for d in demos])
    r["demo_force"] = np.array([d["force"][:T, 0] for d in demos])
    r["demo_wrench"] = np.array([d["wrench"][:T] for d in demos])
    r["demo_q_ref"] = np.array([d["q_ref"][:T] for d in demos])
    pose0, gap0, leg0 = zip(
        *(_robot_signals(built.station, d["plant_state"][:T]) for d in demos), strict=True
    )
    r["demo_pose"], r["demo_gap"], r["demo_leg"] = np.array(pose0), np.array(gap0), np.array(leg0)
    r["path_time"], r["path_pose"], r["path_q"] = t_path, pose_path, q_path
    # -- stage 2: GMR of the force over the phase ------------------------------------------
    start = time.perf_counter()
    gmr = fit_gmr(
        r["demo_phase"],
        r["demo_force"],
        n_components=scenario.n_components,
        random_state=scenario.leg.patient_seed,
    )
    r.meta.update(wall_stage1=wall1, wall_stage2=time.perf_counter() - start)
    # -- healthy check: a sixth healthy trial through the gate -----------------------------
    trial = scenario.n_demonstrations
    if scenario.healthy_check:
        built = MakeKneeSelfPacedDiagram(scenario, "reproduction", rdmp_model, gmr, impaired=False)
        logs, r.meta["wall_check"] = run(
            built, duration, scenario.leg.trial_tone(trial), trial, "healthy check through gate"
        )
        r["check_time"] = logs["time"]
        for key in ("phase", "nu", "z", "force", "gate_faults"):
            r[f"check_{key}"] = logs[key][:, 0]
        r["check_gap"] = _robot_signals(built.station, logs["plant_state"])[1]
    # -- stage 3: the impaired leg drives the exercise -------------------------------------
    built = MakeKneeSelfPacedDiagram(
        scenario, "reproduction", rdmp_model, gmr, impaired=True, meshcat=meshcat
    )
    tone = dc.replace(scenario.leg, impaired=True).trial_tone()
    logs, r.meta["wall_stage3"] = run(
        built,
        scenario.stage3_duration,
        tone,
        trial + 1,
        "stage 3: impaired leg",
        meshcat=meshcat,
        fps=scenario.record_fps,
    )
    start = time.perf_counter()
    r["time"] = logs["time"]
    for key in ("phase", "nu", "z", "force", "gate_faults"):
        r[key] = logs[key][:, 0]
    r["mu"], r["sigma"] = logs["expected_force"][:, 0], logs["expected_force"][:, 1]
    r["wrench"], r["q_ref"] = logs["wrench"], logs["q_ref"]
    r["pose"], r["gap"], r["leg"] = _robot_signals(built.station, logs["plant_state"])
    r["pose_ref"] = kinematics.forward(logs["q_ref"], pose_guess=r["pose"])
    r["plant_q"] = logs["plant_state"][:, : built.station.plant.num_positions()]
    r.meta["wall_post"] = time.perf_counter() - start
    r.meta.update(counts)
    r.meta.update(
        z_lim=scenario.gate.z_lim,
        one_sided=scenario.gate.one_sided,
        knee_limit_deg=scenario.leg.knee_rom_limit_deg,
        knee_margin_deg=scenario.knee_margin_deg,
        x_f=rdmp_model.xf,
        stage3_duration=scenario.stage3_duration,
        demo_duration=float(duration),
        alpha_x=rdmp_model.alpha_x,
        tau=rdmp_model.duration,
    )
    return r, gmr, rdmp_model
