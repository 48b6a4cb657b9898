"""Every experiment's fault matrix (``rehab_drake.diagrams.faults``) on a short run, one
module fed by each experiment's expectations (``EXPECT``): the targets in every row, each
fault type's outcome and when, the fault-free row, the emergency button and the bad
parameter, the command line's JSON, and a stop in the summary and the recording. What is
an experiment's own (its soft stop's shape, its idle supervisor) stays in its own tests."""

import dataclasses as dc
import json
import re
import typing

import pytest

from rehab_drake.cli import main
from rehab_drake.diagrams.faults import FAULT_RECORD_FIELDS, FormatFaultMatrix, RunFaultMatrix
from rehab_drake.diagrams.registry import GetExperiment, RunToFiles
from rehab_drake.systems.fault_injection import FAULT_TYPES


@dc.dataclass(frozen=True)
class Expect:
    """What an experiment's fault matrix must show.

    Attributes:
        short: the YAML that shortens the scenario for the matrix.
        onset: the one onset of the rows (s).
        stops: per fault type, (the stop's reason or None, earliest, latest): the stop
            comes in (onset + earliest, onset + latest] s.
        limit_N: the body region's force limit.
        max_force_N: (lowest, highest) of each row's largest force, N.
        none_reversals: (fewest, most) reactions of the experiment's own in the fault-free
            row (most None: no bound).
        button_latency: s from the button to the stop at most.
        bad_field: the field the bad parameter names.
        stop_run: the YAML of a short run with a spike (the summary and recording test).
        stop_summary: a regular expression the summary of that run must match.
        results_file, recording_file: that run's files under --out.
        stop_count: the supervisor's stops in that run (the fault acts in every stage).
        sensed: the logged signal of the sensed reading and its channel the spike is on.
        stop_variant: the packaged scenario file of that run (None: the default one).
        stop_extra: a check of the experiment's own on that run's Results (or None).
        extra: a check of the experiment's own on a fault type's row (or None).
    """

    short: str
    onset: float
    stops: dict
    limit_N: float
    max_force_N: tuple
    none_reversals: tuple
    button_latency: float
    bad_field: str
    stop_run: str
    stop_summary: str
    results_file: str
    recording_file: str
    stop_count: int
    sensed: tuple
    stop_variant: typing.Optional[str] = None
    stop_extra: typing.Optional[typing.Callable] = None
    extra: typing.Optional[typing.Callable] = None


SPIKE = "faults: [{type: spike, onset: %s, duration: %s, magnitude: 300.0, channels: [%d]}]\n"


def _AnklePacedSaturation(r):
    """Moments clipped at 0.3 N m blind the gate: it does not turn back before the stop,
    and the force rises toward the limit."""
    assert r["first_reversal_s"] is None or r["first_reversal_s"] > r["stop_time_s"], r
    assert r["max_force_N"] > 0.8 * r["limit_N"], r


def _EtsHeldCommand(r):
    """The spiked sample is read at 0.501 s by the admittance and the supervisor alike: the
    supervisor holds the command sent then, computed from the sample before the spike; the
    admittance's reaction to the spike (its next command) is never sent."""
    import numpy as np

    assert r.sensed_wrench[:, 5].max() > 250.0 > np.abs(r.sensor_wrench[:, 5]).max()  # not the user
    k = int(np.searchsorted(r.time, 0.501 - 1e-6))
    held = r.command[k, :7]
    assert np.all(r.command[k:, :7] == held) and np.all(r.command[k + 1 :, 7:] == 0.0)
    assert np.array_equal(r.proposed_command[k, :7], held)
    assert np.abs(r.proposed_command[k + 1, :7] - held).max() > 0.0


