"""The scenario of paper 002's experiments on the ETS-MARSE (sections 4-5, Figs. 10-15) and of
the controller comparison its section 1 claims. Its YAML, ``ets_marse_vdc.yaml`` beside this
module, holds the defaults (Fig. 10, the passive square); the other packaged YAMLs
(``VARIANTS``) are overrides of it."""

import dataclasses as dc
import typing
from pathlib import Path

import numpy as np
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
    check_positive,
    check_time_step,
    check_vector,
    check_visualization_config,
)
from rehab_drake.common.visualization import RecordingVisualizationConfig
from rehab_drake.diagrams.stations import DefaultPlantConfig
from rehab_drake.limbs.arm_band import ElasticBandParams, UserIntentParams
from rehab_drake.limbs.arm_mass import ArmMassParams
from rehab_drake.systems import (
    ForceTorqueSensorParams,
    JointAdmittanceParams,
    JointGains,
    JointPidParams,
    SafetySupervisorParams,
    SensorFault,
    VdcParams,
    VirtualWall,
    VirtualWallsParams,
)

HERE = Path(__file__).resolve().parent
SCENARIO_FILE = HERE / "ets_marse_vdc.yaml"
#: The packaged scenarios, by the figures of paper 002 each reproduces.
VARIANTS = {
    "fig10": SCENARIO_FILE,
    "fig11_13": HERE / "ets_marse_vdc_band.yaml",
    "fig14": HERE / "ets_marse_vdc_wall_mode1.yaml",
    "fig15": HERE / "ets_marse_vdc_wall_mode2.yaml",
    "comparison": HERE / "ets_marse_vdc_comparison.yaml",
}
#: passive: Fig. 10, the square tracked with no admittance; band: Figs. 11-13, the square
#: under eq. 26 with the elastic band, high and low help; walls: Figs. 14-15, active mode
#: (eq. 27) with a virtual wall; comparison: VDC, PID and computed torque on the square
#: over simulated subjects.
EXPERIMENTS = ("passive", "band", "walls", "comparison")
CONTROLLERS = ("vdc", "pid", "computed_torque")
HELPS = ("high", "low")
#: How section 5.1's K and C are read (the paper gives no units): "degree" (default) per
#: degree of joint motion, K in N m/deg and C in N m s/deg (the SI values 180/pi times
#: larger), or "radian", N m/rad and N m s/rad as JointAdmittanceParams reads them.
ADMITTANCE_UNITS = ("degree", "radian")

#: The experiments with the force/torque sensor at the handle (the others have none to watch
#: or to inject faults into).
SENSING_EXPERIMENTS = ("band", "walls")

#: The plant's own PD gains of the ETS-MARSE (docs/ets_marse.md, kp / kd per joint) with an
#: integral gain ki = 2 kp (1/s; a choice: the integral's time constant kp/ki = 0.5 s, 4 times
#: the slowest PD's period) as the PID baseline.
_ETS_PD = ((4700.0, 300.0), (4700.0, 300.0), (1000.0, 21.0), (3100.0, 200.0)) + ((300.0, 11.0),) * 3


def _ets_pid() -> JointPidParams:
    gains = [JointGains(f"joint_{i + 1}", kp=kp, kd=kd, ki=2.0 * kp) for i, (kp, kd) in enumerate(_ETS_PD)]
    return JointPidParams(gains=gains, integral_limit=10.0, time_step=1e-3)


_VDC = VdcParams()


