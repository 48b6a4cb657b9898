"""Learning stability of paper 001's ILC (section 4.8, eqs. 20-26), measured on the diagram.

Paper 001 predicts the force of repetition l as F_l = K_s (G P_l - P_0) (eq. 20) and, with
eq. 14's admittance feedback P_l = P_d + Phi_l + K E_l and the offset update
Phi_l = Q (Phi_{l-1} + K E_{l-1}) (eq. 23, Q = I in the paper), finds the error ratio per
repetition E_l / E_{l-1} = 1 / (1 + K_s G K) (eq. 25) and the condition
|1 / (1 + K_s G(e^{jw}) K)| < 1 for all w (eq. 26). Here K_s G is not typed in: it is the
frequency response of the heave loop of ``MakeAnkleIlcDiagram`` without the ILC, measured by
simulation (``MeasureHeaveLoop``).

The loop the learning sees. In ``MakeAnkleIlcDiagram`` the heave command runs

    IlcOffsetMemory (q_c, state) -> Ankle3PrsWorkspaceCommand (IK, state)
        -> SoftEmergencyStop (state) -> joint control (the plant's PD, the 100 Hz integral)
        -> plant (robot + foot, the scenario's step) -> ForceTorqueSensor (ZOH, tare, low-pass)
        -> force per degree of freedom -> IlcOffsetMemory

``MakeHeaveLoopDiagram`` builds that chain from the same scenario with the memory replaced by
a sampled source of the commanded heave z_c (a ZeroOrderHold of a pose sequence, a state
output like q_c; pitch and roll held at 0) and the emergency stop in place with its button
released, so the command's, the stop's, the plant's and the sensor's delays are all in the
measured response R(e^{jw}) = F_z / z_c (N/m, the sensor's f_z per unit of commanded heave,
eq. 20's K_s G with the sensor's filter H and every delay of the loop). What it leaves out is
the memory's own sample: q_c is state, computed from the force it read one sample (10 ms)
before, so the open loop per unit of admittance gain is L(e^{jw}) = R(e^{jw}) e^{-jw}
(``IlcLoop``, ``ILC_DELAY_SAMPLES`` = 1) and eq. 25 reads 1 / (1 + K L) (``LearningRatio``).

How it is measured, and why. The foot's passive ankle torque and the controllers are Python
systems that do not convert to AutoDiff, so the loop is linearised numerically, by
simulation. A sweep of single sinusoids would need a full period of the lowest frequency per
point (50 s at 0.02 Hz) and more for each transient; instead one periodic multisine, cosines
at chosen harmonics n_i of f_0 = 1 / (N h) (h = 10 ms, N samples per period) with phases
chosen for a low peak, excites every frequency at once: after the start transient has died,
one period of the logged command and force gives R at each harmonic as the ratio of their
DFT bins, exactly the sampled-data (held input, sampled output) frequency response if the
loop is linear. The bins not excited measure what is not (distortion, transient left
over): ``HeaveLoopResponse.distortion``. Before the multisine, a 2 mm step of z_c gives the
loop in the time domain (the step response, for ``LiftedLearningRate``, and a check of the
multisine: the DFT of its differences is R); the step stays on under the multisine, and the
record's means give the static stiffness K_s (force over measured heave) and G(1) (measured
over commanded heave). The command's joint rate limit and workspace clamp must not act (the
input would not be what was commanded): the amplitude is set so that they cannot, and the
run checks it. A second force/torque sensor without the low-pass, on the same plant,
measures the unfiltered loop in the same run (the sensor only reads the plant, so this is
the response of the unfiltered scenario).

What eq. 26 can and cannot say. |1 + K L| > 1 holds for small K only where Re L > 0:
wherever the loop's phase lag passes 90 degrees (the sensor's filter, four or more samples of
delay) |1 / (1 + K L)| > 1 for every small enough K, and at a phase crossover (L real,
negative) it needs K |L| > 2, which makes eq. 14's admittance loop itself unstable. So with
Q = I eq. 26 holds for no gain once the phase lag passes 180 degrees, and the paper's own
assumption, a stable closed loop "with proper choice of the admittance feedback gain K"
(section 4.8), is a separate condition: the Nyquist test of 1 + K L
(``AdmittanceLoopIsStable``, ``AdmittanceGainMargin``). The learning converges all the same
because Q is not I: the offset is a fit of M Gaussian kernels over the phase (eq. 18), a
low-pass in time (``KernelFitResponse``), and with it the recursion is
Phi_{l+1} = Q (1 + K L)^-1 (Phi_l - ...), so the condition is |Q / (1 + K L)| < 1
(``StableGainRange(loop, q)``); ``LiftedLearningRate`` states it over one repetition of
finite length.

Measured on the default scenario (0.02-50 Hz; notebooks/ankle_ilc_stability.ipynb):
K_s = 499.9 N/m (the knee support's 500 N/m), G(1) = 1.000; with the 1 Hz low-pass the
admittance loop is stable for K < 5.3e-4 m/N (K L reaches -1 at 39 Hz) and eq. 26 as
printed fails at every gain (max |1 / (1 + K L)| = 1.23 at K = 1e-4 m/N, 1.60 at 2e-4, at
39 Hz; above 1 from 0.9 Hz), while max |Q / (1 + K L)| = 0.994 and 0.998 (near 0.8 Hz);
unfiltered, the admittance loop is unstable above K = 1.75e-5 m/N (40 Hz; the diagram
oscillates at 39.5 Hz, +-177 N, at K = 1e-4). Fig. 9's run decays by 0.9526 per repetition
against 1 / (1 + K_s G(1) K) = 0.9524.
"""

