"""The closed loop of the self-paced systems against a synthetic limb, and its offline fits."""

import copy

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from rehab_drake.diagrams.synthetic_self_paced.scenario import SyntheticSelfPacedScenario
from rehab_drake.learning import fit_gmr, fit_rdmp
from rehab_drake.limbs.synthetic import SyntheticLimbForce
from rehab_drake.models.lower_limb_pr4.exercises import KneeExtensionPath
from rehab_drake.models.lower_limb_pr4.kinematics import LowerLimbPr4Kinematics
from rehab_drake.systems import (
    CanonicalSystem,
    GmrZScoreGate,
    RepresentativeForce,
    ReversibleDmp,
)


def FitSyntheticSelfPacedModels(scenario: SyntheticSelfPacedScenario):
    """Stages 1-2: the RDMP of the joint path, the healthy demonstrations and their GMR.

    Returns (rdmp_model, gmr, demo) with demo = dict(time, phase, force (n, T)).
    """
    t, pose = KneeExtensionPath(scenario.path)
    q = LowerLimbPr4Kinematics().inverse(pose)
    rdmp_model = fit_rdmp(q, scenario.path.dt, n_basis=scenario.n_basis, alpha_x=scenario.rdmp.alpha_x)
    tau = rdmp_model.duration if scenario.rdmp.tau is None else scenario.rdmp.tau
    phase = CanonicalSystem.Nominal(scenario.rdmp.alpha_x).phase_at(t, tau)
    force = scenario.force.demonstrations(phase, scenario.n_demonstrations, scenario.random_seed)
    gmr = fit_gmr(
        np.tile(phase, scenario.n_demonstrations),
        force.ravel(),
        n_components=scenario.n_components,
        random_state=scenario.random_seed,
    )
    return rdmp_model, gmr, dict(time=t, phase=phase, force=force)


def MakeSyntheticSelfPacedDiagram(scenario: SyntheticSelfPacedScenario, rdmp_model, gmr):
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