@dc.dataclass(frozen=True)
class VdcGains:
    """VdcParams as a scenario holds them: VdcParams' fields take a scalar or a vector
    (``typing.Any``), which Drake's YAML cannot type, so the scenario holds the per-component
    form (every link alike) and ``Params()`` builds the VdcParams (its defaults here; see
    VdcParams for each)."""

    lambda_gain: float = _VDC.lambda_gain
    k_s: typing.Tuple[float, ...] = _VDC.k_s
    k_a: float = _VDC.k_a
    rho: typing.Tuple[float, ...] = _VDC.rho
    rho_a: typing.Tuple[float, ...] = _VDC.rho_a
    coulomb_velocity: float = _VDC.coulomb_velocity
    bound_fraction: float = _VDC.bound_fraction
    length_scale: float = _VDC.length_scale
    friction_max: float = _VDC.friction_max
    check_physical_validity: bool = _VDC.check_physical_validity
    time_step: float = _VDC.time_step

    def __post_init__(self):
        object.__setattr__(self, "k_s", check_vector("k_s", self.k_s, 6, lo=0.0, lo_open=True))
        object.__setattr__(self, "rho", check_vector("rho", self.rho, 13, lo=0.0, lo_open=True))
        object.__setattr__(self, "rho_a", check_vector("rho_a", self.rho_a, 4, lo=0.0, lo_open=True))
        self.Params()  # validates the rest

    def Params(self) -> VdcParams:
        return VdcParams(**dc.asdict(self))


_BAND = ElasticBandParams()


@dc.dataclass(frozen=True)
class BandConfig:
    """ElasticBandParams as a scenario holds them (its ``p_WAnchor`` is typed ``tuple``, which
    Drake's YAML cannot type); the defaults are ElasticBandParams' (see there)."""

    stiffness: float = _BAND.stiffness
    rest_length: float = _BAND.rest_length
    damping: float = _BAND.damping
    p_WAnchor: typing.Tuple[float, float, float] = tuple(_BAND.p_WAnchor)

    def __post_init__(self):
        object.__setattr__(self, "p_WAnchor", tuple(float(v) for v in self.p_WAnchor))
        self.Params()

    def Params(self) -> ElasticBandParams:
        return ElasticBandParams(**dc.asdict(self))


@dc.dataclass(frozen=True)
class UserForceConfig:
    """The user's force law of the wall test (UserIntentParams' stiffness, damping,
    saturation and onset; the target and start come from WallTestParams' script). The
    defaults: UserIntentParams' 100 N/m and 10 N (Fig. 14's forces are of this size), a
    damping of 60 N s/m and a 0.5 s onset. The damping is chosen by measurement: the active
    admittance (eq. 27) integrates the force into the command, so with the user's spring it
    makes a loop that the user's damping must damp. At 20 N s/m the pull back from the wall
    (mode 1) overshoots the line by 8 cm and the handle then swings across the workspace,
    hitting the wall 38 times in 6 s (8.6 cm through it); at 60 N s/m it comes back to the
    line with a 2 cm overshoot and hits once (5.6 mm through it, measured)."""

    stiffness: float = 100.0
    damping: float = 60.0
    max_force: float = 10.0
    ramp_time: float = 0.5

    def __post_init__(self):
        self.Params(0.0)

    def Params(self, start_time: float) -> UserIntentParams:
        return UserIntentParams(start_time=start_time, **dc.asdict(self))


@dc.dataclass(frozen=True)
class SquareParams:
    """The square A-B-C-D-A of Table 2 (``MakeSquareJointTrajectory``): from REST_POSTURE to A
    in ``approach_time``, each side in ``segment_time``, holds of ``hold_time`` at both ends, s
    (the paper gives no times; 2 s a side is a slow exercise: 7.5-9 cm/s)."""

    segment_time: float = 2.0
    approach_time: float = 1.5
    hold_time: float = 0.5

    def __post_init__(self):
        check_in_range("segment_time", self.segment_time, 0.2, 60.0, "s")
        check_in_range("approach_time", self.approach_time, 0.2, 60.0, "s")
        check_in_range("hold_time", self.hold_time, 0.0, 60.0, "s")

    @property
    def duration(self) -> float:
        return self.approach_time + 4 * self.segment_time + 2 * self.hold_time