import copy
import dataclasses as dc
import math
import time
import typing

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    MatrixGain,
    TrajectorySource,
    VectorLogSink,
    ZeroOrderHold,
)
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.common.validation import check_int, check_positive
from rehab_drake.diagrams.ankle_ilc.diagram import DOF_FROM_WRENCH
from rehab_drake.diagrams.ankle_ilc.scenario import AnkleIlcScenario
from rehab_drake.diagrams.stations import AddAnkle3PrsStation
from rehab_drake.models.ankle_3prs.kinematics import SENSOR_WELD, Ankle3PrsKinematics, PlatformPoseFromPlant
from rehab_drake.systems import (
    AddAnkle3PrsJointControl,
    AddForceTorqueSensor,
    Ankle3PrsWorkspaceCommand,
    IlcOffsetMemory,
    IlcOffsetParams,
    SoftEmergencyStop,
)

__all__ = [
    "ANALYSIS_TIME_STEP",
    "ILC_DELAY_SAMPLES",
    "AdmittanceGainMargin",
    "AdmittanceLoopIsStable",
    "AnalysisScenario",
    "ForceResponseAtKneeStiffness",
    "FrequencyGrid",
    "HeaveLoop",
    "HeaveLoopResponse",
    "IlcLoop",
    "ImpulseResponse",
    "KernelFitMatrix",
    "KernelFitResponse",
    "LearningRatio",
    "LiftedLearningRate",
    "MakeHeaveLoopDiagram",
    "MeasureHeaveForceResponse",
    "MeasureHeaveLoop",
    "StabilityMap",
    "StableGainRange",
]

#: The plant step of the analysis, s: the loop's response near 40 Hz (where the admittance
#: loop crosses -1) needs the plant resolved finer than the 5 ms the experiment runs at
#: (measured at 5 ms: a distortion of 1.6e-3 against 1.7e-5 at 2 ms); below 1 Hz the two
#: steps agree (Fig. 9's peak forces within 0.6 %).
ANALYSIS_TIME_STEP = 0.002


def AnalysisScenario(scenario: typing.Optional[AnkleIlcScenario] = None) -> AnkleIlcScenario:
    """``scenario`` (default the packaged one's defaults) with the plant at
    ANALYSIS_TIME_STEP, its other fields unchanged."""
    scenario = AnkleIlcScenario() if scenario is None else scenario
    plant = copy.deepcopy(scenario.plant_config)
    plant.time_step = ANALYSIS_TIME_STEP
    return dc.replace(scenario, plant_config=plant)


#: Samples by which IlcOffsetMemory's command q_c lags the force it read (its output is state).
ILC_DELAY_SAMPLES = 1


def FrequencyGrid(
    lowest: float = 0.02, log_points: int = 40, spacing_hz: float = 0.25, time_step: float = 0.01
) -> np.ndarray:
    """Frequencies (Hz) for ``MeasureHeaveLoop``: harmonics of ``lowest`` (rounded so that a
    period is a whole, even number of samples), ``log_points`` log-spaced from ``lowest`` to
    the Nyquist frequency 1 / (2 time_step), and every ``spacing_hz`` on top (a dense linear
    grid: above a few Hz the loop's delays turn its phase by about 20 degrees per Hz, and
    the Nyquist test needs the phase between neighbours to change by much less than 180).
    The Nyquist frequency is always included."""
    check_positive("lowest", lowest, "Hz")
    check_int("log_points", log_points, 2)
    check_positive("spacing_hz", spacing_hz, "Hz")
    n = _period_samples(lowest, time_step)
    half = n // 2
    bins = np.round(np.logspace(0.0, math.log10(half), log_points)).astype(int)
    step = max(1, int(round(spacing_hz * n * time_step)))
    bins = np.unique(np.concatenate([bins, np.arange(step, half + 1, step), [half]]))
    return bins / (n * time_step)


