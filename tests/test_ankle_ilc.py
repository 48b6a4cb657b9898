"""Paper 001's experiments on the 3-PRS with the foot, through their real builder
(``rehab_drake.diagrams.ankle_ilc``), shortened where the figure allows."""

import numpy as np
import pytest

from rehab_drake.common.config import ConfigError
from rehab_drake.diagrams.ankle_ilc import (
    VARIANTS,
    LoadAnkleIlcScenario,
    MeasureAnkleIlc,
    RunAnkleIlc,
    WriteAnkleIlcFigures,
)
from rehab_drake.diagrams.registry import Experiments
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics


@pytest.fixture(scope="module")
def fig9():
    """Fig. 9: the reference peaks at 17.5 N, threshold 13 N; 8 of its 14 repetitions."""
    scenario = LoadAnkleIlcScenario(VARIANTS["fig9"], data="dmp: {repetitions: 8}")
    r = RunAnkleIlc(scenario)
    return scenario, r, MeasureAnkleIlc(r, scenario)


def test_fig9_first_repetitions_pass_the_threshold_then_a_whole_one_stays_under(fig9, tmp_path):
    scenario, r, m = fig9
    assert r.meta["finished"] and len(m.duration) == 8
    fz = m.peak_force[:, 0]
    # the reference's peak force (17.5 N without adaptation) less the admittance term:
    # measured 16.8 N in the first repetition
    assert 16.0 < fz[0] < 17.5
    assert m.passed[0] and m.passed[1] and fz[0] > 13.0
    assert m.first_under is not None and m.first_under <= 13  # within the paper's 14
    assert np.all(m.passed[: m.first_under]) and not np.any(m.passed[m.first_under :])
    assert np.all(fz[m.first_under :] < 13.0)
    # while adapting the force falls by eq. 25's ratio 1 / (1 + K_s K) = 1 / 1.05 (G = 1 at
    # the exercise's frequency; K_s = 500 N/m, K = 1e-4 m/N): measured 0.951-0.953
    ratios = fz[1 : m.first_under] / fz[: m.first_under - 1]
    np.testing.assert_allclose(ratios[1:], 1 / 1.05, rtol=0.01)
    # the offset grows, the phase stops less each time, the repetitions get shorter
    assert np.all(np.diff(m.peak_offset[: m.first_under + 1, 0]) > 0)
    assert np.all(np.diff(m.peak_error_norm[: m.first_under + 1]) < 0)
    assert np.all(np.diff(m.duration[: m.first_under + 1]) < 0)
    np.testing.assert_allclose(m.duration[m.first_under], scenario.repetition_time, atol=0.05)
    # the exercise keeps its shape while its range shrinks
    assert np.all(np.abs(r["q_c"][:, 1:] - Ankle3PrsKinematics().home_pose[1:]) < 1e-3)
    # Table 2: the joints track their command within 1 mm RMSE (paper: 3.4-4.1 mm)
    assert np.all(m.tracking.rmse < 1e-3)
    for name in (
        "ilc_faults",
        "ilc_clips",
        "workspace_clamps",
        "command_faults",
        "dmp_faults",
        "estop_faults",
    ):
        assert r.meta[name] == 0, name
    assert not r.has_nan()
    files = WriteAnkleIlcFigures(r, m, tmp_path)
    assert {f.name for f in files} == {"ankle_ilc_adaptation.png", "ankle_ilc_tracking.png"}
    assert all(f.stat().st_size > 20_000 for f in files)


@pytest.fixture(scope="module")
def estop():
    """Figs. 14-15 shortened: two 6 s repetitions, the button held 4-7 s."""
    scenario = LoadAnkleIlcScenario(
        VARIANTS["fig14"],
        data="repetition_time: 6.0\ndmp: {repetitions: 2}\nbutton_presses: [{start: 4.0, end: 7.0}]",
    )
    r = RunAnkleIlc(scenario)
    return scenario, r


def test_emergency_stop_goes_softly_to_rest_and_back_and_the_exercise_resumes(estop, tmp_path):
    scenario, r = estop
    t, home = r["time"], Ankle3PrsKinematics().home_pose
    assert r.meta["finished"]
    # the exercise's phase is held while the button is pressed ...
    held = (t > 4.05) & (t < 7.0)
    assert np.ptp(r["phase"][held, 0]) < 1e-12
    # ... and the platform comes to rest (heave 0.3 m, roll = pitch = 0) before the release
    at = np.flatnonzero(t < 7.0)[-1]
    assert np.abs(r["pose"][at] - home).max() < 2e-3
    assert np.abs(r["pose"][np.flatnonzero(t < 4.0)[-1]] - home).max() > 0.02  # it was away
    # the command never jumps: bounded velocity and jerk around the presses
    h = t[1] - t[0]
    q = r["joint_command"]
    assert np.abs(np.diff(q, axis=0)).max() / h < 0.1
    jerk = np.abs(np.diff(q, n=3, axis=0)).max() / h**3
    # measured 40 m/s^3 at the boundary of the two repetitions (the new offset takes over),
    # 27 at the exercise's start and under 20 around the press and the release
    assert jerk < 60.0, jerk
    # the exercise resumes from the phase it left and finishes its two repetitions
    after = t > 7.0
    assert r["phase"][after, 0].min() < r["phase"][held, 0][0]
    modes = set(np.unique(r["estop_mode"]))
    assert {0, 1, 2, 3} <= modes and 4 not in modes
    assert r["estop_mode"][-1] == 0
    files = WriteAnkleIlcFigures(r, MeasureAnkleIlc(r, scenario), tmp_path)
    assert "ankle_ilc_estop.png" in {f.name for f in files}


