"""The scenario of the ankle ILC experiments (paper 001, section 5.2): its settings, with the
paper's values where it prints them, and their YAML files beside this module:
``ankle_ilc.yaml`` (Fig. 10, three degrees of freedom, the default), ``ankle_ilc_heave.yaml``
(Fig. 8), ``ankle_ilc_threshold.yaml`` (Fig. 9), ``ankle_ilc_restore.yaml`` (range
restoring) and ``ankle_ilc_estop.yaml`` (Figs. 14-15)."""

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
    IlcOffsetParams,
    PhaseStoppingDmpParams,
    SafetySupervisorParams,
    SensorFault,
    SoftEmergencyStopParams,
)

HERE = Path(__file__).resolve().parent
SCENARIO_FILE = HERE / "ankle_ilc.yaml"
#: The packaged variants, by the figure of paper 001 each reproduces.
VARIANTS = {
    "fig10": HERE / "ankle_ilc.yaml",
    "fig8": HERE / "ankle_ilc_heave.yaml",
    "fig9": HERE / "ankle_ilc_threshold.yaml",
    "restore": HERE / "ankle_ilc_restore.yaml",
    "fig14": HERE / "ankle_ilc_estop.yaml",
}


@dc.dataclass(frozen=True)
class ButtonPress:
    """The emergency button held from ``start`` to ``end`` (s, 0 <= start < end)."""

    start: float
    end: float

    def __post_init__(self):
        if not (0.0 <= self.start < self.end):
            raise ValueError(f"a press needs 0 <= start < end s, got start = {self.start}, end = {self.end}")