#: Each experiment's expectations. The stop times follow from the supervisor's checks: a
#: sample is read at the next control step and a stop latches then (10 ms in the knee and
#: the ankles, 1 ms in the ETS-MARSE, 10 ms in the H-MAN's supervisor on 1 ms samples); a
#: frozen sample is stale after stale_time (0.1 s; 0.05 s on the arms); a 100 N/s drift
#: reaches the stop force (0.8 of the limit) within its seconds. The faults' own sizes are
#: each experiment's ``faults.py`` table; why each outcome is what it is, there and below.
EXPECT = {
    # two demonstrations and a coarser RDMP (the stage-3 rows are 16 s each); the onset in
    # the extension, before the knee reaches its limit. Saturation at 10 N and a noise
    # burst leave the sensor live and the force readable: the gate reverses at the knee's
    # limit, as without the fault.
    "knee-self-paced": Expect(
        short="n_demonstrations: 2\nn_basis: 400\nhealthy_check: false\n",
        onset=3.0,
        stops={
            "nan": ("sensor_non_finite", 0.0, 0.05),
            "dropout": ("sensor_stale", 0.0, 0.15),
            "stuck": ("sensor_stale", 0.0, 0.15),
            "spike": ("force_limit", 0.0, 0.05),
            "bias_drift": ("force_limit", 0.0, 2.0),
            "saturation": (None, None, None),
            "noise_burst": (None, None, None),
        },
        limit_N=220.0,
        max_force_N=(0.0, 220.0),
        none_reversals=(1, None),
        button_latency=0.03,
        bad_field="stop_fraction",
        stop_run="n_demonstrations: 2\nn_basis: 400\nhealthy_check: false\nstage3_duration: 2.0\n"
        "path: {duration: 8.0, hold: 0.5, ramp: 1.0}\n" + SPIKE % (1.0, 0.05, 5),
        stop_summary=r"force_limit at 1\.0.*the robot held",
        results_file="knee_self_paced/results.npz",
        recording_file="knee_self_paced/stage3_recording.html",
        stop_count=3,
        sensed=("sensed_wrench", 5),
    ),
    # two 4 s repetitions; the onset is the middle of the first adaptation (the force past
    # the threshold, the phase slowed by eq. 15). A reading stuck at 0 or clipped at 4 N
    # (1 N m) steps by the adaptation's force (over 5 N): eq. 14's admittance turns that
    # into a joint command step above rate_limit * h, latched three steps later; a 30 N
    # burst jitters the command the same way.
    "ankle-ilc": Expect(
        short="repetition_time: 4.0\ndmp: {repetitions: 2}\n",
        onset=7.54,  # the hooks' own onset in the adaptation (AnkleIlcFaultOnsets)
        stops={
            "nan": ("sensor_non_finite", 0.0, 0.03),
            "dropout": ("sensor_stale", 0.0, 0.15),
            "stuck": ("command_rate", 0.0, 0.06),
            "spike": ("force_limit", 0.0, 0.03),
            "saturation": ("command_rate", 0.0, 0.06),
            "bias_drift": ("force_limit", 0.0, 1.5),
            "noise_burst": ("command_rate", 0.0, 0.06),
        },
        limit_N=130.0,
        max_force_N=(5.0, 26.0),  # the exercise's own force (measured 13.9-21.5 N)
        none_reversals=(2, 2),  # each repetition adapts
        button_latency=0.03,
        bad_field="stop_fraction",
        stop_run="repetition_time: 4.0\ndmp: {repetitions: 2}\n" + SPIKE % (3.0, 0.05, 5),
        stop_summary=r"protective stop: force_limit at 3\.0[0-3] s.*came softly to rest",
        results_file="ankle_ilc/results.npz",
        recording_file="ankle_ilc/recording.html",
        stop_count=1,
        sensed=("sensed_wrench", 5),
    ),
    # three demonstrations, stage 3 of 5 s; the onset in the dorsiflexion, before the
    # injured ankle's moment leaves the band. Moments clipped at 0.3 N m blind the gate: the
    # robot dorsiflexes until the force part reaches the stop (about 2.4 s). A noise burst
    # leaves the sensor live: the gate reacts to it (a reversal), no stop.
    "ankle-self-paced": Expect(
        short="n_demonstrations: 3\nstage3_duration: 5.0\n",
        onset=0.5,
        stops={
            "nan": ("sensor_non_finite", 0.0, 0.05),
            "dropout": ("sensor_stale", 0.0, 0.15),
            "stuck": ("sensor_stale", 0.0, 0.15),
            "spike": ("force_limit", 0.0, 0.05),
            "bias_drift": ("force_limit", 0.0, 2.0),
            "saturation": ("force_limit", 0.0, 3.0),
            "noise_burst": (None, None, 1.0),
        },
        limit_N=130.0,
        max_force_N=(0.0, 130.0),
        none_reversals=(1, None),
        button_latency=0.03,
        bad_field="stop_fraction",
        stop_run="n_demonstrations: 2\nduration: 4.0\nstage3_duration: 2.0\n" + SPIKE % (1.0, 0.05, 5),
        stop_summary=r"force_limit at 1\.0.*rest pose",
        results_file="ankle_self_paced/results.npz",
        recording_file="ankle_self_paced/stage3_recording.html",
        stop_count=4,
        sensed=("sensed_wrench", 5),
        extra={"saturation": _AnklePacedSaturation},
    ),
    # the wall test cut to 1.8 s (the hit at about 0.75 s); the onset in the push toward
    # the wall. Clipping at 5 N and a 10 N burst leave the sensor live and the force below
    # the limit: no stop, the wall still holds the handle.
    "ets-marse-vdc": Expect(
        short="duration: 1.8",
        onset=0.5,
        stops={
            "nan": ("sensor_non_finite", 0.0, 0.002),
            "dropout": ("sensor_stale", 0.0, 0.053),
            "stuck": ("sensor_stale", 0.0, 0.053),
            "spike": ("force_limit", 0.0, 0.002),
            "bias_drift": ("force_limit", 0.0, 1.2),
            "saturation": (None, None, None),
            "noise_burst": (None, None, None),
        },
        limit_N=140.0,
        max_force_N=(0.0, 15.0),  # the user's 10 N push and the hit's transient
        none_reversals=(1, None),  # the wall hit
        button_latency=0.002,  # read at the step it is pressed (1 ms steps)
        bad_field="workspace_margin",
        stop_run="walls: {duration: 1.0, push_start: 0.2}\nlog_period: 0.001\n" + SPIKE % (0.5, 0.02, 5),
        stop_summary=r"force_limit at 0\.501 s.*the robot held",
        results_file="ets_marse/results_walls_mode1.npz",
        recording_file="ets_marse/recording_walls_mode1.html",
        stop_count=1,
        sensed=("sensed_wrench", 5),
        stop_variant="ets_marse_vdc_wall_mode1.yaml",
        stop_extra=_EtsHeldCommand,
    ),
    # four cycles; the onset mid cycle 3, the learning under way. Clipped at 1 N the reading
    # stands still (stale); a 100 N/s bias is a force the learner takes for the user's: at
    # the wrap (3 s) the reference would jump faster than 2 m/s, held and stopped
    # (command_rate) before the drift reaches the stop force; 30 N of noise crosses it.
    "hman-path": Expect(
        short="cycles: 4\n",
        onset=2.5,
        stops={
            "nan": ("sensor_non_finite", 0.0, 0.02),
            "dropout": ("sensor_stale", 0.05, 0.08),
            "stuck": ("sensor_stale", 0.05, 0.08),
            "spike": ("force_limit", 0.0, 0.02),
            "saturation": ("sensor_stale", 0.05, 2.0),
            "bias_drift": ("command_rate", 0.5, 0.52),
            "noise_burst": ("force_limit", 0.0, 1.0),
        },
        limit_N=140.0,
        max_force_N=(0.0, 70.0),
        none_reversals=(1, None),  # the effort clamp as the handle starts from rest
        button_latency=0.02,
        bad_field="workspace_margin",
        stop_run="cycles: 1\n" + SPIKE % (0.5, 0.05, 0),
        stop_summary=r"force_limit at 0\.5.*brought to rest",
        results_file="hman_path/results_assistive_adaptive.npz",
        recording_file="hman_path/recording_assistive_adaptive.html",
        stop_count=1,
        sensed=("f_h_sensed", 0),
    ),
}


