"""Paper 003's first experiment on the H-MAN (sections 4.1-4.5) through its real builder
(``rehab_drake.diagrams.hman_path``), shortened to 5 cycles."""

import csv

import numpy as np
import pytest
from scipy import stats

from rehab_drake.common.config import ConfigError, ConfigToYaml
from rehab_drake.common.results import Results
from rehab_drake.diagrams.hman_path import (
    EXPERIMENT,
    MODES,
    SCENARIO_FILE,
    VARIANTS,
    HmanPathScenario,
    LoadHmanPathScenario,
    MeasureHmanPath,
    MeasureHmanPathTrials,
    RunHmanPath,
    TrialScenario,
    WriteHmanPathFigures,
)
from rehab_drake.diagrams.registry import Experiments, RunToFiles


def _run(**fields):
    scenario = LoadHmanPathScenario(data="\n".join(f"{k}: {v}" for k, v in fields.items()))
    r = RunHmanPath(scenario)
    return scenario, r, MeasureHmanPath(r, scenario)


@pytest.fixture(scope="module")
def assistive():
    return _run(mode="assistive", controller="adaptive", cycles=8)


@pytest.fixture(scope="module")
def assistive_fixed():
    return _run(mode="assistive", controller="fixed", cycles=12)


def test_packaged_yaml_is_the_defaults_and_the_experiment_is_registered():
    assert ConfigToYaml(LoadHmanPathScenario()) == ConfigToYaml(HmanPathScenario())
    assert Experiments()["hman-path"].scenario_file == SCENARIO_FILE


def test_assistive_adaptive_reaches_the_desired_force_on_the_path(assistive, tmp_path):
    scenario, r, m = assistive
    assert len(m.normal_error) == 8 and scenario.desired_force == -2.0
    # cycle 1 follows eq. 25 unchanged: the user, 1 cm behind, holds the robot back; the
    # learning then brings the cycle mean to -2 N (measured: -0.93 in cycle 1, -2.54 in
    # cycle 3, -1.987 in cycle 8, -2.000 from cycle 11 to 20)
    assert -1.5 < m.tangential_force[0] < -0.5
    assert abs(m.tangential_force[-1] - (-2.0)) < 0.03
    assert np.all(np.abs(m.tangential_force[5:] + 2.0) < 0.1)
    # the offset follows the user's circle, 1 cm off the robot's: a swing of about +-1 cm
    offset = r["offset"][r["cycle"] == 7, 0]
    assert 0.015 < offset.max() - offset.min() < 0.03
    # the normal error stays small (paper: < 0.3 cm on average; measured 0.078 cm)
    assert np.all(m.normal_error < 0.15)
    # D settles (measured 3.24 N s/m from cycle 5 on) and the wraps no longer kick the
    # controller (|u| 9.9 N at most from cycle 7; 50 N at every wrap before the fade)
    assert abs(m.D_tt[-1] - m.D_tt[-3]) < 0.01 and m.max_force[-1] < 15.0
    for name in ("controller_faults", "learner_faults", "learner_stops", "learner_clips"):
        assert r.meta[name] == 0, name
    assert not r.has_nan()
    files = WriteHmanPathFigures(r, m, tmp_path)
    assert [f.name for f in files] == [
        "hman_path_assistive_adaptive.png",
        "hman_path_assistive_adaptive_learning.png",
    ]
    assert files[0].stat().st_size > 50_000


