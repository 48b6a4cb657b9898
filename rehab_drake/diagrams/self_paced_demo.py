"""The self-paced systems of paper 000 without a robot: RDMP + GMR gate + a synthetic limb.

Stage 1 draws healthy force demonstrations from a synthetic limb along the nominal phase,
stage 2 fits the GMR, stage 3 closes the loop ReversibleDmp -> SyntheticLimbForce ->
GmrZScoreGate -> ReversibleDmp with an impaired limb, whose resistance beyond its range
pushes the force out of the band and turns the exercise back, again and again.
"""

import copy
import dataclasses as dc
import typing

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from rehab_drake.analysis.results import Results
from rehab_drake.config import LoadConfig
from rehab_drake.exercises import KneeExtensionPath, KneeExtensionPathParams
from rehab_drake.learning import fit_gmr, fit_rdmp
from rehab_drake.limbs.synthetic import SyntheticForceParams, SyntheticLimbForce
from rehab_drake.models.kinematics.lower_limb_pr4 import LowerLimbPr4Kinematics
from rehab_drake.systems import (
    GateParams,
    GmrZScoreGate,
    RdmpParams,
    RepresentativeForce,
    ReversibleDmp,
)


@dc.dataclass(frozen=True)
class SelfPacedDemoScenario:
    """The demo's settings; defaults are paper 000's values (section IV-C).

    Attributes:
        path: the knee-extension path (encoded in the 3UPS+RPU robot's joint space).
        rdmp: the reversible DMP (K, D, alpha_x, time step).
        gate: the z-score gate (z_lim, c1..c4, nu_0).
        force: the synthetic limb (healthy profile and impairment).
        n_basis: RDMP kernels N.
        n_demonstrations: healthy demonstrations n.
        n_components: Gaussians M.
        duration: length of the impaired run, s (> 0).
        seed: seed of the demonstrations.
        l_eq: equivalent lengths of the RepresentativeForce (foot length, foot width,
            tibia length of the lab's leg model), m.
    """

    path: KneeExtensionPathParams = KneeExtensionPathParams()
    rdmp: RdmpParams = RdmpParams()
    gate: GateParams = GateParams()
    force: SyntheticForceParams = SyntheticForceParams()
    n_basis: int = 1000
    n_demonstrations: int = 5
    n_components: int = 8
    duration: float = 25.0
    seed: int = 0
    l_eq: typing.Tuple[float, float, float] = (0.2023, 0.10, 0.3842)

    def __post_init__(self):
        if not self.duration > 0:
            raise ValueError(f"duration must be > 0 s, got {self.duration}")
        if not self.n_demonstrations >= 1:
            raise ValueError(f"n_demonstrations must be >= 1, got {self.n_demonstrations}")
        if abs(self.path.dt - self.rdmp.time_step) > 1e-12:
            raise ValueError(f"path.dt ({self.path.dt}) must equal rdmp.time_step ({self.rdmp.time_step})")


def LoadSelfPacedDemoScenario(filename=None, data=None) -> SelfPacedDemoScenario:
    """The scenario from a YAML file and/or string (file first); defaults elsewhere."""
    return LoadConfig(SelfPacedDemoScenario, filename=filename, data=data)


def FitSelfPacedModels(scenario: SelfPacedDemoScenario):
    """Stages 1-2: the RDMP of the joint path, the healthy demonstrations and their GMR.

    Returns (rdmp_model, gmr, demo) with demo = dict(time, phase, force (n, T)).
    """
    t, pose = KneeExtensionPath(scenario.path)
    q = LowerLimbPr4Kinematics().inverse(pose)
    rdmp_model = fit_rdmp(q, scenario.path.dt, n_basis=scenario.n_basis, alpha_x=scenario.rdmp.alpha_x)
    tau = rdmp_model.duration if scenario.rdmp.tau is None else scenario.rdmp.tau
    phase = np.exp(-scenario.rdmp.alpha_x * t / tau)
    force = scenario.force.demonstrations(phase, scenario.n_demonstrations, scenario.seed)
    gmr = fit_gmr(
        np.tile(phase, scenario.n_demonstrations),
        force.ravel(),
        n_components=scenario.n_components,
        random_state=scenario.seed,
    )
    return rdmp_model, gmr, dict(time=t, phase=phase, force=force)


def MakeSelfPacedDemoDiagram(scenario: SelfPacedDemoScenario, rdmp_model, gmr):
    """Wires ReversibleDmp -> SyntheticLimbForce -> RepresentativeForce -> GmrZScoreGate
    -> ReversibleDmp.

    Returns (diagram, loggers) with loggers a dict of VectorLogSink by signal name.
    """
    scenario = copy.deepcopy(scenario)
    b = DiagramBuilder()
    dmp = b.AddNamedSystem("rdmp", ReversibleDmp(rdmp_model, scenario.rdmp))
    limb = b.AddNamedSystem("limb", SyntheticLimbForce(scenario.force))
    force = b.AddNamedSystem("representative_force", RepresentativeForce(*scenario.l_eq))
    gate = b.AddNamedSystem("gate", GmrZScoreGate(gmr, scenario.gate))
    b.Connect(dmp.GetOutputPort("phase"), limb.GetInputPort("phase"))
    b.Connect(dmp.GetOutputPort("phase"), gate.GetInputPort("phase"))
    b.Connect(limb.GetOutputPort("wrench"), force.GetInputPort("wrench"))
    b.Connect(force.GetOutputPort("force"), gate.GetInputPort("force"))
    b.Connect(gate.GetOutputPort("relative_velocity"), dmp.GetInputPort("relative_velocity"))
    period = scenario.rdmp.time_step
    loggers = {}
    for name, port in (
        ("phase", dmp.GetOutputPort("phase")),
        ("q_ref", dmp.GetOutputPort("position")),
        ("force", force.GetOutputPort("force")),
        ("nu", gate.GetOutputPort("relative_velocity")),
        ("z", gate.GetOutputPort("z_score")),
        ("expected_force", gate.GetOutputPort("expected_force")),
    ):
        loggers[name] = b.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), period))
        b.Connect(port, loggers[name].get_input_port())
    return b.Build(), loggers


def RunSelfPacedDemo(scenario: SelfPacedDemoScenario = SelfPacedDemoScenario()):
    """Runs the three stages; returns (results, gmr) with every logged signal in results."""
    rdmp_model, gmr, demo = FitSelfPacedModels(scenario)
    diagram, loggers = MakeSelfPacedDemoDiagram(scenario, rdmp_model, gmr)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(scenario.duration)
    ctx = simulator.get_context()
    results = Results(meta=dict(z_lim=scenario.gate.z_lim, duration=scenario.duration, x_f=rdmp_model.xf))
    results["demo_time"] = demo["time"]
    results["demo_phase"] = demo["phase"]
    results["demo_force"] = demo["force"]
    for name, logger in loggers.items():
        log = logger.FindLog(ctx)
        results["time"] = log.sample_times()
        data = log.data()
        results[name] = data[0] if data.shape[0] == 1 else data.T
    results["mu"] = results["expected_force"][:, 0]
    results["sigma"] = results["expected_force"][:, 1]
    return results, gmr