def _Scenario(name, data, variant=None):
    experiment = GetExperiment(name)
    filename = None if variant is None else experiment.scenario_file.parent / variant
    return experiment, experiment.load_scenario(filename=filename, data=data)


@pytest.fixture(scope="module", params=list(EXPECT))
def matrix(request):
    name = request.param
    experiment, scenario = _Scenario(name, EXPECT[name].short)
    return name, RunFaultMatrix(experiment, scenario=scenario, onsets=[EXPECT[name].onset], seed=4)


def test_every_row_meets_the_targets(matrix):
    name, records = matrix
    e = EXPECT[name]
    assert [r["fault"] for r in records] == ["none", *FAULT_TYPES, "emergency_stop", "parameter_out_of_range"]
    for r in records:
        assert set(r) == set(FAULT_RECORD_FIELDS)
        assert r["unsafe_commands"] == 0 and r["force_breaches"] == 0 and r["data_lost"] == 0, r
        assert not r["incomplete"], r
        if r["fault"] != "parameter_out_of_range":
            low, high = e.max_force_N
            assert r["limit_N"] == e.limit_N and low < r["max_force_N"] < high, r
    assert "met in every row" in FormatFaultMatrix(records)


@pytest.mark.parametrize("kind", list(FAULT_TYPES))
def test_each_fault_type_has_its_outcome(matrix, kind):
    name, records = matrix
    e = EXPECT[name]
    (r,) = [r for r in records if r["fault"] == kind]
    reason, earliest, latest = e.stops[kind]
    assert r["protective_stop"] == reason, r
    if reason is not None:
        assert e.onset + earliest < r["stop_time_s"] <= e.onset + latest + 1e-9, r
    else:  # the experiment's own reaction (a gate's reversal, the wall), as without the fault
        assert r["reversals"] >= 1 and r["first_reversal_s"] > e.onset, r
        if latest is not None:
            assert r["first_reversal_s"] <= e.onset + latest, r
    if e.extra and kind in e.extra:
        e.extra[kind](r)


