"""The scenario of paper 000's self-paced gate on the 3-PRS ankle robot (across papers): its
settings and their YAML file ``ankle_self_paced.yaml`` beside this module."""

import dataclasses as dc
import typing
from pathlib import Path

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.visualization import VisualizationConfig

from rehab_drake.common.config import LoadConfig
from rehab_drake.common.validation import (
    check_fault_channels,
    check_in_range,
    check_int,
    check_plant_config,
    check_visualization_config,
)
from rehab_drake.common.visualization import RecordingVisualizationConfig
from rehab_drake.limbs.foot import FootParams
from rehab_drake.systems import (
    Ankle3PrsJointControlParams,
    ForceTorqueSensorParams,
    GateParams,
    RdmpParams,
    SafetySupervisorParams,
    SensorFault,
)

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
        visualization: the meshcat recording of stage 3 (Drake's VisualizationConfig): the
            illustration geometry only, 30 frames per second (``publish_period``).
        safety: the protective-stop supervisor (SafetySupervisor) between the RDMP's joint
            command and the joint control, in every stage; ``enabled: false`` removes it
            (the bare loop). The force is the tared sensor's force part [Fx, Fy, Fz] (its
            norm) against ISO/TS 15066's limit for the lower leg, 130 N (the stop at 80 %:
            104 N): the boot holds the foot and the shank, and the standard lists no region
            for the foot itself. The moments are the gate's signal (the dorsiflexion moment
            -Mx), a load on the ankle joint rather than a contact force, so they are not
            compared with the force limit: as a force they would need a lever arm, and with
            the forefoot's (about 0.15 m) the healthy exercise's 17.3 N m would read 115 N, above
            the stop, for a load every healthy demonstration bears. They enter the sample's
            checks (every entry finite, some entry changing within ``stale_time`` 0.1 s: the
            sensor's noise always changes one; with no noise the check is off); a moment the
            gate cannot see lets the exercise go on until the force part reaches the stop
            (``AnkleSensorFault``'s saturation; ``sensor_range`` stays off, as the sensor's
            range is not modelled and one value cannot serve both N and N m). The command
            (the three sliders, m) must lie within the joints' limits less
            ``workspace_margin`` and move at most ``rate_limit`` 0.1 m/s (the exercise's
            fastest: 0.015 m/s). On a stop the
            platform comes softly to the rest pose of paper 001's soft stop (heave 0.3 m,
            roll = pitch = 0: q = 0, ``REST_POSE``) along a quintic over ``rest_time`` 2 s
            (paper 001's stop settles in about that). The choice of a rest over a hold: the
            exercise starts from that pose and the gate's own reaction turns back toward it,
            so the rest moves along poses already reached and unloads the injured ankle,
            where a hold would keep it stretched until a reset; from the farthest pose
            (0.3 rad, q1 = -0.038 m) the rest's peak speed is 0.036 m/s, within the rate
            limit. Measured in the default run: the force part stays below 24 N in the
            healthy demonstrations (the foot turned to 0.3 rad) and 6 N in stage 3; no stop.
        workspace_margin: how far inside the prismatic joints' limits (-0.1 m, 0.25 m) the
            command must stay, m, in [0, 0.1].
        faults: sensor faults injected between the force/torque sensor and its consumers
            (the gate's dorsiflexion moment and the supervisor), in every stage; none by
            default (then nothing is added). The channels index the wrench [Mx, My, Mz, Fx,
            Fy, Fz] (N m, N).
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
    visualization: VisualizationConfig = dc.field(default_factory=RecordingVisualizationConfig)
    safety: SafetySupervisorParams = SafetySupervisorParams(
        region="lower_leg", rate_limit=0.1, stale_time=0.1, rest_time=2.0
    )
    workspace_margin: float = 0.01
    faults: typing.Tuple[SensorFault, ...] = ()

    def __post_init__(self):
        a = tuple(float(v) for v in self.amplitude)
        if len(a) != 3:
            raise ValueError(
                f"amplitude must be 3 numbers (z m, beta rad, gamma rad), got {self.amplitude!r}"
            )
        object.__setattr__(self, "amplitude", a)
        check_in_range("duration", self.duration, 1.0, 120.0, "s")
        check_int("n_basis", self.n_basis, 2, int(self.duration / self.rdmp.time_step))
        # as the knee's: at most 50 healthy trials; the Gaussians bounded by the fit
        check_int("n_demonstrations", self.n_demonstrations, 2, 50)
        check_int("n_components", self.n_components, 1)
        check_in_range("moment_spread", self.moment_spread, 0.0, 0.5)
        check_in_range("stage3_duration", self.stage3_duration, 0.0, 3600.0, "s", lo_open=True)
        check_plant_config("plant_config", self.plant_config, max_step=0.01)
        for name in ("gate", "sensor", "safety"):
            if abs(getattr(self, name).time_step - self.rdmp.time_step) > 1e-12:
                raise ValueError(f"{name}.time_step must equal rdmp.time_step ({self.rdmp.time_step})")
        check_int("random_seed", self.random_seed, 0, 2**32 - 1)
        check_visualization_config("visualization", self.visualization)
        check_in_range("workspace_margin", self.workspace_margin, 0.0, 0.1, "m")
        check_fault_channels("faults", self.faults, 6)

    @property
    def record_fps(self) -> float:
        """Frames per second of the meshcat recording (1 / visualization.publish_period)."""
        return 1.0 / self.visualization.publish_period


def LoadAnkleSelfPacedScenario(filename=SCENARIO_FILE, data=None) -> AnkleSelfPacedScenario:
    """The scenario: the packaged YAML (or ``filename``), then ``data`` overriding it."""
    return LoadConfig(AnkleSelfPacedScenario, filename=filename, data=data)