def test_fixed_impedance_reaches_neither_the_force_nor_the_normal_error(assistive, assistive_fixed):
    scenario, r, m = assistive_fixed
    assert scenario.robot_omega == pytest.approx(2 * np.pi * 1.07)
    np.testing.assert_allclose(r["K"], 0.0, atol=1e-9)
    np.testing.assert_allclose(r["D"], 0.0, atol=1e-9)
    # the robot 7 % faster than the user drifts ahead: the force grows over the first cycles
    # (measured cycle means -4.6, -12.8, -17.9, -19.9 N; it swings back as the phase gap
    # passes half a cycle, +19 N at cycle 11)
    assert np.all(np.diff(m.force_error[:4]) > 0)
    assert np.abs(m.tangential_force + 2.0).min() > 1.0  # no cycle within 1 N of f_hdt
    # the normal error swings with the phase gap (measured up to 0.17 cm at cycle 11), while
    # the adaptive run stays at 0.08 cm; in its first cycles the fixed one is smaller (0.04)
    assert m.normal_error.max() > 1.5 * assistive[2].normal_error[3:].max()


def test_twice_the_control_rate_gives_the_same_forces(assistive):
    """The control rate (1 kHz, the scenario's choice) against 2 kHz, plant, impedance and
    learner together: the same cycle forces; the normal error halves, the one-sample delay
    of the sampled controller (its force is state, held over the step) at 0.63 m/s."""
    scenario, _, m = assistive
    fast = "\n".join(
        [
            "cycles: 8",
            "time_step: 0.0005",
            "impedance: {time_step: 0.0005}",
            "learner: {time_step: 0.0005}",
            "plant_config: {time_step: 0.0005}",
        ]
    )
    s2, r2, m2 = _run(mode="assistive", **dict(line.split(": ", 1) for line in fast.split("\n")))
    assert s2.learner_params.samples_per_cycle == 2000
    # measured: 0.061 N at most (cycle 1, the start), 0.008 N at cycle 8
    np.testing.assert_allclose(m2.tangential_force, m.tangential_force, atol=0.1)
    assert abs(m2.tangential_force[-1] - m.tangential_force[-1]) < 0.02
    # measured 0.040 against 0.078 cm at cycle 8: both far below the paper's 0.3 cm
    assert np.all(m2.normal_error < m.normal_error) and m2.normal_error[-1] < 0.7 * m.normal_error[-1]
    assert abs(m2.D_tt[-1] - m.D_tt[-1]) < 0.5  # N s/m: 2.99 against 3.24
    assert r2.meta["learner_stops"] == 0 and not r2.has_nan()


def test_a_learning_rate_that_diverges_for_the_arm_stops_the_learning_safely():
    """phi K_h = 2.4 > 2 on the real diagram: the learner detects the growth, stops with its
    message and returns to its least-error memory; the robot is never driven away."""
    scenario, r, m = _run(mode="assistive", cycles=6, learner="{phi: 0.012, lowpass_harmonics: 0}")
    assert scenario.learner.cycle_factor(200.0) == pytest.approx(1 - 2.4)
    assert r.meta["learner_stops"] == 1
    assert "learning stopped at the end of cycle" in r.meta["learner_stop_message"]
    assert "Lower phi" in r.meta["learner_stop_message"]
    learning = r["learning"][:, 0]
    assert learning[0] == 1.0 and learning[-1] == 0.0
    assert np.abs(r["offset"]).max() <= scenario.learner.max_offset
    assert np.all(np.abs(r["u"]) < 100.0) and not r.has_nan()
    assert np.all(m.normal_error < 0.5)