def _period_samples(lowest: float, time_step: float) -> int:
    """N, even: the samples in one period of the multisine of fundamental ``lowest``."""
    n = 2 * int(round(0.5 / (lowest * time_step)))
    if n < 4:
        raise ValueError(f"lowest must be below a quarter of the sampling rate, got {lowest} Hz")
    return n


@dc.dataclass
class HeaveLoop:
    """What ``MakeHeaveLoopDiagram`` built: the diagram, its parts and its loggers (by name:
    ``command`` z_c (pose, 3), ``force`` and ``force_unfiltered`` per degree of freedom
    [f_z, m_beta, m_gamma], ``plant_state``). Call ``SetHomeState`` on a new Context: the
    hold's default state is zero, a pose out of the workspace."""

    diagram: object
    station: object
    source: ZeroOrderHold
    command: Ankle3PrsWorkspaceCommand
    estop: SoftEmergencyStop
    loggers: dict
    home_pose: np.ndarray

    def SetHomeState(self, root_context) -> None:
        """Sets the commanded pose held before the first sample to the home pose."""
        self.source.SetVectorState(self.source.GetMyMutableContextFromRoot(root_context), self.home_pose)


def MakeHeaveLoopDiagram(scenario: AnkleIlcScenario, poses: np.ndarray) -> HeaveLoop:
    """The heave loop of ``MakeAnkleIlcDiagram(scenario)`` without the ILC, driven by
    ``poses`` (T, 3): pose k = [z, beta, gamma] is what the memory's q_c would be from
    t = k h to (k + 1) h (a ZeroOrderHold's state, like q_c), h = ``scenario.dmp.time_step``.

    Same station (robot, foot, sensor; ``scenario.plant_config``), same
    Ankle3PrsWorkspaceCommand, SoftEmergencyStop (button released) and joint control as
    ``MakeAnkleIlcDiagram``; and a second sensor, ``ft_sensor_unfiltered``, the scenario's
    without its low-pass, on the same weld.
    """
    scenario = copy.deepcopy(scenario)
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 3 or poses.shape[0] < 2 or not np.all(np.isfinite(poses)):
        raise ValueError(f"poses must be a finite (T >= 2, 3) array, got shape {poses.shape}")
    h = scenario.dmp.time_step
    kin = Ankle3PrsKinematics()
    b = DiagramBuilder()
    station = AddAnkle3PrsStation(b, scenario.plant_config, scenario.foot, sensor_params=scenario.sensor)
    plant = station.plant
    unfiltered = AddForceTorqueSensor(
        b,
        plant,
        plant.GetJointByName(SENSOR_WELD, station.robot),
        dc.replace(scenario.sensor, cutoff_hz=None),
        "ft_sensor_unfiltered",
    )
    # pose k on [(k - 1/2) h, (k + 1/2) h): the hold samples exactly pose k at t = k h
    breaks = (np.arange(poses.shape[0] + 1) - 0.5) * h
    values = np.vstack([poses, poses[-1:]]).T
    trajectory = b.AddNamedSystem(
        "pose_sequence", TrajectorySource(PiecewisePolynomial.ZeroOrderHold(breaks, values))
    )
    source = b.AddNamedSystem("commanded_pose", ZeroOrderHold(h, 3))
    command = b.AddNamedSystem("workspace_command", Ankle3PrsWorkspaceCommand(kin))
    estop = b.AddNamedSystem("emergency_stop", SoftEmergencyStop(np.zeros(3), scenario.estop, np.zeros(3)))
    button = b.AddNamedSystem("button", ConstantVectorSource([0.0]))
    b.Connect(trajectory.get_output_port(), source.get_input_port())
    b.Connect(source.get_output_port(), command.GetInputPort("pose"))
    b.Connect(command.GetOutputPort("position"), estop.GetInputPort("exercise_position"))
    b.Connect(button.get_output_port(), estop.GetInputPort("button"))
    AddAnkle3PrsJointControl(
        b, station, estop.GetOutputPort("position"), estop.GetOutputPort("velocity"), scenario.joint_control
    )
    ports = {"command": source.get_output_port(), "plant_state": station.ports["state"]}
    for name, wrench in (
        ("force", station.ports["wrench"]),
        ("force_unfiltered", unfiltered.get_output_port()),
    ):
        gain = b.AddNamedSystem(f"{name}_per_dof", MatrixGain(DOF_FROM_WRENCH))
        b.Connect(wrench, gain.get_input_port())
        ports[name] = gain.get_output_port()
    loggers = {}
    for name, port in ports.items():
        loggers[name] = b.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), h))
        b.Connect(port, loggers[name].get_input_port())
    return HeaveLoop(b.Build(), station, source, command, estop, loggers, kin.home_pose.copy())


