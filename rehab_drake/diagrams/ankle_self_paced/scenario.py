"""The scenario of paper 000's self-paced gate on the 3-PRS ankle robot (across papers): its
settings and their YAML file ``ankle_self_paced.yaml`` beside this module."""

import dataclasses as dc
import typing
from pathlib import Path

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from rehab_drake.common.config import LoadConfig
from rehab_drake.common.validation import check_in_range, check_int, check_plant_config
from rehab_drake.limbs.foot import FootParams
from rehab_drake.systems import Ankle3PrsJointControlParams, ForceTorqueSensorParams, GateParams, RdmpParams

SCENARIO_FILE = Path(__file__).resolve().parent / "ankle_self_paced.yaml"


@dc.dataclass(frozen=True)
class AnkleSelfPacedScenario:
    """Paper 000's three stages (section IV-B) on the 3-PRS with the foot of paper 001.

    Attributes:
        amplitude: the passive exercise, ``RepetitionPoses``' amplitudes (z m, beta rad,
            gamma rad): by default dorsiflexion out to 0.3 rad and back, inside the healthy
            ankle's range (0.44 rad) and past the injured one's (half of it).
        duration: the exercise's length, s.
        rdmp: the reversible DMP (paper 000, alpha_x = 2, 10 ms).
        n_basis: its kernels.
        gate: z_lim = 5 and eq. 21's gains, the one-sided rule (as the knee experiment).
        n_demonstrations, n_components: healthy runs (stage 1) and the GMR's Gaussians
            (16: with 6 or 10 the mean misses the demonstrations' peak by 5-8 N m, with 16
            by 0.4 N m, measured).
        moment_spread: relative spread of the healthy foot's passive moments from one
            demonstration to the next (a seeded normal scale per run: the healthy band's
            width; with identical runs the band would have no width).
        foot: the patient's foot; stage 1 healthy, stage 3 ``injured`` (Table 1's reduced
            ranges), the only difference.
        sensor: the sensor under the boot (tare at rest, the lab's noise on the moments).
        joint_control: the 3-PRS's joint control at 100 Hz.
        stage3_duration: length of the impaired run, s.
        plant_config, simulator_config, random_seed: Drake's configs and the seed (trial k
            draws its noise and its moment scale from random_seed + k).
    """

    amplitude: typing.Tuple[float, ...] = (0.0, 0.0, 0.3)
    duration: float = 8.0
    rdmp: RdmpParams = RdmpParams()
    n_basis: int = 200
    gate: GateParams = GateParams(one_sided=True)
    n_demonstrations: int = 5
    n_components: int = 16
    moment_spread: float = 0.05
    foot: FootParams = FootParams()
    sensor: ForceTorqueSensorParams = ForceTorqueSensorParams(
        time_step=0.01,
        tare=True,
        tare_start=0.0,
        tare_samples=10,
        noise_std=(0.03, 0.03, 0.03, 0.5, 0.5, 0.5),
    )
    joint_control: Ankle3PrsJointControlParams = Ankle3PrsJointControlParams()
    stage3_duration: float = 30.0
    plant_config: MultibodyPlantConfig = dc.field(
        default_factory=lambda: MultibodyPlantConfig(time_step=0.002, discrete_contact_approximation="sap")
    )
    simulator_config: SimulatorConfig = dc.field(default_factory=SimulatorConfig)
    random_seed: int = 0

    def __post_init__(self):
        a = tuple(float(v) for v in self.amplitude)
        if len(a) != 3:
            raise ValueError(
                f"amplitude must be 3 numbers (z m, beta rad, gamma rad), got {self.amplitude!r}"
            )
        object.__setattr__(self, "amplitude", a)
        check_in_range("duration", self.duration, 1.0, 120.0, "s")
        check_int("n_basis", self.n_basis, 2, int(self.duration / self.rdmp.time_step))
        check_int("n_demonstrations", self.n_demonstrations, 2)
        check_int("n_components", self.n_components, 1)
        check_in_range("moment_spread", self.moment_spread, 0.0, 0.5)
        check_in_range("stage3_duration", self.stage3_duration, 0.0, 3600.0, "s", lo_open=True)
        check_plant_config("plant_config", self.plant_config, max_step=0.01)
        for name in ("gate", "sensor"):
            if abs(getattr(self, name).time_step - self.rdmp.time_step) > 1e-12:
                raise ValueError(f"{name}.time_step must equal rdmp.time_step ({self.rdmp.time_step})")
        check_int("random_seed", self.random_seed, 0, 2**32 - 1)


def LoadAnkleSelfPacedScenario(filename=SCENARIO_FILE, data=None) -> AnkleSelfPacedScenario:
    """The scenario: the packaged YAML (or ``filename``), then ``data`` overriding it."""
    return LoadConfig(AnkleSelfPacedScenario, filename=filename, data=data)