def test_button_never_released_keeps_the_platform_at_rest_and_the_run_ends():
    scenario = LoadAnkleIlcScenario(
        data="repetition_time: 4.0\ndmp: {repetitions: 1}\nbutton_presses: [{start: 2.0, end: 1.0e6}]\n"
        "max_duration: 8.0"
    )
    r = RunAnkleIlc(scenario)
    assert not r.meta["finished"] and r.meta["simulated_s"] == pytest.approx(8.0)
    late = r["time"] > 6.5
    assert np.abs(r["pose"][late] - Ankle3PrsKinematics().home_pose).max() < 1e-3
    assert np.all(r["nu"][late, 0] == 0.0) and r.meta["estop_faults"] == 0


def test_threshold_below_the_resting_force_is_a_clear_error():
    """Without the tare the foot's weight (about 40 N on the heave axis) sits on the sensor at
    rest: a 13 N threshold is below it, and the memory refuses to start."""
    scenario = LoadAnkleIlcScenario(
        data="repetition_time: 4.0\ndmp: {repetitions: 1}\nsensor: {tare: false}\n"
        "ilc: {threshold: [13.0, 3.0, 1.5]}"
    )
    with pytest.raises(RuntimeError, match=r"threshold\[0\] = 13.0 is below the force error at rest"):
        RunAnkleIlc(scenario)


@pytest.mark.parametrize(
    "text, match",
    [
        ("amplitude: [0.3, 0.0, 0.0]", r"amplitude\[0\]"),
        ("amplitude: [0.01, 0.0]", "amplitude must be 3 numbers"),
        ("button_presses: [{start: 5.0, end: 2.0}]", r"button_presses\[0\]"),
        (
            "button_presses: [{start: 1.0, end: 5.0}, {start: 4.0, end: 6.0}]",
            r"button_presses\[1\] must start after",
        ),
        ("ilc: {gain: [1.0e-4, 1.0e-3]}", "one entry per degree of freedom"),
        ("ilc: {threshold: [-1.0, 3.0, 1.5]}", r"threshold\[0\]"),
        ("sensor: {tare_start: 2.0}", "settle_time"),
        ("plant_config: {time_step: 0.003}", "must divide"),
        ("dmp: {repetitions: 0}", "repetitions"),
        ("ilc: {alpha_x: 3.0}", "alpha_x"),
    ],
)
def test_bad_scenarios_name_the_field(text, match):
    with pytest.raises(ConfigError, match=match):
        LoadAnkleIlcScenario(data=text)


def test_registered_and_every_packaged_scenario_loads():
    experiment = Experiments()["ankle-ilc"]
    assert experiment.scenario_file == VARIANTS["fig10"]
    for path in VARIANTS.values():
        scenario = LoadAnkleIlcScenario(path)
        assert scenario.dmp.repetitions >= 5
    assert LoadAnkleIlcScenario(VARIANTS["fig14"]).button_presses[1].end == 53.0


def test_an_offset_that_would_leave_the_workspace_is_clamped_and_counted():
    """An offset carried in from elsewhere (phi_z = chi, clipped to 0.5 m) would put
    the platform past its stroke: the workspace command clamps it to the edge and counts it,
    and no unreachable pose is ever commanded."""
    from pydrake.systems.analysis import Simulator

    from rehab_drake.diagrams.ankle_ilc import MakeAnkleIlcDiagram

    scenario = LoadAnkleIlcScenario(
        data="repetition_time: 4.0\ndmp: {repetitions: 1}\nilc: {max_correction: [0.5, 0.2, 0.2]}"
    )
    built = MakeAnkleIlcDiagram(scenario)
    sim = Simulator(built.diagram)
    root = sim.get_mutable_context()
    ilc_context = built.ilc.GetMyMutableContextFromRoot(root)
    weights = built.ilc.GetWeights(ilc_context)
    weights[:, 0] = 1.0  # phi_z(chi) = chi (the kernels sum to one): up to +1 m, clipped at 0.5
    built.ilc.SetWeights(ilc_context, weights)
    sim.AdvanceTo(4.0)
    command_context = built.command.GetMyContextFromRoot(root)
    assert built.command.GetClampCount(command_context) > 0
    poses = built.loggers["pose_command"].FindLog(root).data().T
    wanted = built.loggers["q_c"].FindLog(root).data().T
    kin = Ankle3PrsKinematics()
    assert wanted[:, 0].max() > 0.6  # the memory asked for more than the stroke allows
    for pose in poses[::5]:
        kin.inverse(pose)  # reachable: raises otherwise
    assert poses[:, 0].max() <= 0.55 + 1e-9
    joints = built.loggers["joint_command"].FindLog(root).data().T
    assert np.all(joints <= 0.25 + 1e-9) and np.all(np.isfinite(joints))


def test_button_pressed_at_t_0_starts_the_exercise_when_released():
    scenario = LoadAnkleIlcScenario(
        data="repetition_time: 4.0\ndmp: {repetitions: 1}\nbutton_presses: [{start: 0.0, end: 3.0}]"
    )
    r = RunAnkleIlc(scenario)
    assert r.meta["finished"] and r.meta["estop_faults"] == 0 and not r.has_nan()
    t = r["time"]
    before = t < 3.0
    assert np.abs(r["pose"][before] - Ankle3PrsKinematics().home_pose).max() < 1e-3
    assert np.all(r["phase"][before, 0] == 1.0)  # held until the release
    assert r["phase"][-1, 0] < 0.14  # then the repetition runs to its end