@dc.dataclass(frozen=True)
class WallTestParams:
    """Section 5.2's test (Figs. 14-15): a straight line in active mode (eq. 27) with a virtual
    wall parallel to it 10 cm to its right (+y of frame 0, the user's right), the user's
    intent force (``UserIntentForce``, its target from the script below) pushing toward it.

    The user's script (a choice; the paper shows one subject's force): the handle starts at
    rest at ``line_start``; from ``push_start`` the user reaches for a point
    ``push_overshoot`` beyond the wall (at the line's start, on the right); in mode 1 at
    ``release_time`` the user pulls back toward ``line_start`` (away from the wall, along its
    normal: the paper's Fig. 14 at 20.40 s) and at ``continue_time`` goes on to ``line_end``;
    in mode 2, once the wall is hit, the user relaxes (target = the handle itself: only the
    user's damping, "no input from the user") until control is given back, then reaches for
    ``line_end``.

    Attributes:
        mode: 1 (Fig. 14: the wall as an obstacle) or 2 (Fig. 15: stop, return, wait).
        line_start, line_end: the line's ends in frame 0, m.
        offset: the wall's distance to the right of the line, m (paper: 0.10).
        push_start: s. push_overshoot: m beyond the wall. release_time, continue_time: s
            (mode 1).
        wait_time, return_time, ready_time: mode 2's phases, s (paper: 3, 2, 3).
        duration: the run, s.
        user: the user's force law (UserForceConfig).
        contact_tolerance: VirtualWallsParams' (m).
    """

    mode: int = 1
    line_start: typing.Tuple[float, float, float] = (0.33, -0.05, 0.32)
    line_end: typing.Tuple[float, float, float] = (0.45, -0.05, 0.32)
    offset: float = 0.10
    push_start: float = 1.0
    push_overshoot: float = 0.15
    release_time: float = 6.0
    continue_time: float = 8.0
    wait_time: float = 3.0
    return_time: float = 2.0
    ready_time: float = 3.0
    duration: float = 12.0
    user: UserForceConfig = UserForceConfig()
    contact_tolerance: float = 1e-6

    def __post_init__(self):
        check_choice("mode", self.mode, (1, 2))
        object.__setattr__(self, "line_start", check_vector("line_start", self.line_start, 3, unit="m"))
        object.__setattr__(self, "line_end", check_vector("line_end", self.line_end, 3, unit="m"))
        if np.linalg.norm(np.subtract(self.line_end, self.line_start)) < 1e-3:
            raise ValueError("line_end must be at least 1 mm from line_start")
        check_in_range("offset", self.offset, 0.0, 0.3, "m", lo_open=True)
        check_in_range("push_start", self.push_start, 0.0, 1e3, "s")
        check_in_range("push_overshoot", self.push_overshoot, 0.0, 0.5, "m")
        check_in_range("release_time", self.release_time, 0.0, 1e3, "s")
        check_in_range("continue_time", self.continue_time, self.release_time, 1e3, "s")
        for name in ("wait_time", "return_time", "ready_time"):
            check_positive(name, getattr(self, name), "s")
        check_in_range("duration", self.duration, 0.01, 1e3, "s")
        check_positive("contact_tolerance", self.contact_tolerance, "m")

    @property
    def wall(self) -> VirtualWall:
        """The wall: the plane through line_start + offset y0, normal +y0."""
        return VirtualWall(
            point=tuple(np.add(self.line_start, (0.0, self.offset, 0.0))),
            normal=(0.0, 1.0, 0.0),
            name="right",
        )

    def WallsParams(self, time_step: float) -> VirtualWallsParams:
        """VirtualWallsParams of the test (refuses a wall the line crosses)."""
        return VirtualWallsParams(
            walls=(self.wall,),
            mode=self.mode,
            path_points=(self.line_start, self.line_end),
            wait_time=self.wait_time,
            return_time=self.return_time,
            ready_time=self.ready_time,
            contact_tolerance=self.contact_tolerance,
            time_step=time_step,
        )


