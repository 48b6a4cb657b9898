"""The scenario of paper 003's first experiment (sections 4.1-4.5): H-MAN path control with
adaptive impedance in the path frame and iterative trajectory learning, in the three modes
(zero, assistive, resistive), against fixed impedance. Its YAML, ``hman_path.yaml`` beside
this module, holds the defaults."""

import dataclasses as dc
import math
import typing
from pathlib import Path

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.visualization import VisualizationConfig

from rehab_drake.common.config import LoadConfig
from rehab_drake.common.validation import (
    check_choice,
    check_fault_channels,
    check_in_range,
    check_int,
    check_plant_config,
    check_time_step,
    check_visualization_config,
)
from rehab_drake.common.visualization import RecordingVisualizationConfig
from rehab_drake.diagrams.stations import DefaultPlantConfig
from rehab_drake.limbs.arm_path import HumanPathForceParams, PathDisturbanceParams
from rehab_drake.systems import (
    PAPER_003_DESIRED_FORCES,
    AdaptiveImpedanceParams,
    PathLearnerParams,
    SafetySupervisorParams,
    SensorFault,
)

HERE = Path(__file__).resolve().parent
SCENARIO_FILE = HERE / "hman_path.yaml"
#: The packaged scenarios: the single run (Figs. 6-9 by mode and controller) and the
#: multiple-trial study (Figs. 10-13), each over ``hman_path.yaml``.
VARIANTS = {"single": SCENARIO_FILE, "trials": HERE / "hman_path_trials.yaml"}
MODES = tuple(PAPER_003_DESIRED_FORCES)  # ("zero", "assistive", "resistive")
CONTROLLERS = ("adaptive", "fixed")
#: The fixed-impedance comparison's gains (section 4.5): K_p = 300 N/m, K_d = 100 N s/m, and
#: adaptation rates that leave K = D = 0 (AdaptiveImpedanceParams needs theta > 0; at 1e-12
#: the gains move by < 1e-15 N/m over a run).
FIXED_THETA = 1e-12


_HUMAN = HumanPathForceParams()


@dc.dataclass(frozen=True)
class HumanArmParams:
    """The user's arm of eq. 11 (``HumanPathForceParams``' fields and defaults, the user's
    own circle being the scenario's ``amplitude`` and ``omega``): K_h = diag(stiffness_x,
    stiffness_y) N/m, the phase (rad) and offset (m) of the user's circle, and the sign.
    (The scenario holds these rather than ``HumanPathForceParams`` so that the user's
    circle cannot disagree with the robot's: one ``amplitude`` and ``omega`` for both.)"""

    stiffness_x: float = _HUMAN.stiffness_x
    stiffness_y: float = _HUMAN.stiffness_y
    phase: float = _HUMAN.phase
    offset: typing.Tuple[float, ...] = tuple(_HUMAN.offset)
    sign_as_printed: bool = _HUMAN.sign_as_printed

    def __post_init__(self):
        object.__setattr__(self, "offset", tuple(float(v) for v in self.offset))
        self.Params(_HUMAN.amplitude, _HUMAN.omega)  # validates

    def Params(self, amplitude: float, omega: float) -> HumanPathForceParams:
        return HumanPathForceParams(
            stiffness_x=self.stiffness_x,
            stiffness_y=self.stiffness_y,
            amplitude=amplitude,
            omega=omega,
            phase=self.phase,
            offset=self.offset,
            sign_as_printed=self.sign_as_printed,
        )


STUDIES = ("single", "trials")


