"""The scenario of the self-paced systems against a synthetic limb (paper 000, no robot)."""

import dataclasses as dc
import typing
from pathlib import Path

from pydrake.systems.analysis import SimulatorConfig

from rehab_drake.common.config import LoadConfig
from rehab_drake.common.validation import check_in_range, check_int, check_vector
from rehab_drake.limbs.synthetic import SyntheticForceParams
from rehab_drake.models.lower_limb_pr4.exercises import KneeExtensionPathParams
from rehab_drake.systems import GateParams, RdmpParams

SCENARIO_FILE = Path(__file__).resolve().parent / "synthetic_self_paced.yaml"


@dc.dataclass(frozen=True)
class SyntheticSelfPacedScenario:
    """The synthetic run's settings; defaults are paper 000's values (section IV-C).

    Attributes:
        path: the knee-extension path (encoded in the 3UPS+RPU robot's joint space).
        rdmp: the reversible DMP (K, D, alpha_x, time step).
        gate: the z-score gate (z_lim, c1..c4, nu_0).
        force: the synthetic limb (healthy profile and impairment).
        n_basis: RDMP kernels N.
        n_demonstrations: healthy demonstrations n.
        n_components: Gaussians M.
        duration: length of the impaired run, s (> 0).
        random_seed: seed of the demonstrations and of the GMR's fit.
        l_eq: equivalent lengths of the RepresentativeForce (foot length, foot width,
            tibia length of the lab's leg model), m.
        simulator_config: the Simulator (Drake's SimulatorConfig; the diagram is discrete).
    """

    path: KneeExtensionPathParams = KneeExtensionPathParams()
    rdmp: RdmpParams = RdmpParams()
    gate: GateParams = GateParams()
    force: SyntheticForceParams = SyntheticForceParams()
    n_basis: int = 1000
    n_demonstrations: int = 5
    n_components: int = 8
    duration: float = 25.0
    random_seed: int = 0
    l_eq: typing.Tuple[float, float, float] = (0.2023, 0.10, 0.3842)
    simulator_config: SimulatorConfig = dc.field(default_factory=SimulatorConfig)

    def __post_init__(self):
        check_in_range("duration", self.duration, 0.0, 3600.0, "s", lo_open=True)
        check_int("n_demonstrations", self.n_demonstrations, 1, 50)  # as the knee's bounds
        check_int("n_components", self.n_components, 1)
        check_int("n_basis", self.n_basis, 2)
        check_int("random_seed", self.random_seed, 0, 2**32 - 1)
        check_vector("l_eq", self.l_eq, 3, 0.0, lo_open=True, unit="m")
        if abs(self.path.dt - self.rdmp.time_step) > 1e-12:
            raise ValueError(f"path.dt ({self.path.dt}) must equal rdmp.time_step ({self.rdmp.time_step})")


def LoadSyntheticSelfPacedScenario(filename=SCENARIO_FILE, data=None) -> SyntheticSelfPacedScenario:
    """The scenario: the packaged YAML (or ``filename``), then ``data`` overriding it."""
    return LoadConfig(SyntheticSelfPacedScenario, filename=filename, data=data)