@dc.dataclass(frozen=True)
class ComparisonParams:
    """The controller comparison (section 1's claim: PID's spread of RMS error over 3x VDC's,
    computed torque's over 10x): each controller tracks the square (passive) with ``subjects``
    simulated users whose arm mass is the nominal one times a scale drawn uniformly in
    [1 - spread, 1 + spread] (``SampleArmScales`` with the scenario's ``random_seed``); the
    model-based controllers know the nominal arm only.

    Attributes:
        subjects: integer in [1, 50]. 6.
        spread: in [0, 0.5]. 0.3 (+-30 %).
        controllers: which of CONTROLLERS, in order.
    """

    subjects: int = 6
    spread: float = 0.3
    controllers: typing.Tuple[str, ...] = CONTROLLERS

    def __post_init__(self):
        check_int("subjects", self.subjects, 1, 50)
        check_in_range("spread", self.spread, 0.0, 0.5)
        items = tuple(self.controllers)
        if not items or len(set(items)) != len(items):
            raise ValueError(f"controllers must list distinct controllers, got {self.controllers!r}")
        for i, c in enumerate(items):
            check_choice(f"controllers[{i}]", c, CONTROLLERS)
        object.__setattr__(self, "controllers", items)


@dc.dataclass(frozen=True)
class EtsMarseVdcScenario:
    """Paper 002's experiments on the ETS-MARSE with VDC as the inner loop (section 5).

    Attributes:
        experiment: one of EXPERIMENTS (see there). "passive" (Fig. 10) by default.
        controller: the inner loop of passive, band and walls: "vdc" (the paper's), "pid"
            (the plant's PD + a bounded integral) or "computed_torque" (Drake's
            InverseDynamicsController with the nominal model).
        square: the square's timing.
        arm: the user's arm worn in the robot (``limbs.arm_mass``; body_mass 0: none). The
            controllers' nominal model holds the arm of ``arm.body_mass`` at scale 1; the
            plant holds it at ``arm.scale``.
        vdc: the VDC's gains (VdcGains; its time_step must equal time_step).
        pid: the PID baseline's gains, keyed by actuator (the plant's own PD, ki = 2 kp).
        computed_torque_kp, computed_torque_kd: the computed-torque loop's gains, 1/s^2 and
            1/s, every joint (100, 20: critically damped at 10 rad/s, VDC's lambda).
        high_help, low_help: the admittance of Figs. 11-13 (section 5.1's K and C; low help's
            missing seventh K completed as JointAdmittanceParams says); mode "assistive".
            Figs. 14-15 use high_help's gains in mode "active".
        admittance_units: how K and C are read (ADMITTANCE_UNITS). "degree" by default, a
            reading chosen by measurement: read in SI (N m/rad, N m s/rad) the admittance
            1/(K + C s) is nearly a damper of 1 N m s/rad on joint 2, and the band's 9-13 N
            push the square 33 cm RMS off its path (measured, both helps: 32.7 and 32.0 cm
            RMS, 37 cm at most, the square itself being 15 x 18 cm), and in the wall test the
            commands run into the joint limits (2623 saturated steps in 12 s) and the handle
            oscillates after the release; per degree the same gains are 57.3 times stiffer.
        band: the elastic band of Figs. 11-13 (band experiment only).
        sensor: the force/torque sensor, sampled at 1 kHz, no noise and no filter (the paper
            filters its force, cut-off not given; the sensor's low-pass starts from zero, and
            against the payload compensation that start (-1.3 N over tens of ms) sets the
            active-mode robot drifting before the user pushes: measured 4.9 cm in 1 s with a
            10 Hz filter and SI gains).
        walls: the test of Figs. 14-15.
        comparison: the controller comparison.
        duration: 0 (the experiment's own length) or a shorter run, s (tests).
        time_step: the control period, s: the paper's 1 ms.
        log_period: s between logged samples (10 ms).
        plant_config: ``DefaultPlantConfig("ets_marse")`` (1 ms).
        simulator_config, visualization, random_seed: Drake's configs and the seed (the
            comparison's subjects; and the noise bursts of ``faults``).
        safety: the protective-stop supervisor (SafetySupervisor) on the joint command [q; qdot]
            that enters the inner loop, in every experiment and for every controller;
            ``enabled: false`` removes it (the paper's bare loop). Its choices: the force is
            the user's force at the grip (TaskWrench's [fx, fy, fz], the sensor's load taken
            out; norm) against ISO/TS 15066's limit for the hand, the region that holds the
            handle on the sensor, 140 N (the stop at 80 %: 112 N; the packaged runs stay below 16 N,
            measured); the command must lie within the joints' limits less
            ``workspace_margin`` and move at most ``rate_limit`` 2 rad/s per joint (below the
            joints' smallest velocity limit, 2.31 rad/s; the packaged runs' fastest command
            is 0.88 rad/s, joint 3 in the wall tests, measured at 1 ms); the sensor's sample
            must be finite and change within ``stale_time`` 0.05 s (a live reading always
            changes: no two consecutive 1 kHz samples were equal in any packaged band or wall
            run, measured, though the sensor has no noise). The passive and comparison runs
            have no sensor: there the supervisor watches the command and the button only. It
            checks every control step (``time_step`` 1 ms, a whole multiple of the control
            period allowed): it reads the sensor's sample at the same update as the
            admittance, so a faulty sample's stop is latched before the admittance's reaction
            to it reaches the inner loop, and a command held back is the previous step's (no
            step in what the inner loop tracks). Its cost, measured on the packaged Fig. 10
            run (VDC, 10.5 s): 80-100 us of CPU per 1 ms step (the loop without it about
            200 us), 45-55 us when it checks every 5 ms (``time_step: 0.005``; then a faulty
            sample acts on the command for up to 4 ms before the stop, and a command held
            between checks is that of up to 4 ms before: a small step). On a stop the robot
            holds its pose (velocity and feedforward acceleration zero): the user's arm is
            strapped in, and a move to a rest pose would be made with a sensor that can no
            longer be trusted (measured: from 0.11 m/s the handle stops 1.8 mm past the held
            point and settles back onto it within 1 s). sensor_range is left unset:
            paper 002 and the model give no range for the sensor.
        workspace_margin: how far inside the joints' limits the command must stay, rad, in [0, 0.1].
            0.02 rad (1.1 deg), twice the largest tracking error of VDC in the packaged runs
            (0.0099 rad, joint 3, Fig. 14, measured), so the joints themselves stay inside the
            limits (the ranges of motion of the user's arm, docs/ets_marse.md). In the
            packaged wall tests (12 s, 16 s) the active-mode admittance, whose user pushes
            with a force and no torque, carries the free wrist (joints 3, 6, 7) to its limits
            after the user goes on to line_end, where the bare loop pressed the wrist against
            its limits. With the supervisor on, the admittance therefore saturates at these
            limits (limit_margin) and brakes onto them (limit_deceleration, 5 rad/s^2; see
            diagram.ADMITTANCE_LIMIT_DECELERATION): both wall runs complete with no stop
            (without: "workspace" at 10.05 and 12.06 s; with the margin alone, Fig. 14 still
            stopped at 10.17 s, "command_rate", the wrist swung by joint 3's dead stop).
        faults: sensor faults (SensorFault) injected between the force/torque sensor and its
            consumers (TaskWrench, hence the admittance, and the supervisor); none by default
            (then nothing is added). They need the sensor: experiment "band" or "walls". The
            channels index the sensor's wrench [Mx, My, Mz, Fx, Fy, Fz] (sensor frame).
    """

    experiment: str = "passive"
    controller: str = "vdc"
    square: SquareParams = SquareParams()
    arm: ArmMassParams = ArmMassParams()
    vdc: VdcGains = VdcGains()
    pid: JointPidParams = dc.field(default_factory=_ets_pid)
    computed_torque_kp: float = 100.0
    computed_torque_kd: float = 20.0
    admittance_units: str = "degree"
    high_help: JointAdmittanceParams = JointAdmittanceParams.HighHelp()
    low_help: JointAdmittanceParams = JointAdmittanceParams.LowHelp()
    band: BandConfig = BandConfig()
    sensor: ForceTorqueSensorParams = ForceTorqueSensorParams(time_step=1e-3)
    walls: WallTestParams = WallTestParams()
    comparison: ComparisonParams = ComparisonParams()
    duration: float = 0.0
    time_step: float = 1e-3
    log_period: float = 0.01
    plant_config: MultibodyPlantConfig = dc.field(default_factory=lambda: DefaultPlantConfig("ets_marse"))
    simulator_config: SimulatorConfig = dc.field(default_factory=SimulatorConfig)
    visualization: VisualizationConfig = dc.field(default_factory=RecordingVisualizationConfig)
    random_seed: int = 0
    safety: SafetySupervisorParams = SafetySupervisorParams(
        region="hand", rate_limit=2.0, stale_time=0.05, time_step=1e-3
    )
    workspace_margin: float = 0.02
    faults: typing.Tuple[SensorFault, ...] = ()

    def __post_init__(self):
        check_choice("experiment", self.experiment, EXPERIMENTS)
        check_choice("controller", self.controller, CONTROLLERS)
        check_choice("admittance_units", self.admittance_units, ADMITTANCE_UNITS)
        check_positive("computed_torque_kp", self.computed_torque_kp, "1/s^2")
        check_positive("computed_torque_kd", self.computed_torque_kd, "1/s")
        check_in_range("duration", self.duration, 0.0, 1e4, "s")
        check_time_step("time_step", self.time_step, max_step=0.01)
        for name in ("vdc", "high_help", "low_help", "pid", "sensor"):
            ts = getattr(self, name).time_step
            if abs(ts - self.time_step) > 1e-12:
                raise ValueError(f"{name}.time_step ({ts}) must equal time_step ({self.time_step})")
        for name in ("high_help", "low_help"):
            if len(getattr(self, name).stiffness) != 7:
                raise ValueError(f"{name}.stiffness must have 7 entries (one per joint)")
        check_in_range("log_period", self.log_period, self.time_step, 0.1, "s")
        step = check_plant_config("plant_config", self.plant_config, max_step=0.01).time_step
        ratio = self.time_step / step
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"plant_config.time_step ({step}) must divide time_step ({self.time_step})")
        check_visualization_config("visualization", self.visualization)
        check_int("random_seed", self.random_seed, 0, 2**32 - 1)
        self.walls.WallsParams(self.time_step)  # refuses a wall that the line crosses
        ratio = self.safety.time_step / self.time_step
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"safety.time_step ({self.safety.time_step}) must be a whole multiple of time_step "
                f"({self.time_step})"
            )
        check_in_range("workspace_margin", self.workspace_margin, 0.0, 0.1, "rad")
        object.__setattr__(self, "faults", tuple(self.faults))
        if self.faults and self.experiment not in SENSING_EXPERIMENTS:
            raise ValueError(
                f"faults need the force/torque sensor: experiment must be one of "
                f"{', '.join(SENSING_EXPERIMENTS)}, got {self.experiment!r}"
            )
        check_fault_channels("faults", self.faults, 6)

    def AdmittanceParams(self, help: str, mode: str) -> JointAdmittanceParams:
        """The admittance of ``help`` ("high" or "low") in ``mode``, K and C in SI as
        JointAdmittance takes them (``admittance_units``)."""
        check_choice("help", help, HELPS)
        gains = self.high_help if help == "high" else self.low_help
        f = 180.0 / np.pi if self.admittance_units == "degree" else 1.0
        return dc.replace(
            gains,
            stiffness=tuple(f * k for k in gains.stiffness),
            damping=tuple(f * c for c in gains.damping),
            mode=mode,
        )

    @property
    def run_duration(self) -> float:
        """The length of one run, s: the square's or the wall test's, or ``duration``."""
        full = self.walls.duration if self.experiment == "walls" else self.square.duration
        return min(full, self.duration) if self.duration > 0 else full

    @property
    def record_fps(self) -> float:
        return 1.0 / self.visualization.publish_period


def LoadEtsMarseVdcScenario(filename=SCENARIO_FILE, data=None) -> EtsMarseVdcScenario:
    """The scenario: the packaged YAML (or ``filename``), then ``data`` overriding it."""
    return LoadConfig(EtsMarseVdcScenario, filename=filename, data=data)