@dc.dataclass(frozen=True)
class HmanTrialsParams:
    """The multiple-trial study of section 4.6 (Figs. 10-13): ``count`` trials of the
    scenario's cycles in each of the three modes with the adaptive scheme, the user varying
    from trial to trial (seeded by the scenario's ``random_seed``, the mode and the trial).
    The paper's subject varied as a person does; here each trial draws, uniformly:

    - the arm's stiffness K_h (x and y apart) within (1 +- stiffness_spread) of the
      scenario's (0.25: 150-250 N/m, phi K_h <= 1 so the learning converges);
    - the user's speed: their own period within (1 +- period_spread) of 2 pi / omega,
      rounded to the control step (0.05: 0.95-1.05 s); the robot's circle runs at that
      speed, as section 4.5 sets omega from the user moving with the robot inactive;
    - the user's phase on their circle within +- phase_spread rad of the scenario's;
    - the disturbance's K_d1 and K_d2 (eq. 12, each axis) within (1 +- disturbance_spread).

    Attributes:
        count: trials per mode, integer in [1, 100] (paper: 5).
        stiffness_spread, period_spread, phase_spread, disturbance_spread: as above, in
            [0, 0.5], [0, 0.2], [0, 1] rad and [0, 1].
    """

    count: int = 5
    stiffness_spread: float = 0.25
    period_spread: float = 0.05
    phase_spread: float = 0.05
    disturbance_spread: float = 0.5

    def __post_init__(self):
        check_int("count", self.count, 1, 100)
        check_in_range("stiffness_spread", self.stiffness_spread, 0.0, 0.5)
        check_in_range("period_spread", self.period_spread, 0.0, 0.2)
        check_in_range("phase_spread", self.phase_spread, 0.0, 1.0, "rad")
        check_in_range("disturbance_spread", self.disturbance_spread, 0.0, 1.0)


