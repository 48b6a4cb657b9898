"""Paper 002's experiments on the ETS-MARSE (``rehab_drake.diagrams.ets_marse_vdc``) through
the real builder, shortened where the check allows, and the user's arm mass
(``rehab_drake.limbs.arm_mass``)."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from rehab_drake.common.config import ConfigError, ConfigToYaml
from rehab_drake.diagrams.ets_marse_vdc import (
    EXPERIMENT,
    SCENARIO_FILE,
    VARIANTS,
    EtsMarseVdcRuns,
    EtsMarseVdcScenario,
    FormatComparisonTable,
    LoadEtsMarseVdcScenario,
    MakeEtsMarseVdcController,
    MakeEtsMarseVdcDiagram,
    MakeEtsMarseVdcStation,
    MeasureEtsMarseVdc,
    RunEtsMarseVdc,
)
from rehab_drake.diagrams.registry import Experiments, RunToFiles
from rehab_drake.diagrams.seam import CheckSeam, ConnectByPortName
from rehab_drake.limbs.arm_mass import ArmMassParams, ArmSegmentInertias, SampleArmScales, SetArmMass
from rehab_drake.models import AddRobot

#: a shorter square (1 s a side): the checks hold at this speed too
SHORT_SQUARE = "square: {segment_time: 1.0, approach_time: 1.0, hold_time: 0.2}"


def _load(variant, *lines):
    return LoadEtsMarseVdcScenario(VARIANTS[variant], data="\n".join(lines) if lines else None)


def _measure(scenario):
    results = RunEtsMarseVdc(scenario)
    return EtsMarseVdcRuns(results), MeasureEtsMarseVdc(results, scenario)


def test_packaged_yaml_is_the_defaults_variants_load_and_the_experiment_is_registered():
    assert ConfigToYaml(LoadEtsMarseVdcScenario()) == ConfigToYaml(EtsMarseVdcScenario())
    assert Experiments()["ets-marse-vdc"].scenario_file == SCENARIO_FILE
    kinds = {name: _load(name) for name in VARIANTS}
    assert kinds["fig10"].experiment == "passive"
    assert kinds["fig11_13"].experiment == "band" and kinds["fig11_13"].arm.body_mass == 0.0
    assert (kinds["fig14"].walls.mode, kinds["fig15"].walls.mode) == (1, 2)
    assert kinds["comparison"].experiment == "comparison"


def _join(station_scenario, controller_scenario, controller=None):
    """The station of ``station_scenario`` and the controller of ``controller_scenario``
    (inner loop ``controller``), each built alone, added to one builder and joined by port
    name: (builder, station, controller, the names joined)."""
    station = MakeEtsMarseVdcStation(station_scenario, controller)
    control = MakeEtsMarseVdcController(controller_scenario, controller)
    b = DiagramBuilder()
    b.AddSystem(station.diagram)
    b.AddSystem(control.diagram)
    return b, station, control, ConnectByPortName(b, station.diagram, control.diagram)


def test_the_controller_runs_against_its_station_by_port_name_alone():
    """Paper 002's controller, built without the station (on its own model of the robot),
    joins the station by port name alone: the command out and the safe command back across
    the supervisor, the torque out, the walls' phase to the scripted user; a controller that
    needs a port the station lacks does not join, and the error names it."""
    walls = _load("fig14")
    b, station, control, joined = _join(walls, walls)
    shared = [
        "ets_marse.position",
        "ets_marse.position_commanded",
        "ets_marse.state_estimated",
        "ets_marse.torque",
        "ets_marse.velocity",
        "ft_sensor.wrench",
        "walls.phase",
    ]
    assert sorted(joined) == shared and CheckSeam(b.Build()) == shared
    ports = [station.diagram.get_output_port(i) for i in range(station.diagram.num_output_ports())]
    sizes = {port.get_name(): port.size() for port in ports}
    assert sizes == {
        "ets_marse.position_commanded": 14,  # [q; qdot], the supervisor's safe command
        "ets_marse.state_estimated": 14,
        "ft_sensor.wrench": 6,  # the user's [m; f] at the grip, frame 0
        "safety.status": station.supervisor.status_size,
    }
    # the controller computes on a model of its own, never the simulated plant, and agrees
    # with the station on the start to the bit
    assert not any(isinstance(s, MultibodyPlant) for s in control.diagram.GetSystems())
    assert control.model.plant is not station.parts.plant
    assert np.array_equal(control.q0, station.q0)
    # the packaged runs' diagrams are the two sides joined so; with the planner the
    # acceleration crosses both ways
    built = MakeEtsMarseVdcDiagram(_load("fig10"))
    assert "ets_marse.acceleration_commanded" in CheckSeam(built.diagram)
    assert built.station_diagram.get_name() == "station"
    assert built.controller_diagram.get_name() == "controller"
    # the band's controller reads the sensor, which the passive station has not
    with pytest.raises(ValueError, match=r"controller's input 'ft_sensor\.wrench'"):
        _join(_load("fig10"), _load("fig11_13"))
    # VDC takes the planner's acceleration, which the PID's station does not pass on
    with pytest.raises(ValueError, match=r"controller's input 'ets_marse\.acceleration_commanded'"):
        _join(_load("fig10", "controller: pid"), _load("fig10"))


def test_arm_mass_is_winter_segments_on_links_3_5_7_and_replaces_itself():
    plant = MultibodyPlant(1e-3)
    robot = AddRobot(plant, "ets_marse")
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    robot_mass = plant.CalcTotalMass(ctx)
    segments = ArmSegmentInertias(ArmMassParams(body_mass=75.0))
    assert sorted(segments) == ["link_3", "link_5", "link_7"]
    masses = {k: M.get_mass() for k, M in segments.items()}
    assert masses == pytest.approx({"link_3": 2.1, "link_5": 1.2, "link_7": 0.45})
    assert all(M.IsPhysicallyValid() for M in segments.values())
    # the centres of mass lie on the segments: upper arm and forearm along -z to the joint
    # at the link's origin, the hand along +x7
    assert -0.3255 < segments["link_3"].get_com()[2] < 0 and -0.2555 < segments["link_5"].get_com()[2] < 0
    assert segments["link_7"].get_com()[0] > 0
    SetArmMass(plant, ctx, robot, ArmMassParams(scale=1.3))
    SetArmMass(plant, ctx, robot, ArmMassParams(scale=0.7))  # replaces, not adds
    assert plant.CalcTotalMass(ctx) == pytest.approx(robot_mass + 0.7 * 3.75)
    SetArmMass(plant, ctx, robot, ArmMassParams(body_mass=0.0))
    assert plant.CalcTotalMass(ctx) == pytest.approx(robot_mass)
    assert plant.CalcTotalMass(plant.CreateDefaultContext()) == pytest.approx(robot_mass)
    scales = SampleArmScales(0, 50, 0.3)
    assert np.all((scales >= 0.7) & (scales <= 1.3)) and np.array_equal(scales, SampleArmScales(0, 50, 0.3))


def test_fig10_passive_square_tracks_within_a_fraction_of_a_millimetre():
    scenario = _load("fig10", SHORT_SQUARE)
    runs, m = _measure(scenario)
    v = m.values
    # measured, 1 s sides with the 75 kg adult's arm: RMS 0.066 mm, largest 0.175 mm (2 s
    # sides, the packaged run: RMS 0.042 mm, largest 0.109 mm)
    assert v["rms_error"] < 0.2e-3 and v["max_error"] < 0.5e-3
    r = runs["run"]
    assert r.meta["vdc_faults"] == 0 and r.meta["vdc_saturated"] == 0
    assert not r.has_nan()
    # the run reaches every corner of Table 2
    from rehab_drake.models.ets_marse.exercises import TABLE2_POINTS

    for corner in TABLE2_POINTS:
        assert np.min(np.linalg.norm(r["p"] - corner, axis=1)) < 1e-3


def test_figs11_13_band_deflects_the_square_and_low_help_deflects_less():
    # the first 4 s: the approach to A and most of side A-B
    scenario = _load("fig11_13", "duration: 4.0")
    runs, m = _measure(scenario)
    v = m.values
    # eq. 26 with K larger in the "low help" set: the smaller deflection with low help (the
    # paper's labels say the opposite of the law; measured over the whole packaged run:
    # 69.6 vs 65.7 mm RMS, over these 4 s 42.2 vs 41.4 mm), the band's force alike in both
    assert v["low_deflection_rms"] < v["high_deflection_rms"]
    assert v["high_force_max"] == pytest.approx(v["low_force_max"], rel=0.05)
    assert 5.0 < v["high_force_max"] < 20.0  # the band's 9-16 N at the handle
    assert 0.01 < v["high_deflection_rms"] < 0.1
    # the inner loop follows the admittance's command within about 1 cm: VDC has no
    # integral action and the band pulls with up to 16 N (measured: 8.5 mm at most)
    assert v["high_command_error_max"] < 0.012 and v["low_command_error_max"] < 0.012
    assert runs["high"].meta["admittance_limit_steps"] == 0


def test_fig14_wall_mode1_holds_the_handle_at_the_wall_whatever_the_force():
    scenario = _load("fig14", "walls: {mode: 1, duration: 4.0, push_start: 0.5}")
    runs, m = _measure(scenario)
    r, v = runs["run"], m.values
    # the command never passes the wall; the handle, pushed with the user's full 10 N, by
    # the inner loop's error (measured: 5.6 mm at the hit, 4.3-5.5 mm held)
    assert v["max_command_penetration"] <= 1e-9
    assert v["max_penetration"] < 8e-3
    assert v["hits"] >= 1 and v["max_user_force"] == pytest.approx(10.0, abs=0.2)
    held = r["time"] > v["first_hit_time"] + 0.5
    assert np.all(r["phase"][held] == 1) and np.all(np.abs(r["wall_distance"][held]) < 8e-3)
    # before the push the payload-compensated sensor reads no force and the handle stays
    before = r["time"] < 0.5
    assert np.abs(r["wrench"][before]).max() < 0.05
    assert np.linalg.norm(r["p"][before] - scenario.walls.line_start, axis=1).max() < 1e-3


def test_the_wall_run_writes_its_figure_and_meshcat_recording(tmp_path):
    scenario = _load("fig14", "walls: {mode: 1, duration: 1.0, push_start: 0.2}")
    RunToFiles(EXPERIMENT, scenario, tmp_path, record=True)
    out = tmp_path / "ets_marse"
    html = (out / "recording_walls_mode1.html").read_text()
    assert len(html) > 1_000_000 and "meshcat" in html.lower()
    assert (out / "fig14_wall_mode1.png").stat().st_size > 10_000


def test_fig15_wall_mode2_stops_returns_and_waits_3_2_3_seconds(tmp_path):
    scenario = _load("fig15", "walls: {mode: 2, duration: 9.5, push_start: 0.3}")
    text = RunToFiles(EXPERIMENT, scenario, tmp_path, record=False)
    out = tmp_path / "ets_marse"
    assert (out / "fig15_wall_mode2.png").stat().st_size > 10_000
    assert (out / "results_walls_mode2.npz").exists() and "stopped_time" in text
    from rehab_drake.common.results import Results

    r = Results.load(out / "results_walls_mode2.npz")
    m = MeasureEtsMarseVdc(r, scenario).values
    # the phases at the log period (10 ms)
    assert m["stopped_time"] == pytest.approx(3.0, abs=0.011)
    assert m["return_time"] == pytest.approx(2.0, abs=0.011)
    assert m["wait_time"] == pytest.approx(3.0, abs=0.011)
    # the handle ends the return at the projection of the hit point on the line
    line_y = scenario.walls.line_start[1]
    assert r["reset_point"][1] == pytest.approx(line_y, abs=1e-9) and m["reset_error"] < 1e-3
    assert m["max_penetration"] < 8e-3 and m["max_command_penetration"] <= 1e-9
    # no push from the user in the phases: only a relaxed hand's damping, being moved
    assert m["user_force_during_phases_max"] < 6.0


def test_controller_comparison_has_one_row_per_subject_and_controller():
    scenario = _load("comparison", SHORT_SQUARE, "comparison: {subjects: 2, spread: 0.3}")
    runs, m = _measure(scenario)
    assert len(m.table) == 2 * 3 and len(FormatComparisonTable(m).splitlines()) == 1 + 6
    assert {(row[0], row[2]) for row in m.table} == {
        (s, c) for s in (0, 1) for c in scenario.comparison.controllers
    }
    rms = {(row[0], row[2]): row[3] for row in m.table}
    # measured (6 subjects, 2 s sides): RMS VDC 0.039-0.048 mm, PID 0.28-0.40 mm,
    # computed torque 0.72-2.5 mm (0.10 mm with the exact arm): VDC tracks best for each
    for s in (0, 1):
        assert rms[(s, "vdc")] < rms[(s, "pid")] and rms[(s, "vdc")] < rms[(s, "computed_torque")]
        assert rms[(s, "vdc")] < 0.2e-3
    assert m.values["vdc_std"] >= 0 and "pid_std_over_vdc" in m.values


@pytest.mark.parametrize(
    "line, field",
    [
        ("walls: {offset: -0.1}", "walls.offset"),
        ("controller: lqr", "controller"),
        ("comparison: {subjects: 0}", "comparison.subjects"),
        ("arm: {scale: 2.0}", "arm.scale"),
        ("vdc: {lambda_gain: 0.0}", "lambda_gain"),
        ("high_help: {time_step: 0.002}", "high_help.time_step"),
        ("admittance_units: furlong", "admittance_units"),
    ],
)
def test_a_field_out_of_range_names_the_field(line, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        LoadEtsMarseVdcScenario(data=line)


def test_a_wall_that_the_line_crosses_is_refused():
    # the line's end 15 cm to the right of its start: through the wall 10 cm to the right
    with pytest.raises(ConfigError, match="crossed or touched by the path"):
        LoadEtsMarseVdcScenario(data="walls: {line_end: [0.45, 0.10, 0.32]}")


def test_a_sweeps_saved_results_hold_every_run_of_the_experiment(tmp_path):
    """RunMetrics(results_path=...) (what ``rehab-drake sweep --save-results`` calls) saves
    one file: the single run as it is, the band's two runs as parts of one."""
    from rehab_drake.common.results import Results
    from rehab_drake.diagrams.registry import RunMetrics

    passive = LoadEtsMarseVdcScenario(data="duration: 0.5")
    metrics = RunMetrics(EXPERIMENT, passive, results_path=tmp_path / "passive.npz")
    single = Results.load(tmp_path / "passive.npz")
    assert "parts" not in single.meta and len(single.time) == len(RunEtsMarseVdc(passive).time)
    assert all(isinstance(v, float) for v in metrics.values())
    band = LoadEtsMarseVdcScenario(data="{experiment: band, duration: 0.5}")
    RunMetrics(EXPERIMENT, band, results_path=tmp_path / "band.npz")
    runs = Results.load(tmp_path / "band.npz").Parts()
    fresh = EtsMarseVdcRuns(RunEtsMarseVdc(band))
    assert set(runs) == {"high", "low"}
    for name, r in fresh.items():
        assert set(runs[name]) == set(r) and runs[name].meta["help"] == r.meta["help"]
        for key in r:
            np.testing.assert_array_equal(runs[name][key], r[key])