@dc.dataclass(frozen=True)
class HeaveLoopResponse:
    """The measured heave loop (``MeasureHeaveLoop``).

    Attributes:
        frequencies: (n,) Hz, harmonics of the lowest, the Nyquist frequency last.
        force: (n,) complex, R = F_z / z_c in N/m with the scenario's sensor: the response
            from the commanded heave (q_c's place) to the force the memory reads, with every
            delay of the loop but the memory's own sample.
        force_unfiltered: (n,) complex, the same with the sensor's low-pass removed.
        heave: (n,) complex, the platform's measured heave over z_c: eq. 20's G with the
            command's and the emergency stop's samples.
        step_force, step_force_unfiltered: (m,) the force's response to a unit step of z_c
            (N/m), one sample every ``time_step`` from the step's first sample, the first
            ``step_time`` s: the same loop in the time domain (its differences are the
            impulse response, ``ImpulseResponse``).
        step_heave: (m,) the measured heave's unit step response.
        static_stiffness: K_s, N/m: the static force over the static measured heave.
        static_gain: G(1): the static measured heave over the commanded offset.
        static_response: R(1) = K_s G(1), N/m.
        knee_stiffness: the foot's ``knee_vertical_stiffness`` in the run, N/m.
        time_step: h, s.
        amplitude: the multisine's amplitude per frequency, m.
        offset: the static offset of z_c (the step), m.
        distortion: the largest force at a harmonic that was not excited over the smallest at
            one that was (with the scenario's sensor): what is not linear response.
        simulated_s, wall_s: the run's simulated and wall-clock time, s.
    """

    frequencies: np.ndarray
    force: np.ndarray
    force_unfiltered: np.ndarray
    heave: np.ndarray
    step_force: np.ndarray
    step_force_unfiltered: np.ndarray
    step_heave: np.ndarray
    static_stiffness: float
    static_gain: float
    static_response: float
    knee_stiffness: float
    time_step: float
    amplitude: float
    offset: float
    distortion: float
    simulated_s: float
    wall_s: float