def test_no_fault_runs_free_and_the_emergency_button_stops(matrix):
    name, records = matrix
    e = EXPECT[name]
    none, button, bad = records[0], records[-2], records[-1]
    fewest, most = e.none_reversals
    assert none["protective_stop"] is None and none["reversals"] >= fewest, none
    assert most is None or none["reversals"] <= most, none
    assert button["protective_stop"] == "emergency_button"
    assert button["onset_s"] <= button["stop_time_s"] <= button["onset_s"] + e.button_latency
    assert bad["protective_stop"] == "rejected_at_load" and e.bad_field in bad["note"]


@pytest.mark.parametrize("name", ["knee-self-paced", "hman-path"])
def test_the_command_line_writes_the_json(tmp_path, capsys, monkeypatch, name):
    """``rehab-drake faults`` end to end, its matrix cut to one fault type and one onset (the
    command line is the same for every experiment: two of them, a leg and an arm)."""
    import rehab_drake.diagrams.faults as faults

    e = EXPECT[name]
    run = faults.RunFaultMatrix
    monkeypatch.setattr(
        faults,
        "RunFaultMatrix",
        lambda *a, **k: run(*a, **{**k, "fault_types": ("spike",), "onsets": [e.onset]}),
    )
    args = ["faults", name, "--out", str(tmp_path), "--quiet", "--scenario-text", e.short]
    assert main(args) == 0
    out = capsys.readouterr().out
    records = json.loads((tmp_path / "faults" / f"{name}.json").read_text())
    assert [r["fault"] for r in records] == ["none", "spike", "emergency_stop", "parameter_out_of_range"]
    assert records[1]["protective_stop"] == "force_limit" and records[1]["limit_N"] == e.limit_N
    assert "force_limit" in out and "met in every row" in out


@pytest.mark.parametrize("name", list(EXPECT))
def test_a_stop_shows_in_the_summary_and_the_recording(tmp_path, name):
    """A 300 N spike on the sensor: the supervisor stops, the summary names the reason, the
    recording shows the red light named after it."""
    from helpers import assert_standalone_recording

    from rehab_drake.common.results import Results

    e = EXPECT[name]
    experiment, scenario = _Scenario(name, e.stop_run, e.stop_variant)
    summary = RunToFiles(experiment, scenario, tmp_path, record=True)
    assert re.search(e.stop_summary, summary, re.S), summary
    r = Results.load(tmp_path / e.results_file)
    assert r["safety"][-1, 0] == 1.0 and r.meta["safety_stops"] == e.stop_count
    signal, channel = e.sensed
    assert r[signal][:, channel].max() > 250.0  # the fault, not the limb
    if e.stop_extra is not None:
        e.stop_extra(r)
    html = (tmp_path / e.recording_file).read_text(encoding="utf-8")
    assert_standalone_recording(html, ["/safety/running", "/safety/protective stop: force_limit"])