@dc.dataclass(frozen=True)
class HmanPathScenario:
    """One run of paper 003's path control on the H-MAN with the user's arm.

    Attributes:
        study: "single" (default): this one run; "trials": the multiple-trial study of
            section 4.6 over the three modes (``trials``; ``mode`` and ``controller`` are
            then those of each trial: every mode, adaptive).
        trials: the study's trials and the user's variation (HmanTrialsParams).
        mode: "zero" | "assistive" | "resistive": the desired tangential force f_hdt of
            sections 4.2-4.4 (``PAPER_003_DESIRED_FORCES``: 0, -2, +3 N, physical sign, the
            human's force on the robot along the tangent).
        controller: "adaptive" (eqs. 13-24: adaptive impedance in the path frame and the
            trajectory learner) or "fixed" (section 4.5: K_p = 300 N/m, K_d = 100 N s/m, no
            learning, no adaptation; the robot's omega times ``fixed_speed_factor`` in the
            assistive mode, divided by it in the resistive one).
        cycles: cycles of the robot's circle (20, as Figs. 6-9).
        amplitude, omega: eq. 25's circle, A m and omega rad/s (0.1, 2 pi).
        fixed_speed_factor: section 4.5's 1.07.
        impedance: the controller's gains and adaptation (section 4.1: K_p 300, K_d 100,
            theta_k = theta_d = 1000; for "fixed" theta is replaced by ``FIXED_THETA``).
        learner: the trajectory learner (phi = 0.004, the reference joining each cycle's
            memory over 0.1 s); its ``period`` and ``desired_force`` are set from omega and
            the mode and must be left at their defaults. ``lowpass_harmonics = 30`` (not in
            the paper; 0 gives its law alone): the memory keeps the cycle's first 30
            harmonics. Without it the steep part of the memory learned while the robot
            starts from rest (the first cycle's 50 ms lag, about 0.5 m/s of offset rate)
            fades by only a few % a cycle, and the high-frequency remainder keeps the
            controller busy: D grows through all 20 cycles (D_tt 2.4 -> 23.6 N s/m) and the
            mean |f_ht - f_hdt| stays at 0.05 N; with it D settles (3.24 N s/m from cycle 5)
            and the error falls to 3e-6 N by cycle 20 (assistive, measured).
        human, disturbance: the user's arm (eq. 11) and the disturbance (eq. 12, the limbs
            module's defaults: K_d1 = 30 N/m, K_d2 = 3 N s/m). The user (K_h = 200 N/m)
            moves at the robot's speed (``omega``, section 4.5's speed estimated with the
            robot inactive) on their own circle 0.1 rad (1 cm) behind the robot's and with
            its centre 1 cm off along x: a user who is not on the robot's path, so that the
            zero mode has a force to learn away (measured, cycle 1: f_ht -0.93 N) and the
            normal direction a disturbance to hold.
        model_mass, model_damping: M_d and B_d of eq. 10 in the feed-forward u1 of eq. 14,
            kg and N s/m: the H-MAN model's own (docs/hman.md: 2.0 kg, 5.0 N s/m).
        time_step: the control period, s: 1 ms, the 1 kHz rate of H-MAN-class haptic robots
            (the paper gives none); the controller's and the learner's time_step must equal it.
        log_period: s between logged samples (10 ms).
        plant_config: the plant, ``DefaultPlantConfig("hman")`` (1 ms, under the 1 kHz control).
        simulator_config, visualization, random_seed: Drake's configs and the seed (also
            the seed of injected noise bursts).
        safety: the protective-stop supervisor (SafetySupervisor), on by default;
            ``enabled: false`` removes it and everything it needs (the paper's bare loop, the
            same numbers as with it on and no stop: measured bitwise on the 20-cycle runs of
            every mode, adaptive and fixed). What it watches: the measured human force
            |f_h| against the hand's ISO/TS 15066 limit, 140 N (the stop at 80 %: 112 N; the
            20-cycle runs reach 3.7 N adaptive and 42 N with the fixed impedance, measured),
            every control sample (HmanStopLayer hands it the peak since its last check); the
            sample's freshness (stale after 0.05 s: the user's path always moves, so a
            working reading always changes; a stuck reading or a dropout is caught 50-70 ms
            on); the reference [X_d, Xdot_d] the impedance tracks against the handle's table
            (the joints' limits less ``workspace_margin``) and its rate against 2 m/s (the
            joints' velocity limit; the exercise's fastest is 1.2 m/s, the learner's first
            cycle). It checks every 10 ms, not every 1 ms control step: its Python update
            at 1 kHz costs about a fifth more CPU time per run (measured on 5-cycle runs),
            and nothing unsafe passes between checks: its output tests every command
            against the window (the layer holds a command outside it and stops), and the
            layer's guard keeps every bad force sample from the learner and u1. The
            sensor's range is not checked (``sensor_range`` None: the model's sensor has no
            documented range). On a stop the reference comes to rest within ``stop_time``
            (HmanStopLayer, StopProfile).
        workspace_margin: how far inside the x, y joint limits the reference must stay, m,
            in [0, 0.05] (2 cm: the circle with the learner's largest offset, 5 cm, reaches
            1.2 cm from the circle's extent, 8 cm inside the limits).
        stop_time: s, in [0.05, 2]: how long a protective stop takes to bring the reference
            from its speed to rest (StopProfile). 0.25 s: from the exercise's 0.63 m/s, a
            peak deceleration of 4.7 m/s^2 (about 9 N on the 2 kg handle, under the 50 N effort
            limit) over 8 cm of travel along the reference's own motion; shorter ones brake
            the user's hand harder, longer ones carry it further.
        faults: sensor faults injected into the measured human force f_h (channels [x, y])
            between the force's source and its consumers (the learner, u1 and the
            supervisor; the arm's true force, the plant's, is unchanged); none by default
            (then nothing is added). They need the supervisor's diagram (safety on).
    """

    study: str = "single"
    trials: HmanTrialsParams = HmanTrialsParams()
    mode: str = "assistive"
    controller: str = "adaptive"
    cycles: int = 20
    amplitude: float = 0.1
    omega: float = 2 * math.pi
    fixed_speed_factor: float = 1.07
    impedance: AdaptiveImpedanceParams = AdaptiveImpedanceParams()
    learner: PathLearnerParams = PathLearnerParams(phi=0.004, lowpass_harmonics=30)
    human: HumanArmParams = HumanArmParams(phase=-0.1, offset=(0.01, 0.0))
    disturbance: PathDisturbanceParams = PathDisturbanceParams()
    model_mass: float = 2.0
    model_damping: float = 5.0
    time_step: float = 1e-3
    log_period: float = 0.01
    plant_config: MultibodyPlantConfig = dc.field(default_factory=lambda: DefaultPlantConfig("hman"))
    simulator_config: SimulatorConfig = dc.field(default_factory=SimulatorConfig)
    visualization: VisualizationConfig = dc.field(default_factory=RecordingVisualizationConfig)
    random_seed: int = 0
    safety: SafetySupervisorParams = SafetySupervisorParams(
        region="hand", rate_limit=2.0, stale_time=0.05, time_step=0.01
    )
    workspace_margin: float = 0.02
    stop_time: float = 0.25
    faults: typing.Tuple[SensorFault, ...] = ()

    def __post_init__(self):
        check_choice("study", self.study, STUDIES)
        check_choice("mode", self.mode, MODES)
        check_choice("controller", self.controller, CONTROLLERS)
        check_int("cycles", self.cycles, 1, 1000)
        check_in_range(
            "amplitude", self.amplitude, 0.0, 0.1, "m (the workspace holds A <= 0.1)", lo_open=True
        )
        check_in_range("omega", self.omega, 0.0, 4 * math.pi, "rad/s", lo_open=True)
        check_in_range("fixed_speed_factor", self.fixed_speed_factor, 0.5, 2.0)
        check_in_range("model_mass", self.model_mass, 0.0, 100.0, "kg")
        check_in_range("model_damping", self.model_damping, 0.0, 1000.0, "N s/m")
        check_time_step("time_step", self.time_step, max_step=0.01)
        for name in ("impedance", "learner"):
            ts = getattr(self, name).time_step
            if abs(ts - self.time_step) > 1e-12:
                raise ValueError(f"{name}.time_step ({ts}) must equal time_step ({self.time_step})")
        default = PathLearnerParams()
        for name in ("period", "desired_force"):
            if getattr(self.learner, name) != getattr(default, name):
                raise ValueError(
                    f"learner.{name} is set from omega and mode; leave it at its default "
                    f"({getattr(default, name)}), got {getattr(self.learner, name)}"
                )
        try:
            _ = self.learner_params  # the period must be a whole number of time steps
        except ValueError as err:
            raise ValueError(f"omega ({self.omega}) gives a learner period that does not fit: {err}") from err
        check_in_range("log_period", self.log_period, self.time_step, 0.1, "s")
        step = check_plant_config("plant_config", self.plant_config, max_step=0.01).time_step
        ratio = self.time_step / step
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"plant_config.time_step ({step}) must divide time_step ({self.time_step})")
        check_visualization_config("visualization", self.visualization)
        check_int("random_seed", self.random_seed, 0, 2**32 - 1)
        ratio = self.safety.time_step / self.time_step
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"safety.time_step ({self.safety.time_step}) must be a whole number of "
                f"time_step ({self.time_step})"
            )
        check_in_range("workspace_margin", self.workspace_margin, 0.0, 0.05, "m")
        check_in_range("stop_time", self.stop_time, 0.05, 2.0, "s")
        check_fault_channels("faults", self.faults, 2, "the force [x, y]")
        if self.faults and not self.safety.enabled:
            raise ValueError("faults are injected in the supervised diagram: they need safety.enabled")

    @property
    def desired_force(self) -> float:
        """f_hdt of the mode, N."""
        return PAPER_003_DESIRED_FORCES[self.mode]

    @property
    def robot_omega(self) -> float:
        """The robot's omega on eq. 25's circle: omega, or for "fixed" section 4.5's scaling."""
        if self.controller == "adaptive" or self.mode == "zero":
            return self.omega
        f = self.fixed_speed_factor
        return self.omega * (f if self.mode == "assistive" else 1.0 / f)

    @property
    def period(self) -> float:
        """One cycle of the robot's circle, s."""
        return 2 * math.pi / self.robot_omega

    @property
    def duration(self) -> float:
        """The run's length, ``cycles`` of the robot's circle, s."""
        return self.cycles * self.period

    @property
    def learner_params(self) -> PathLearnerParams:
        """The learner's parameters with the period (2 pi / omega) and the mode's f_hdt."""
        return dc.replace(self.learner, period=2 * math.pi / self.omega, desired_force=self.desired_force)

    @property
    def impedance_params(self) -> AdaptiveImpedanceParams:
        """The controller's parameters (for "fixed", the adaptation off)."""
        if self.controller == "fixed":
            return dc.replace(self.impedance, theta_k=FIXED_THETA, theta_d=FIXED_THETA)
        return self.impedance

    @property
    def human_params(self) -> HumanPathForceParams:
        """The user's force of eq. 11, toward eq. 25's circle at the user's own omega."""
        return self.human.Params(self.amplitude, self.omega)

    @property
    def record_fps(self) -> float:
        return 1.0 / self.visualization.publish_period


def LoadHmanPathScenario(filename=SCENARIO_FILE, data=None) -> HmanPathScenario:
    """The scenario: the packaged YAML (or ``filename``), then ``data`` overriding it."""
    return LoadConfig(HmanPathScenario, filename=filename, data=data)