def _multisine(bins, n, peak, max_step, seed, trials=24):
    """Unit cosines at ``bins`` of an n-sample period with phases (best of ``trials`` random
    sets) that keep the peak and the largest step low, and the amplitude that bounds them
    by ``peak`` and ``max_step``. Returns (one period (n,), amplitude)."""
    rng = np.random.default_rng(seed)
    arg = 2.0 * np.pi * np.outer(np.arange(n), bins) / n
    best = None
    for _ in range(trials):
        phases = rng.uniform(0.0, 2.0 * np.pi, bins.size)
        phases[bins == n // 2] = 0.0  # only the cosine exists at the Nyquist frequency
        s = np.cos(arg + phases).sum(axis=1)
        score = max(np.abs(s).max() / peak, np.abs(np.diff(np.r_[s, s[0]])).max() / max_step)
        if best is None or score < best[0]:
            best = (score, s)
    return best[1], 1.0 / best[0]


def MeasureHeaveLoop(
    scenario: AnkleIlcScenario,
    frequencies=None,
    peak: float = 3e-3,
    offset: float = 2e-3,
    rest: float = 2.0,
    step_time: float = 2.5,
    wait: float = 3.0,
) -> HeaveLoopResponse:
    """Measures the heave loop of ``MakeAnkleIlcDiagram(scenario)`` without the ILC.

    The platform rests at home for ``rest`` s (at least ``scenario.settle_time``: the sensor
    is tared as in the experiment); z_c then steps by ``offset`` and the step response is
    recorded for ``step_time`` s; then a multisine at ``frequencies`` (default
    ``FrequencyGrid()``; snapped to the harmonics of the lowest, the Nyquist frequency
    added) of peak ``peak`` (its steps also within half the command's joint rate limit)
    fades in over 0.5 s on top of the offset, and after ``wait`` s more one period is
    recorded. Beta and gamma stay 0. Simulates rest + step_time + wait + one period of the
    lowest frequency (0.02 Hz: 57.5 s, about 10-15 s of wall time).

    Raises:
        RuntimeError: the command clamped or rate-limited the input (lower ``peak``).
    """
    h = scenario.dmp.time_step
    freqs = FrequencyGrid(time_step=h) if frequencies is None else np.asarray(frequencies, dtype=float)
    if freqs.ndim != 1 or freqs.size == 0 or not np.all(freqs > 0) or freqs.max() > 0.5 / h + 1e-9:
        raise ValueError(f"frequencies must be in (0, {0.5 / h:g}] Hz, got {frequencies!r}")
    check_positive("peak", peak, "m")
    if not 0.0 < offset <= 0.02:
        raise ValueError(f"offset must be in (0, 0.02] m, got {offset}")
    if rest < scenario.settle_time:
        raise ValueError(f"rest must be at least scenario.settle_time ({scenario.settle_time} s), got {rest}")
    check_positive("step_time", step_time, "s")
    check_positive("wait", wait, "s")
    n = _period_samples(freqs.min(), h)
    bins = np.unique(np.concatenate([np.round(freqs * n * h).astype(int), [n // 2]]))
    bins = bins[bins >= 1]
    kin = Ankle3PrsKinematics()
    home = kin.home_pose
    dq_dz = np.abs(kin.inverse(home + [1e-4, 0, 0]) - kin.inverse(home)).max() / 1e-4
    max_step = 0.5 * Ankle3PrsWorkspaceCommand(kin).params.max_joint_speed * h / dq_dz
    if offset > max_step:
        raise ValueError(
            f"offset must be at most {max_step:.4g} m (half the command's rate limit), got {offset}"
        )
    period, amplitude = _multisine(bins, n, peak, max_step, scenario.random_seed)
    k_step = int(round(rest / h))
    m = int(round(step_time / h))
    k_sine = k_step + m
    k_record = k_sine + int(round(wait / h))
    total = k_record + n + 1
    k = np.arange(total)
    ramp = np.clip((k - k_sine) * h / 0.5, 0.0, 1.0)
    ramp = ramp**3 * (10.0 - 15.0 * ramp + 6.0 * ramp**2)
    z = np.where(k >= k_step, offset, 0.0) + ramp * amplitude * period[np.maximum(k - k_sine, 0) % n]
    poses = np.tile(home, (total, 1))
    poses[:, 0] += z
    loop = MakeHeaveLoopDiagram(scenario, poses)
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    loop.SetHomeState(root)
    start = time.perf_counter()
    simulator.AdvanceTo((total - 1) * h)
    wall = time.perf_counter() - start
    command_context = loop.command.GetMyContextFromRoot(root)
    clamps = loop.command.GetClampCount(command_context)
    limits = loop.command.GetRateLimitCount(command_context)
    if clamps or limits:
        raise RuntimeError(
            f"the workspace command clamped ({clamps}) or rate-limited ({limits}) the identification input: "
            f"lower peak ({peak} m)"
        )
    logs = {name: logger.FindLog(root) for name, logger in loop.loggers.items()}
    command = logs["command"].data()[0] - home[0]
    # the log's first sample of the step (the hold's state, as the memory's q_c would be)
    i_step = int(np.argmax(command > 0.5 * offset))
    i_rest = slice(i_step - 20, i_step)
    i0 = i_step + (k_record - k_step)
    record = slice(i0, i0 + n)
    plant = loop.station.plant
    plant_context = plant.CreateDefaultContext()
    states = logs["plant_state"].data()
    nq = plant.num_positions()

    def heave(rows):
        out = np.empty(len(rows))
        for j, i in enumerate(rows):
            plant.SetPositions(plant_context, states[:nq, i])
            out[j] = PlatformPoseFromPlant(plant, plant_context, loop.station.robot)[0][0]
        return out

    z_rest = heave(range(i_step - 20, i_step)).mean()
    z_step = heave(range(i_step, i_step + m)) - z_rest
    z_record = heave(range(i0, i0 + n)) - z_rest
    signals = {"force": logs["force"].data()[0], "force_unfiltered": logs["force_unfiltered"].data()[0]}
    rest_force = {name: s[i_rest].mean() for name, s in signals.items()}
    spectra = {name: np.fft.rfft(s[record]) / n for name, s in signals.items()}
    spectra["heave"] = np.fft.rfft(z_record) / n
    u = (np.fft.rfft(command[record]) / n)[bins]
    static_force = signals["force"][record].mean() - rest_force["force"]
    commanded = command[record].mean()
    others = np.ones(n // 2 + 1, dtype=bool)
    others[bins] = False
    others[0] = False
    smallest = np.abs(spectra["force"][bins]).min()
    distortion = np.abs(spectra["force"][others]).max() / smallest if np.any(others) else 0.0
    steps = {name: (s[i_step : i_step + m] - rest_force[name]) / offset for name, s in signals.items()}
    return HeaveLoopResponse(
        frequencies=bins / (n * h),
        force=spectra["force"][bins] / u,
        force_unfiltered=spectra["force_unfiltered"][bins] / u,
        heave=spectra["heave"][bins] / u,
        step_force=steps["force"],
        step_force_unfiltered=steps["force_unfiltered"],
        step_heave=z_step / offset,
        static_stiffness=float(static_force / z_record.mean()),
        static_gain=float(z_record.mean() / commanded),
        static_response=float(static_force / commanded),
        knee_stiffness=float(scenario.foot.knee_vertical_stiffness),
        time_step=float(h),
        amplitude=float(amplitude),
        offset=float(offset),
        distortion=float(distortion),
        simulated_s=float(root.get_time()),
        wall_s=float(wall),
    )


def MeasureHeaveForceResponse(scenario: AnkleIlcScenario, frequencies=None):
    """(frequencies Hz, R = F_z / z_c complex N/m) of the heave loop with the scenario's
    sensor: ``MeasureHeaveLoop``'s ``frequencies`` and ``force``."""
    r = MeasureHeaveLoop(scenario, frequencies)
    return r.frequencies, r.force


def IlcLoop(frequencies, response, time_step: float = 0.01, delay_samples: int = ILC_DELAY_SAMPLES):
    """L(e^{jw}) = R(e^{jw}) e^{-jw d}: the open loop the admittance term and the learning see
    per unit of gain K (eq. 25's K_s G, with the sensor and every delay), from the measured
    ``response`` R at ``frequencies`` (Hz) and the memory's ``delay_samples`` d."""
    f = np.asarray(frequencies, dtype=float)
    return np.asarray(response) * np.exp(-2j * np.pi * f * time_step * delay_samples)


def LearningRatio(loop, gain, q=1.0):
    """Eq. 25, E_l / E_{l-1} = q / (1 + K L) per frequency, for the open loop ``loop`` (per
    unit gain, ``IlcLoop``) and the admittance gain K = ``gain`` (m/N). ``q`` is eq. 23's
    kernel approximation Q (1: the paper's Q = I; ``KernelFitResponse``). A scalar gain
    gives an array like ``loop``; an array of gains gives one row per gain."""
    loop = np.asarray(loop)
    gain = np.asarray(gain, dtype=float)
    return np.asarray(q) / (1.0 + gain[..., None] * loop) if gain.ndim else q / (1.0 + float(gain) * loop)


def _Winding(d) -> np.ndarray:
    """The phase change of 1 + K L over the last axis, from w = 0 (phase 0) to pi."""
    return np.angle(d[..., 0]) + np.sum(np.angle(d[..., 1:] / d[..., :-1]), axis=-1)


def AdmittanceLoopIsStable(loop, gain: float, static_response: typing.Optional[float] = None) -> bool:
    """Nyquist's test of eq. 14's admittance loop q_c = ... + K e_q closed through ``loop``
    (per unit gain, at increasing frequencies from near 0 to the Nyquist frequency, e.g.
    ``IlcLoop`` of ``MeasureHeaveLoop``'s): L is stable, so 1 + K L has no zero outside the
    unit circle iff its phase, followed from w = 0 (where 1 + K L(1) > 0) to w = pi,
    returns to where it started (zero winding). ``static_response`` (R(1)) checks the start;
    by default the lowest frequency must be low enough that 1 + K L stays in the right
    half-plane up to it. The grid must be dense enough that the phase of 1 + K L changes
    by less than 180 degrees between neighbours (``FrequencyGrid``)."""
    if static_response is not None and not 1.0 + gain * static_response > 0.0:
        return False
    d = 1.0 + float(gain) * np.asarray(loop)
    return bool(abs(_Winding(d)) < 0.5 * np.pi)


def StabilityMap(loops, gains, q=1.0) -> typing.Tuple[np.ndarray, np.ndarray]:
    """Eq. 26 and the admittance loop over a grid: for open loops ``loops`` (nk, n) (per unit
    gain, one per row, e.g. per knee stiffness; ``IlcLoop``) and ``gains`` (ng,) m/N,
    (max over the frequencies of |q / (1 + K L)| (nk, ng), the admittance loop is stable
    (nk, ng), ``AdmittanceLoopIsStable``). ``q``: eq. 23's Q (1: the paper's Q = I)."""
    loops = np.atleast_2d(np.asarray(loops))
    gains = np.atleast_1d(np.asarray(gains, dtype=float))
    d = 1.0 + gains[None, :, None] * loops[:, None, :]
    ratio = np.abs(np.asarray(q) / d).max(axis=-1)
    return ratio, np.abs(_Winding(d)) < 0.5 * np.pi


def AdmittanceGainMargin(frequencies, loop) -> typing.Tuple[float, float]:
    """(K_max m/N, f Hz): the smallest gain at which the Nyquist plot of K L reaches -1, from
    the crossings of the negative real axis by ``loop`` (interpolated between neighbouring
    frequencies; the Nyquist frequency counts where L is real and negative), and the
    frequency of that crossing. (inf, nan) if ``loop`` never crosses it."""
    f = np.asarray(frequencies, dtype=float)
    loop = np.asarray(loop)
    best = (math.inf, math.nan)
    im = loop.imag
    for i in range(len(loop) - 1):
        if im[i] == 0.0 or im[i] * im[i + 1] < 0.0:
            s = im[i] / (im[i] - im[i + 1]) if im[i] != im[i + 1] else 0.0
            re = loop.real[i] + s * (loop.real[i + 1] - loop.real[i])
            if re < 0.0 and -1.0 / re < best[0]:
                best = (-1.0 / re, f[i] + s * (f[i + 1] - f[i]))
    if loop.real[-1] < 0.0 and abs(im[-1]) <= 1e-6 * abs(loop[-1]) and -1.0 / loop.real[-1] < best[0]:
        best = (-1.0 / loop.real[-1], f[-1])
    return best


def StableGainRange(loop, q=1.0, gains=None, static_response=None):
    """The gains K (m/N) of the longest run in ``gains`` (default 1e-7..1e-1, 1201
    log-spaced) for which both hold: eq. 14's admittance loop is stable
    (``AdmittanceLoopIsStable``) and max over the frequencies of |q / (1 + K L)| < 1
    (eq. 26 with eq. 23's Q; q = 1 is eq. 26 as printed). Returns (K_low, K_high) (K_low =
    ``gains[0]``: no lower bound within the grid), or None if no gain of the grid satisfies
    both."""
    gains = np.logspace(-7, -1, 1201) if gains is None else np.asarray(gains, dtype=float)
    ratio, stable = StabilityMap(loop, gains, q)
    ok = stable[0] & (ratio[0] < 1.0)
    if static_response is not None:
        ok &= 1.0 + gains * static_response > 0.0
    if not ok.any():
        return None
    runs, start = [], None
    for i, good in enumerate(np.r_[ok, False]):
        if good and start is None:
            start = i
        elif not good and start is not None:
            runs.append((start, i - 1))
            start = None
    lo, hi = max(runs, key=lambda r: r[1] - r[0])
    return float(gains[lo]), float(gains[hi])


def KernelFitMatrix(ilc: IlcOffsetParams, repetition_time: float, time_step: float = 0.01):
    """Eq. 23's Q over one repetition at the nominal speed, as the memory computes it:
    (r (T, M), p (M, T)) with Q = r p (T, T), T = repetition_time / time_step samples.

    r holds IlcOffsetMemory's own kernels r(chi_t) of eq. 18 (``EvalOffset`` of a memory
    with one degree of freedom per kernel, identity weights) at chi_t = exp(-alpha_x t /
    tau), t = h, 2h, ..., tau; p = (r^T w r + ridge)^-1 r^T w is eq. 19's least squares with
    the memory's weights w (the nominal time each step advanced: equal at the nominal
    speed) and ridge (relative to the mean diagonal, as the memory's)."""
    check_positive("repetition_time", repetition_time, "s")
    m = ilc.n_basis
    params = IlcOffsetParams(
        gain=(1.0,) * m,
        threshold=(1.0,) * m,
        max_correction=(1.0,) * m,
        n_basis=m,
        alpha_x=ilc.alpha_x,
        width_scale=ilc.width_scale,
        ridge=ilc.ridge,
        time_step=ilc.time_step,
    )
    t = np.arange(1, int(round(repetition_time / time_step)) + 1) * time_step
    chi = np.exp(-ilc.alpha_x * t / repetition_time)
    r = IlcOffsetMemory(params).EvalOffset(np.eye(m), chi)
    a = r.T @ r
    a += ilc.ridge * max(np.trace(a) / m, 1e-12) * np.eye(m)
    return r, np.linalg.solve(a, r.T)


def KernelFitResponse(
    frequencies, ilc: IlcOffsetParams, repetition_time: float, time_step: float = 0.01, middle: float = 1.0
):
    """Eq. 23's Q as a frequency response: how much of a sinusoid of each frequency (Hz) the
    memory's offset keeps after one fit (eqs. 18-19, ``KernelFitMatrix``). Q is a projection
    over the repetition, not a filter: the result is the least-squares complex gain of the
    fit of e^{jwt} against e^{jwt} over the ``middle`` fraction of the repetition (its ends,
    where the kernels thin out, left out). About 1 up to the kernels' spacing's Nyquist
    frequency (M - 1) / (2 tau), about 0 above it."""
    f = np.asarray(frequencies, dtype=float)
    r, p = KernelFitMatrix(ilc, repetition_time, time_step)
    t = np.arange(1, r.shape[0] + 1) * time_step
    signals = np.exp(2j * np.pi * np.outer(t, f))
    fitted = r @ (p @ signals)
    lo = int(round(0.5 * (1.0 - middle) * t.size))
    keep = slice(lo, t.size - lo)
    s, y = signals[keep], fitted[keep]
    return np.sum(np.conj(s) * y, axis=0) / np.sum(np.abs(s) ** 2, axis=0)


def ImpulseResponse(step_response) -> np.ndarray:
    """The unit pulse response from a unit step response (its first differences)."""
    s = np.asarray(step_response, dtype=float)
    return np.diff(np.r_[0.0, s])


def LiftedLearningRate(
    step_response,
    gain: float,
    ilc: IlcOffsetParams,
    repetition_time: float,
    time_step: float = 0.01,
    delay_samples: int = ILC_DELAY_SAMPLES,
) -> typing.Tuple[float, float]:
    """Eqs. 22-25 over one repetition in the time domain ("lifted"), without eq. 26's
    frequency-by-frequency reading: (spectral radius, 2-norm) of the map from one
    repetition's offset to the next, phi_{l+1} = Q (I + K L)^-1 phi_l + const.

    L (T, T) is the lower-triangular Toeplitz matrix of the loop's pulse response (from
    ``step_response``, per unit of z_c, delayed by the memory's ``delay_samples``; zero
    after the step record, which must have settled), K = ``gain``, Q =
    ``KernelFitMatrix``. Derivation (F_d = 0): the memory commands u_l = phi_l + K e_l, the
    force it reads is F_l = L u_l + f_0 (f_0: the response to q_DMP), e_l = -F_l, so
    u_l = (I + K L)^-1 (phi_l - K f_0), and eq. 19 fits phi_{l+1} = Q u_l. The spectral
    radius is the error's asymptotic ratio per repetition; a 2-norm below 1 makes it fall
    in every repetition (monotone, in the l2 norm over the repetition). Both are inf if the
    admittance loop diverges within the repetition."""
    from scipy.linalg import solve_triangular

    r, p = KernelFitMatrix(ilc, repetition_time, time_step)
    t = r.shape[0]
    pulse = np.zeros(t)
    hp = ImpulseResponse(step_response)[: max(t - delay_samples, 0)]
    pulse[delay_samples : delay_samples + hp.size] = hp
    lower = np.eye(t) + float(gain) * _Toeplitz(pulse)
    with np.errstate(all="ignore"):
        x = solve_triangular(lower, r, lower=True)  # (I + K L)^-1 r
        y = solve_triangular(lower, p.T, lower=True, trans="T").T  # p (I + K L)^-1
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            return math.inf, math.inf
        radius = float(np.abs(np.linalg.eigvals(p @ x)).max())  # the nonzero eigenvalues of Q (I + K L)^-1
        _, upper = np.linalg.qr(r)
        norm = float(np.linalg.norm(upper @ y, 2))  # ||r y||_2 = ||R y||_2, r = U R
    return (radius, norm) if math.isfinite(radius) and math.isfinite(norm) else (math.inf, math.inf)


def _Toeplitz(column) -> np.ndarray:
    """The lower-triangular Toeplitz matrix of ``column``: A[i, j] = column[i - j], i >= j."""
    c = np.asarray(column, dtype=float)
    i = np.arange(c.size)
    d = i[:, None] - i[None, :]
    return np.where(d >= 0, c[np.clip(d, 0, None)], 0.0)


def ForceResponseAtKneeStiffness(
    a: HeaveLoopResponse, b: HeaveLoopResponse, knee_stiffness, unfiltered=False
):
    """R at another knee stiffness k (N/m), affine in k from two measurements at k_a and
    k_b (same frequencies): R(k) = R_a + (k - k_a) (R_b - R_a) / (k_b - k_a). The knee
    support is a linear spring on the heaving boot (``FootParams.knee_vertical_stiffness``),
    so its force is affine in k; what the robot's tracking G loses to the load is a
    first-order effect (kp = 2e5 N/m per leg against at most a few 1e3 N/m; measured: G
    changes by at most 0.17 % from 500 to 1500 N/m). Returns
    (len(k), n) for an array k, (n,) for a scalar."""
    if a.frequencies.shape != b.frequencies.shape or not np.allclose(a.frequencies, b.frequencies):
        raise ValueError("a and b must be measured at the same frequencies")
    if a.knee_stiffness == b.knee_stiffness:
        raise ValueError("a and b must be measured at different knee stiffnesses")
    ra, rb = (a.force_unfiltered, b.force_unfiltered) if unfiltered else (a.force, b.force)
    k = np.asarray(knee_stiffness, dtype=float)
    slope = (rb - ra) / (b.knee_stiffness - a.knee_stiffness)
    return (
        ra + (k[..., None] - a.knee_stiffness) * slope
        if k.ndim
        else ra + (float(k) - a.knee_stiffness) * slope
    )