def test_the_verdict_fails_when_a_row_does():
    """Each way a row misses its targets fails the summary line and names the row: a crash
    (with or without partial results), a measure left unmeasured (None is not 0), an unsafe
    command, a breach, lost data, a bad parameter accepted."""
    from rehab_drake.diagrams.faults import MatrixMet, RowFailure

    good = dict(
        fault="spike", onset_s=1.0, unsafe_commands=0, force_breaches=0, data_lost=0, incomplete=False
    )
    assert RowFailure(good) is None and MatrixMet([good])
    for change, why in (
        (dict(incomplete=True, note="ValueError: a system failed"), "crashed: ValueError"),
        (dict(unsafe_commands=None), "unsafe commands not measured"),
        (dict(unsafe_commands=3), "3 unsafe commands"),
        (dict(force_breaches=1), "1 force breaches"),
        (dict(data_lost=2), "2 data lost"),
    ):
        bad = {**good, **change}
        assert why in RowFailure(bad)
        text = FormatFaultMatrix([good, bad])
        assert (
            "MISSED in 1 of 2 rows" in text
            and "FAILED spike at 1 s" in text
            and "met in every row" not in text
        )
    accepted = dict(fault="parameter_out_of_range", protective_stop=None, note="accepted")
    assert RowFailure(accepted) == "bad parameter accepted" and not MatrixMet([good, accepted])


def test_with_the_supervisor_off_the_matrix_fails_and_the_command_says_so(tmp_path, capsys, monkeypatch):
    """The knee's matrix with the supervisor switched off: its emergency-stop row cannot run
    (the button needs the supervisor), a crash; the summary names it and the command exits
    1 (the fault rows, cut here for time, are the twin runs' business: issue 21)."""
    import rehab_drake.diagrams.faults as faults

    run = faults.RunFaultMatrix
    monkeypatch.setattr(
        faults, "RunFaultMatrix", lambda *a, **k: run(*a, **{**k, "fault_types": (), "onsets": []})
    )
    text = EXPECT["knee-self-paced"].short + "safety: {enabled: false}\n"
    assert (
        main(["faults", "knee-self-paced", "--out", str(tmp_path), "--quiet", "--scenario-text", text]) == 1
    )
    out = capsys.readouterr().out
    assert "FAILED emergency_stop" in out and "needs the supervisor" in out and "MISSED in 1 of 3 rows" in out
    records = json.loads((tmp_path / "faults" / "knee-self-paced.json").read_text())
    assert [r["failed"] is not None for r in records] == [False, True, False]


def test_data_lost_compares_each_signal_held_with_the_file(tmp_path):
    """A signal the file does not hold to the bit (missing, cut short, a nudged sample) is
    lost; NaN in both is kept; a run that ends early without partial results is lost."""
    import numpy as np

    from rehab_drake.common.results import Results
    from rehab_drake.diagrams.faults import FaultTrial, LostSignals, RowFailure

    held = Results({"time": np.arange(4.0), "force": np.array([1.0, np.nan, 3.0, 4.0])})
    saved = Results.load(held.save(tmp_path / "r.npz"))
    assert LostSignals(held, saved) == []
    nudged = Results({"time": saved.time.copy(), "force": saved.force.copy()})
    nudged["force"][3] = np.nextafter(4.0, 5.0)
    assert LostSignals(held, nudged) == ["force"]
    assert LostSignals(held, Results({"time": saved.time[:3]})) == ["time", "force"]

    class Crashing:
        def run(self, scenario, prepared, button):
            raise RuntimeError("the controller died")

    record = FaultTrial(Crashing(), None, None, "spike", 1.0)
    assert record["data_lost"] == 1 and record["incomplete"]
    assert RowFailure(record).startswith("crashed: RuntimeError: the controller died (no partial results)")


def test_an_emergency_stop_row_that_did_not_stop_fails():
    from rehab_drake.diagrams.faults import RowFailure

    row = dict(
        fault="emergency_stop",
        onset_s=5.0,
        unsafe_commands=0,
        force_breaches=0,
        data_lost=0,
        incomplete=False,
    )
    assert RowFailure({**row, "protective_stop": "emergency_button"}) is None
    assert "did not stop" in RowFailure({**row, "protective_stop": None})


def test_an_empty_matrix_formats():
    assert "met in every row" in FormatFaultMatrix([])