@dc.dataclass(frozen=True)
class AnkleIlcScenario:
    """One run of paper 001's framework on the 3-PRS with the patient's foot.

    Attributes:
        amplitude: the therapist's exercise, ``RepetitionPoses``' amplitudes (z m, beta rad,
            gamma rad): heave and dorsiflexion out and back, inversion then eversion.
        repetition_time: duration of one repetition at the nominal speed, s (the DMP's tau).
        dmp: the DMP with phase stopping (eq. 15's alpha_px per unit of the force excess, in
            1/N); its ``repetitions`` is the number of repetitions of the run.
        n_basis: the DMP's kernels.
        ilc: the offset memory's gains, thresholds, safety bound and range restoring, for
            [z, beta, gamma] against the force per degree of freedom [f_z, m_beta, m_gamma]
            (N, N m).
        foot: the patient (Table 1's ranges and moments; ``injured`` for the reduced ranges).
        sensor: the force/torque sensor under the boot, tared at rest before the exercise,
            low-passed at 1 Hz. Unfiltered, eq. 14's admittance loop is unstable at the
            gains here (measured: +-177 N at 39.5 Hz at K = 1e-4 m/N; stable only below
            K = 1.75e-5 m/N): the sensor feels the moving mass of boot, foot and shank
            (about 2.8 kg), an effective stiffness m w^2 that passes 500 N/m above about
            2 Hz, and the loop's delay of at least four samples (ILC, workspace command,
            emergency stop, the sensor's sampling) turns it into positive feedback. Filtered,
            the loop is stable up to K = 5.3e-4 m/N; the exercise itself is below 0.3 Hz
            (notebooks/ankle_ilc_stability.ipynb).
        joint_control: the 3-PRS's joint control at 100 Hz.
        estop: the soft emergency stop (rest pose: heave 0.3 m, roll = pitch = 0).
        button_presses: when the emergency button is held, ``{start: t_on, end: t_off}`` in s
            (Figs. 14-15: 19-24 s and 44-53 s).
        settle_time: s the foot rests in the boot at home before the exercise starts (the
            sensor is tared first and its filter settles; the memory checks the force at
            rest against the threshold when the exercise starts).
        max_duration: the longest the run may simulate, s; 0 (the default) takes three
            times the nominal duration. The run otherwise ends with the DMP's last
            repetition; a button never released, or a phase held by a fault, ends it here.
        plant_config: the discrete plant, 5 ms: on the default three-degree-of-freedom
            exercise the loop gap stays under 2.9 um (10 um allowed) and the run is 11.2x
            real time against 7.0x at 2 ms (benchmarks/bench_ankle_ilc.py, 4 repetitions);
            Fig. 9's peak forces move by at most 0.1 N (0.6 %) from the 2 ms run's and the
            same repetition is the first under the threshold; the joints track within
            0.036 mm RMSE (0.015 mm at 2 ms). On this exercise an injured foot keeping
            half its ranges or more stays under 8.1e-6 m at 5 ms (measured over the
            population's extremes: Table 1's smallest ranges, moments at +2 SD, 43-114 kg;
            a fraction of 0.3 reached 1.04e-5 m); motions deeper into an injured ankle's
            limits need 2 ms (docs/ankle_3prs.md: 2.1e-5 m at 5 ms).
        simulator_config, visualization, random_seed: Drake's configs and the noise seed
            (also the seed of injected noise bursts).
        safety: the protective-stop supervisor (SafetySupervisor), the last system before
            the joint control: it watches the joint command [q1, q6, q8] the soft emergency
            stop sends and the force/torque sensor's (possibly faulty) reading; ``enabled:
            false`` removes it (paper 001's bare loop). The force is the norm of the
            reading's force part [f_x, f_y, f_z] against ISO/TS 15066's lower-leg limit,
            130 N (the stop at 80 %: 104 N): the sensor sits under the boot, and what the
            robot presses on is the foot and the shank above it, the lower leg (the fault
            matrix's runs stay at or below 21.5 N, measured on the unfiltered reading). The
            moments [m_x, m_y, m_z] are not compared with a force limit (ISO/TS 15066 gives
            none for moments); they are part of the sample watched for finiteness and
            freshness, and the exercise bounds them itself: eq. 15 holds the phase while a
            moment passes the therapist's threshold (3 and 1.5 N m) and the memory's
            correction is bounded by ``ilc.max_correction``. The command must stay within
            the prismatic joints' stroke less ``workspace_margin`` and move at most
            ``rate_limit`` 0.1 m/s (the exercise's and the soft stop's fastest is 0.038
            m/s, measured); the reading must be finite
            and change within ``stale_time`` 0.1 s (the tared, low-passed reading of this
            noiseless sensor still changes at every sample: no two consecutive samples of
            the default exercise are equal, measured, so a frozen one is a fault). On a stop
            the command comes softly to the soft stop's rest pose (joints q = 0: heave 0.3 m,
            roll = pitch = 0) along a quintic over ``rest_time`` 3 s (the soft stop's tau),
            and the stop presses the soft stop's button too, so the exercise's phase and the
            memory's learning are held (``MakeAnkleIlcDiagram``). The stop is latched and
            nothing here resets it: it ends the session (``RunAnkleIlc``). Its own emergency
            button (``MakeAnkleIlcDiagram``'s ``emergency_button_time``) latches too; paper
            001's button (``button_presses``) stays the soft stop's, which returns on release.
        workspace_margin: how far inside the prismatic joints' limits [-0.1, 0.25] m the
            joint command must stay, m, in [0, 0.05] (the rest pose q = 0 stays inside).
        faults: sensor faults injected between the force/torque sensor and its consumers
            (the memory's force error, the logged force and the supervisor); none by
            default (then nothing is added). The channels index the wrench in SpatialForce
            order [m_x, m_y, m_z, f_x, f_y, f_z].
    """

    amplitude: typing.Tuple[float, ...] = (0.03, 0.15, 0.2)
    repetition_time: float = 8.0
    dmp: PhaseStoppingDmpParams = PhaseStoppingDmpParams(alpha_px=0.5, repetitions=15)
    n_basis: int = 50
    ilc: IlcOffsetParams = IlcOffsetParams()
    foot: FootParams = FootParams()
    sensor: ForceTorqueSensorParams = ForceTorqueSensorParams(
        time_step=0.01, tare=True, tare_start=0.1, tare_samples=10, cutoff_hz=1.0
    )
    joint_control: Ankle3PrsJointControlParams = Ankle3PrsJointControlParams()
    estop: SoftEmergencyStopParams = SoftEmergencyStopParams()
    button_presses: typing.Tuple[ButtonPress, ...] = ()
    settle_time: float = 1.5
    max_duration: float = 0.0
    plant_config: MultibodyPlantConfig = dc.field(
        default_factory=lambda: MultibodyPlantConfig(time_step=0.005, discrete_contact_approximation="sap")
    )
    simulator_config: SimulatorConfig = dc.field(default_factory=SimulatorConfig)
    visualization: VisualizationConfig = dc.field(default_factory=RecordingVisualizationConfig)
    random_seed: int = 0
    safety: SafetySupervisorParams = SafetySupervisorParams(
        region="lower_leg", rate_limit=0.1, stale_time=0.1, rest_time=3.0
    )
    workspace_margin: float = 0.01
    faults: typing.Tuple[SensorFault, ...] = ()

    def __post_init__(self):
        a = tuple(float(v) for v in self.amplitude)
        if len(a) != 3:
            raise ValueError(
                f"amplitude must be 3 numbers (z m, beta rad, gamma rad), got {self.amplitude!r}"
            )
        check_in_range("amplitude[0]", a[0], -0.09, 0.24, "m")
        check_in_range("amplitude[1]", a[1], -0.5, 0.5, "rad")
        check_in_range("amplitude[2]", a[2], -0.5, 0.5, "rad")
        object.__setattr__(self, "amplitude", a)
        check_in_range("repetition_time", self.repetition_time, 1.0, 120.0, "s")
        check_int("n_basis", self.n_basis, 2, int(self.repetition_time / self.dmp.time_step) // 2)
        if self.ilc.n_dof != 3:
            raise ValueError(f"ilc must have 3 degrees of freedom (z, beta, gamma), got {self.ilc.n_dof}")
        if abs(self.ilc.alpha_x - self.dmp.alpha_x) > 1e-12:
            raise ValueError(f"ilc.alpha_x ({self.ilc.alpha_x}) must equal dmp.alpha_x ({self.dmp.alpha_x})")
        step = check_plant_config("plant_config", self.plant_config, max_step=0.01).time_step
        for name in ("dmp", "ilc", "sensor", "estop", "safety"):
            ts = getattr(self, name).time_step
            if abs(ts - self.dmp.time_step) > 1e-12:
                raise ValueError(f"{name}.time_step ({ts}) must equal dmp.time_step ({self.dmp.time_step})")
        if abs(self.joint_control.pid.time_step - self.dmp.time_step) > 1e-12:
            raise ValueError("joint_control.pid.time_step must equal dmp.time_step")
        ratio = self.dmp.time_step / step
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"plant_config.time_step ({step}) must divide dmp.time_step ({self.dmp.time_step})"
            )
        check_in_range("settle_time", self.settle_time, 0.1, 10.0, "s")
        if self.sensor.tare and self.sensor.tare_start + self.sensor.tare_samples * self.sensor.time_step > (
            self.settle_time + 1e-9
        ):
            raise ValueError(
                f"sensor tare (from {self.sensor.tare_start} s, {self.sensor.tare_samples} samples) must end "
                f"within settle_time ({self.settle_time} s), before the exercise moves the foot"
            )
        for k, press in enumerate(self.button_presses):
            if not isinstance(press, ButtonPress):
                raise ValueError(f"button_presses[{k}] must be a ButtonPress, got {press!r}")
            if k and press.start <= self.button_presses[k - 1].end:
                raise ValueError(f"button_presses[{k}] must start after button_presses[{k - 1}] ends")
        check_in_range("max_duration", self.max_duration, 0.0, 36000.0, "s")
        check_visualization_config("visualization", self.visualization)
        check_int("random_seed", self.random_seed, 0, 2**32 - 1)
        check_in_range("workspace_margin", self.workspace_margin, 0.0, 0.05, "m")
        for k, fault in enumerate(self.faults):
            if not isinstance(fault, SensorFault):
                raise ValueError(f"faults[{k}] must be a SensorFault, got {fault!r}")
        check_fault_channels("faults", self.faults, 6)

    @property
    def duration(self) -> float:
        """The nominal length of the run (settle, the repetitions, the button's holds), s;
        the run itself ends when the DMP's last repetition has ended."""
        held = sum(p.end - p.start for p in self.button_presses)
        return self.settle_time + self.dmp.repetitions * self.repetition_time + held

    @property
    def run_limit(self) -> float:
        """The longest the run may simulate, s (``max_duration``, or three times the nominal)."""
        return self.max_duration if self.max_duration > 0 else 3.0 * self.duration

    @property
    def record_fps(self) -> float:
        return 1.0 / self.visualization.publish_period


def LoadAnkleIlcScenario(filename=SCENARIO_FILE, data=None) -> AnkleIlcScenario:
    """The scenario: the packaged YAML (or ``filename``), then ``data`` overriding it."""
    return LoadConfig(AnkleIlcScenario, filename=filename, data=data)
