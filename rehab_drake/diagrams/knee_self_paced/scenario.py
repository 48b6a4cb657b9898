"""The scenario of the self-paced knee extension (paper 000, section IV-C): its settings, with
the paper's values as defaults, and their YAML file ``knee_self_paced.yaml`` beside this module."""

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
from rehab_drake.limbs.leg import LegParams
from rehab_drake.models.lower_limb_pr4.exercises import KneeExtensionPathParams
from rehab_drake.models.lower_limb_pr4.kinematics import ACTUATED_JOINTS
from rehab_drake.systems import (
    ForceTorqueSensorParams,
    GateParams,
    JointPidParams,
    RdmpParams,
    SafetySupervisorParams,
    SensorFault,
)

SCENARIO_FILE = Path(__file__).resolve().parent / "knee_self_paced.yaml"

#: The force/torque sensor's noise of the lab's set-up, in SpatialForce order
#: [Mx, My, Mz, Fx, Fy, Fz] (docs/lower_limb_pr4.md).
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
            12, the paper's about 15); stage 1 uses it healthy with each trial's tone, stage 3
            impaired with the patient's mean tone (the impairment is the only difference).
            The patient's attempts vary (``LegParams.attempts_vary``: the range limit relaxes
            4.5 +- 1 deg per attempt, the impairment's stiffness varies 15 % and tires 5 %
            per attempt), as paper 000's subject did: three attempts push the force out of
            the band and reverse the robot, then the exercise runs to its end (x_f at about
            54 s). A patient who meets the same limit every time retries forever (five
            reversals in 60 s, never past phase 0.37): ``knee_identical_attempts.yaml``.
            l_eq (foot length, foot width, tibia length) comes from it.
        sensor: the force/torque sensor (start-up tare, the lab's noise).
        pid: the joint PID of the robot, gains keyed by actuator name. The lab's gains
            (JointPidParams' defaults) let the modelled robot sag 20 mm under the leg at the
            start (kp = 27 kN/m on the UPS limbs: the real drives' friction and gearing hold
            what this model's ideal prismatic joints do not); the defaults here are stiffer
            (kp = 1 MN/m, kd = 20 kN s/m, ki = 1 MN/(m s): a 1 s integral time), so the
            platform tracks within 0.4 mm, as Fig. 5 shows the real robot doing.
        plant_config: the discrete plant (Drake's MultibodyPlantConfig): 10 ms, one step per
            control sample (loop gap below 4e-6 m with the impaired leg; 5 ms: 1e-6 m at
            about half the speed, benchmarks/bench_knee_self_paced.py), with the "similar"
            approximation. Any SAP-based one ("sap", "similar", "lagged") takes the closed
            chains' constraints and makes the plant's PD implicit; the model has no contact,
            so all three give the same motion at the same speed (measured).
        simulator_config: the Simulator (Drake's SimulatorConfig; the diagram is discrete, so
            its integrator settings do not act; ``target_realtime_rate`` does).
        visualization: the meshcat recording (Drake's VisualizationConfig): the illustration
            geometry only, published at 30 frames per second (``publish_period``).
        random_seed: the seed of the sensor's noise; trial k of a run (the demonstrations,
            the healthy check, stage 3) draws its noise from random_seed + k.
        stage3_duration: length of the impaired run, s (the paper leaves the end to the
            physiotherapist).
        healthy_check: run a sixth healthy trial through the gate (it must never reverse).
        knee_margin_deg: how far the impaired knee may be pushed past its range limit, deg.
            Once the force leaves the band, nu reaches 0 within about 0.3 s (eq. 21 with
            z well above z_lim); near the limit the knee extends at most 4 deg/s at the
            nominal speed (measured), so the robot carries it at most 1.2 deg further, and
            the strap's and the boot's compliance add less than another degree: 2.5 deg.
        safety: the protective-stop supervisor (SafetySupervisor) between the RDMP's joint
            command and the joint PID, in every stage; ``enabled: false`` removes it (the
            paper's bare loop). The force is the tared sensor's force [Fx, Fy, Fz] (norm)
            against the thigh-and-knee limit of ISO/TS 15066, 220 N (the stop at 80 %:
            176 N; the runs here stay below 27 N). The command (the four leg lengths) must
            lie within the joints' limits less ``workspace_margin`` and move at most
            ``rate_limit`` 0.1 m/s (the exercise's fastest is 0.015 m/s); the sensor's
            sample must be finite and change within 0.1 s (its noise always changes it;
            with no noise the check is off). On a stop the robot holds its pose.
        workspace_margin: how far inside the actuated joints' limits the command must stay,
            m (>= 0).
        faults: sensor faults injected between the force/torque sensor and its consumers
            (the representative force of the gate and the supervisor), in every stage;
            none by default (then nothing is added). The channels index the wrench
            [Mx, My, Mz, Fx, Fy, Fz].
    """

    path: KneeExtensionPathParams = KneeExtensionPathParams()
    rdmp: RdmpParams = RdmpParams()
    n_basis: int = 1000
    gate: GateParams = GateParams(one_sided=True)
    n_demonstrations: int = 5
    n_components: int = 8
    leg: LegParams = LegParams(
        patient_seed=7,
        impairment_stiffness=300.0,
        attempts_vary=True,
        attempt_relax_deg=4.5,
        attempt_relax_spread_deg=1.0,
        attempt_tone_spread=0.15,
        attempt_fatigue=0.05,
        attempt_exit_deg=1.0,
    )
    sensor: ForceTorqueSensorParams = ForceTorqueSensorParams(
        tare=True, tare_samples=10, tare_start=0.0, noise_std=tuple(SENSOR_NOISE_STD)
    )
    pid: JointPidParams = JointPidParams.Uniform(
        ACTUATED_JOINTS, kp=1.0e6, kd=2.0e4, ki=1.0e6, integral_limit=300.0
    )
    plant_config: MultibodyPlantConfig = dc.field(
        default_factory=lambda: MultibodyPlantConfig(time_step=0.01, discrete_contact_approximation="similar")
    )
    simulator_config: SimulatorConfig = dc.field(default_factory=SimulatorConfig)
    visualization: VisualizationConfig = dc.field(default_factory=RecordingVisualizationConfig)
    random_seed: int = 0
    stage3_duration: float = 60.0
    healthy_check: bool = True
    knee_margin_deg: float = 2.5
    safety: SafetySupervisorParams = SafetySupervisorParams(
        region="thigh_knee", rate_limit=0.1, stale_time=0.1
    )
    workspace_margin: float = 0.01
    faults: typing.Tuple[SensorFault, ...] = ()

    def __post_init__(self):
        plant_step = check_plant_config("plant_config", self.plant_config, max_step=0.01).time_step
        ratio = self.rdmp.time_step / plant_step
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"plant_config.time_step ({plant_step}) must divide rdmp.time_step ({self.rdmp.time_step})"
            )
        if abs(self.path.dt - self.rdmp.time_step) > 1e-12:
            raise ValueError(f"path.dt ({self.path.dt}) must equal rdmp.time_step ({self.rdmp.time_step})")
        for name in ("gate", "sensor", "pid", "safety"):
            if abs(getattr(self, name).time_step - self.rdmp.time_step) > 1e-12:
                raise ValueError(f"{name}.time_step must equal rdmp.time_step ({self.rdmp.time_step})")
        check_visualization_config("visualization", self.visualization)
        check_int("random_seed", self.random_seed, 0, 2**32 - 1)
        # at most 50 healthy trials (the paper's 5; 50 are 18 min of simulation); the
        # Gaussians are bounded by the fit (10 samples each, fit_gmr)
        check_int("n_demonstrations", self.n_demonstrations, 2, 50)
        check_int("n_components", self.n_components, 1)
        samples = int(round(self.path.duration / self.path.dt)) + 1
        check_int("n_basis", self.n_basis, 2, samples)
        check_in_range("stage3_duration", self.stage3_duration, 0.0, 3600.0, "s", lo_open=True)
        check_in_range("knee_margin_deg", self.knee_margin_deg, 0.0, 90.0, "deg")
        check_in_range("workspace_margin", self.workspace_margin, 0.0, 0.1, "m")
        try:  # the strap against the plant's step, at load rather than at build
            self.leg.check_strap_step(plant_step)
        except ValueError as e:
            raise ValueError(f"leg.{e}") from None
        check_fault_channels("faults", self.faults, 6)

    @property
    def record_fps(self) -> float:
        """Frames per second of the meshcat recording (1 / visualization.publish_period)."""
        return 1.0 / self.visualization.publish_period


def LoadKneeSelfPacedScenario(filename=SCENARIO_FILE, data=None) -> KneeSelfPacedScenario:
    """The scenario: the packaged YAML (or ``filename``), then ``data`` overriding it."""
    return LoadConfig(KneeSelfPacedScenario, filename=filename, data=data)