@pytest.mark.parametrize(
    "data, field",
    [
        ("mode: fast", "mode"),
        ("controller: pid", "controller"),
        ("cycles: 0", "cycles"),
        ("amplitude: 0.5", "amplitude"),
        ("time_step: 0.002", "time_step"),
        ("learner: {desired_force: 1.0}", "learner.desired_force"),
        ("human: {stiffness_x: -1.0}", "stiffness_x"),
        ("impedance: {kp: 0.0}", "kp"),
        ("plant_config: {time_step: 0.0007}", "plant_config.time_step"),
        ("gain: 2", "gain"),
    ],
)
def test_bad_scenario_fields_name_the_field(data, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        LoadHmanPathScenario(data=data)


def test_the_learning_lyapunov_function_follows_the_appendix(assistive, tmp_path):
    """Appendix, eqs. 31-34: J_rt = 1/(2 phi) int (X_dt - X_vt)^2 changes from one cycle to
    the next by -int (1/K_ht - phi/2) Delta f^2 - int e_t Delta f (eq. 33 before the
    appendix lets e_t -> 0); it falls wherever the tracking term is the smaller."""
    scenario, r, m = assistive
    # the logged force is the arm's law at the logged time: K_h (X_hd(t) - X(t)) . m
    human = scenario.human_params
    X_hd = np.array([human.path(t)[0] for t in r["time"]])
    law = human.stiffness_x * np.einsum("ij,ij->i", X_hd - r["X"], r["rotation"][:, :2])
    np.testing.assert_allclose(r["f_ht"], law, atol=1e-9)
    # measured against eq. 33 (the memory low-passed and faded at the wrap: within 6 %,
    # measured 5 %; 0.01 % with lowpass_harmonics 0)
    np.testing.assert_allclose(m.delta_J_rt[1:], m.delta_J_rt_expected[1:], rtol=0.06, atol=5e-6)
    assert np.all(m.J_rt_bound[1:] < 0.0)
    learning_wins = np.abs(m.tracking_term) < -m.J_rt_bound * (1 - 0.5 * scenario.learner.phi * 200.0)
    assert learning_wins[1:].sum() >= 3 and np.all(m.delta_J_rt[learning_wins] < 0.0)
    # cycle 6: the robot lags its reference as much as the reference misses X_vt and J_rt
    # rises (+6.7e-5 N m s, measured), as eq. 33 says it may
    assert m.delta_J_rt[5] > 0.0 and not learning_wins[5]
    assert m.J_rt[-1] < 0.02 * m.J_rt[0]
    files = WriteHmanPathFigures(r, m, tmp_path)
    assert files[1].name == "hman_path_assistive_adaptive_learning.png" and files[1].stat().st_size > 30_000


def test_trials_vary_the_user_reproducibly_within_the_ranges():
    scenario = LoadHmanPathScenario(VARIANTS["trials"])
    assert scenario.study == "trials" and scenario.trials.count == 5
    a, b = TrialScenario(scenario, "zero", 3), TrialScenario(scenario, "zero", 3)
    assert a == b and a != TrialScenario(scenario, "zero", 4) and a != TrialScenario(scenario, "resistive", 3)
    for mode in MODES:
        for trial in range(5):
            s = TrialScenario(scenario, mode, trial)
            assert s.study == "single" and s.mode == mode and s.controller == "adaptive"
            assert 150.0 <= s.human.stiffness_x <= 250.0 and 150.0 <= s.human.stiffness_y <= 250.0
            steps = s.period / s.time_step
            assert 950 <= steps <= 1050 and abs(steps - round(steps)) < 1e-9
            assert s.learner_params.period == pytest.approx(s.period)
            assert abs(s.human.phase + 0.1) <= 0.05 and 15.0 <= s.disturbance.k_d1_x <= 45.0
    with pytest.raises(ValueError, match="trial must be in"):
        TrialScenario(scenario, "zero", 5)
    with pytest.raises(ConfigError, match="trials.count"):
        LoadHmanPathScenario(data="trials: {count: 0}")
    with pytest.raises(ConfigError, match="study"):
        LoadHmanPathScenario(data="study: many")


def test_trial_study_writes_figs_10_to_13_and_the_anova(tmp_path):
    scenario = LoadHmanPathScenario(VARIANTS["trials"], data="cycles: 4\ntrials: {count: 2}")
    summary = RunToFiles(EXPERIMENT, scenario, tmp_path)
    study = MeasureHmanPathTrials(Results.load(tmp_path / "hman_path" / "results_trials.npz"), scenario)
    assert (
        len(study.rows) == 6
        and [row["mode"] for row in study.rows] == ["zero"] * 2 + ["assistive"] * 2 + ["resistive"] * 2
    )
    groups = [study.Values("tangential_force", mode) for mode in MODES]
    assert study.anova["tangential_force"]["p"] == pytest.approx(stats.f_oneway(*groups).pvalue)
    # the modes' desired forces differ by 2-3 N: the trial means separate (measured p < 1e-3)
    assert study.anova["tangential_force"]["p"] < 0.01
    assert groups[1].max() < groups[0].min() < groups[2].min()
    for line in ("one-way ANOVA", "tangential_force (N): F =", "mean +- SD per mode"):
        assert line in summary
    out = tmp_path / "hman_path"
    names = ["trials.csv"] + [f"hman_path_trials_{m}.png" for m in (*MODES, "modes")]
    for name in names:
        assert (out / name).stat().st_size > 1000, name
    with (out / "trials.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6 and float(rows[0]["tangential_force"]) == pytest.approx(
        study.rows[0]["tangential_force"]
    )


@pytest.fixture(scope="module")
def drawn():
    """The diagram built with a Meshcat (nothing simulated): what the recording starts from."""
    from rehab_drake.common.visualization import MakeMeshcat
    from rehab_drake.diagrams.hman_path.diagram import MakeHmanPathDiagram

    scenario = LoadHmanPathScenario(data="cycles: 2")
    meshcat = MakeMeshcat()
    return scenario, meshcat, MakeHmanPathDiagram(scenario, meshcat=meshcat)


def test_the_recording_draws_the_desired_path_where_the_grip_should_go(drawn):
    from rehab_drake.common.visualization import MakeMeshcat
    from rehab_drake.diagrams.hman_path.diagram import DESIRED_PATH, DrawDesiredPath

    scenario, meshcat, built = drawn
    assert meshcat.HasPath(DESIRED_PATH)
    # the line's points: eq. 25's circle (A = 10 cm about X = (A, 0)) at the grip centre's
    # height, one whole cycle (closed)
    points = DrawDesiredPath(MakeMeshcat(), built.path, built.station.kinematics.p_WOrigin, scenario.period)
    origin = built.station.kinematics.p_WOrigin
    centre = origin + [scenario.amplitude, 0.0, 0.0]
    assert points.shape[0] == 3 and points.shape[1] > 100
    np.testing.assert_allclose(points[2], origin[2], atol=1e-12)
    radius = np.linalg.norm(points[:2] - centre[:2, None], axis=0)
    np.testing.assert_allclose(radius, scenario.amplitude, atol=1e-6)
    np.testing.assert_allclose(points[:, 0], origin, atol=1e-9)
    np.testing.assert_allclose(points[:, -1], origin, atol=1e-6)


def test_the_safety_light_sits_in_the_handles_workspace_near_the_user(drawn):
    from rehab_drake.diagrams.hman_path.diagram import SafetyLightPosition
    from rehab_drake.models.hman.kinematics import TABLE_HEIGHT, X_LIMITS, Y_LIMITS

    scenario, meshcat, built = drawn
    assert meshcat.HasPath("/safety/running")
    station = built.station
    origin = station.kinematics.p_WOrigin
    p = SafetyLightPosition(station)
    # over the handle's travel (the joints' limits), above the table, no higher than the grip
    assert X_LIMITS[0] <= p[0] - origin[0] <= X_LIMITS[1] and Y_LIMITS[0] <= p[1] - origin[1] <= Y_LIMITS[1]
    assert TABLE_HEIGHT < p[2] <= origin[2] + 1e-9
    # nearer the seated user (at -x) than the circle's centre, clear of the circle, and on the
    # user's left: away from the right arm (its shoulder on the -y side)
    assert p[0] < origin[0] + scenario.amplitude
    assert np.linalg.norm(p[:2] - origin[:2] - [scenario.amplitude, 0.0]) > scenario.amplitude + 0.05
    assert p[1] > station.body.p_WShoulder("right")[1]


#: What the H-MAN's station and controller share (see ``hman_path.diagram``), by the sizes of
#: the ports; with the supervisor, the first four and the last three.
HMAN_SEAM = {
    "hman.state_estimated": 4,
    "ft_sensor.force": 2,
    "hman.force_commanded": 2,
    "hman.state_reference": 4,
    "hman.state_desired": 4,
    "ft_sensor.force_peak": 1,
    "safety.status": None,  # the supervisor's status_size
}


def _HmanSides(data: str):
    from rehab_drake.diagrams.hman_path.diagram import HmanDesiredPath, MakeHmanController, MakeHmanStation

    scenario = LoadHmanPathScenario(data=data)
    path = HmanDesiredPath(scenario)
    station = MakeHmanStation(scenario, path.value(0.0)[:2, 0])
    controller = MakeHmanController(scenario, path, station.ports, station.workspace, station.status_size)
    return scenario, path, station, controller


def test_the_controller_runs_against_its_station_by_port_name_alone():
    """The H-MAN's station and paper 003's controller (with the stop layer), built apart,
    join by port name alone, with and without the supervisor; a controller that needs what
    the station does not offer (the supervisor's status, of a station without one) does not,
    and the error names the port. Neither side holds the other's systems."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from rehab_drake.diagrams.hman_path.diagram import (
        MakeHmanController,
        MakeHmanPathDiagram,
        MakeHmanStation,
    )
    from rehab_drake.diagrams.seam import CheckSeam, ConnectByPortName

    def Join(station, controller):
        b = DiagramBuilder()
        b.AddSystem(station)
        b.AddSystem(controller)
        return b, ConnectByPortName(b, station, controller)

    for data, shared in (
        ("cycles: 2\nsafety: {enabled: false}", sorted(list(HMAN_SEAM)[:4])),
        ("cycles: 2", sorted(HMAN_SEAM)),
    ):
        scenario, path, station, controller = _HmanSides(data)
        b, joined = Join(station.diagram, controller.diagram)
        assert sorted(joined) == shared
        diagram = b.Build()
        assert CheckSeam(diagram) == shared
        for name in shared:
            side = station.diagram if station.diagram.HasOutputPort(name) else controller.diagram
            size = HMAN_SEAM[name] or station.status_size
            assert side.GetOutputPort(name).size() == size, name
        simulator = Simulator(diagram)
        simulator.AdvanceTo(0.05)  # it runs: the handle set off along the circle
        X = station.diagram.GetOutputPort("hman.state_estimated").Eval(
            station.diagram.GetMyContextFromRoot(simulator.get_context())
        )
        assert 0.0 < np.linalg.norm(X[:2]) < 0.05 and np.all(np.isfinite(X))
        built = MakeHmanPathDiagram(scenario)
        assert CheckSeam(built.diagram) == shared
        assert [built.station_diagram.get_name(), built.controller_diagram.get_name()] == [
            "station",
            "controller",
        ]
    # the station holds the plant and the supervisor, the controller paper 003's systems and
    # the stop layer
    station_side = {type(s).__name__ for s in built.station_diagram.GetSystems()}
    controller_side = {type(s).__name__ for s in built.controller_diagram.GetSystems()}
    simulated = {"MultibodyPlant", "SafetySupervisor"}
    paper = {"PathFrame", "AdaptiveImpedanceController", "PathTrajectoryLearner", "HmanStopLayer"}
    assert simulated <= station_side and not paper & station_side
    assert paper <= controller_side and not simulated & controller_side
    # the supervised controller against a station without the supervisor: no safety.status
    bare = MakeHmanStation(LoadHmanPathScenario(data="cycles: 2\nsafety: {enabled: false}"), [0.0, 0.0])
    controller = MakeHmanController(scenario, path, bare.ports, station.workspace, station.status_size)
    with pytest.raises(ValueError, match=r"controller's input 'safety\.status'"):
        Join(bare.diagram, controller.diagram)
    with pytest.raises(ValueError, match="workspace and status_size"):
        MakeHmanController(scenario, path, bare.ports)
