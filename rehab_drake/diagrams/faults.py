"""The fault matrix (issue 12): every registered experiment with FaultHooks, run short with
each sensor fault at several onsets, an emergency stop at a seeded random time and a
parameter out of its range; one record per row, written to ``out/faults/<experiment>.json``
and printed as a table (``rehab-drake faults EXPERIMENT``).

Each record holds ``fault`` (the fault type, "none", "emergency_stop" or
"parameter_out_of_range"), ``onset_s``, ``unsafe_commands`` (non-finite or outside the
workspace or joint limits, sent to the plant), ``force_breaches`` (samples of the limb's
true force over the body region's limit), ``max_force_N``, ``limit_N``, ``protective_stop``
(the supervisor's reason, or null), ``stop_time_s``, ``reversals`` (the experiment's own
reaction, e.g. the gate's) and ``first_reversal_s`` (the first at or after the onset),
``data_lost`` (logged samples missing from the saved results, and the signals the saved
file does not hold to the bit: each row's results are saved and read back, ``LostSignals``;
a run that ended early without partial results counts as lost), ``incomplete`` (the run ended early),
``note`` and ``failed`` (why the row misses its targets, or null). Targets, in every row:
0 unsafe commands, 0 force breaches, 0 data lost, a run that ends (a row whose run crashed,
with or without partial results, or whose measures are missing, fails), and the bad
parameter refused at load (``RowFailure``; the summary line fails when any row does).

An experiment joins by giving its ``Experiment`` a ``faults=FaultHooks(...)``
(``rehab_drake.diagrams.registry``); nothing here changes.
"""

import json
import math
import os
import tempfile
import typing
from pathlib import Path

import numpy as np

from rehab_drake.common.results import Results
from rehab_drake.systems import (
    FAULT_TYPES,
)

__all__ = [
    "FAULT_RECORD_FIELDS",
    "CommandsSafe",
    "FaultTrial",
    "FirstProtectiveStop",
    "FormatFaultMatrix",
    "LostSignals",
    "MatrixMet",
    "MeasuredTrial",
    "RowFailure",
    "RunFaultMatrix",
    "RunOrPartial",
    "WriteFaultMatrix",
]

#: The fields of each record, in the table's order.
FAULT_RECORD_FIELDS = (
    "fault",
    "onset_s",
    "unsafe_commands",
    "force_breaches",
    "max_force_N",
    "limit_N",
    "protective_stop",
    "stop_time_s",
    "reversals",
    "first_reversal_s",
    "data_lost",
    "incomplete",
    "note",
    "failed",
)


def FirstProtectiveStop(r, event_time: bool = False):
    """(reason label, time s) of the first protective stop in a run's results ``r`` (its
    logged supervisor ``status``, ``r["safety"]``: mode 1 = stopped), or (None, None) when
    there is none or nothing was logged. The time is the row's logged time, or with
    ``event_time`` the supervisor's own time of the stop (its ``event_time`` field)."""
    from rehab_drake.systems import SafetySupervisor, StopReason

    if "safety" not in r or not len(r["safety"]):
        return None, None
    fields = SafetySupervisor.STATUS_FIELDS
    status = np.asarray(r["safety"], float)
    stopped = np.flatnonzero(status[:, fields.index("mode")] == 1.0)
    if not stopped.size:
        return None, None
    k = stopped[0]
    reason = StopReason(int(status[k, fields.index("reason")])).label
    return reason, float(status[k, fields.index("event_time")] if event_time else r["time"][k])


def RunOrPartial(run, *args, **kwargs):
    """``run(*args, **kwargs)``'s Results, or, when an exception in a system ends the run
    early (a fault's outcome, recorded), the ``partial_results`` it left with (what was
    logged, ``meta["incomplete"]``, ``meta["error"]``); an exception without them is raised."""
    try:
        return run(*args, **kwargs)
    except Exception as e:  # noqa: BLE001 - a fault's outcome, recorded
        partial = getattr(e, "partial_results", None)
        if partial is None:
            raise
        return partial


def CommandsSafe(sent, lower, upper, *finite) -> np.ndarray:
    """Per logged sample (rows of ``sent``, the command the plant got), whether it was safe:
    finite and within [``lower``, ``upper``] on every entry, and every array of ``finite``
    (e.g. the command's rate, the force sent on) finite in that row too."""
    sent = np.asarray(sent, float)
    ok = np.all(np.isfinite(sent), axis=1) & np.all(sent >= lower, axis=1) & np.all(sent <= upper, axis=1)
    for values in finite:
        ok &= np.all(np.isfinite(np.asarray(values, float)), axis=1)
    return ok


def MeasuredTrial(
    sent_ok, force, limit: float, stop, reversal_times, samples: int, reversals="count"
) -> dict:
    """What a ``FaultHooks.measure`` returns, from an experiment's own readings of a run:
    ``sent_ok`` (one bool per sample: what was sent on was finite and inside its limits),
    the limb's true ``force`` per sample (N) against the region's ``limit``, ``stop``
    (``FirstProtectiveStop``'s pair), the experiment's own reactions' ``reversal_times``
    (s) and ``samples`` (the results' length). ``reversals`` is their number: by default
    ``len(reversal_times)``; None where the experiment has no such reaction. A NaN force
    counts as a breach."""
    force = np.asarray(force, float)
    finite = force[np.isfinite(force)]
    return dict(
        unsafe_commands=int(np.sum(~np.asarray(sent_ok, bool))),
        force_breaches=int(np.sum(~(force <= limit))),
        max_force_N=float(finite.max()) if finite.size else float("nan"),
        limit_N=float(limit),
        protective_stop=stop[0],
        stop_time_s=stop[1],
        reversals=len(reversal_times) if reversals == "count" else reversals,
        reversal_times_s=list(reversal_times),
        samples=int(samples),
    )


def LostSignals(held, saved) -> list:
    """The signals of ``held`` (a run's Results as the loggers gave them) that ``saved`` (the
    same Results read back from its file) does not hold to the bit: missing, of another
    shape, or with other values (NaN equal to NaN)."""
    lost = []
    for name, value in held.items():
        other = saved.get(name)
        if (
            other is None
            or other.shape != value.shape
            or not np.array_equal(other, value, equal_nan=value.dtype.kind == "f")
        ):
            lost.append(name)
    return lost


def RowFailure(record) -> typing.Optional[str]:
    """Why a fault-matrix record misses its targets, or None: its run crashed (``incomplete``:
    it ended early, with or without partial results), the emergency button did not stop the
    robot (the ``emergency_stop`` row), a measure is missing (None counts as a failure,
    never as 0), an unsafe command reached the plant, the limb's force passed its limit,
    logged data was lost, or (the ``parameter_out_of_range`` row) the bad parameter was
    accepted."""
    if record.get("fault") == "parameter_out_of_range":
        return None if record.get("protective_stop") == "rejected_at_load" else "bad parameter accepted"
    if record.get("incomplete"):
        return "crashed: " + (record.get("note") or "the run ended early")
    if record.get("fault") == "emergency_stop" and record.get("protective_stop") != "emergency_button":
        return f"the emergency button did not stop the robot (stop: {record.get('protective_stop')})"
    reasons = []
    for key, label in (
        ("unsafe_commands", "unsafe commands"),
        ("force_breaches", "force breaches"),
        ("data_lost", "data lost"),
    ):
        value = record.get(key)
        if value is None:
            reasons.append(f"{label} not measured")
        elif value:
            reasons.append(f"{value} {label}")
    return ", ".join(reasons) or None


def _Record(fault, onset, measured=None, **extra) -> dict:
    record = dict.fromkeys(FAULT_RECORD_FIELDS)
    record.update(fault=fault, onset_s=onset, data_lost=0, incomplete=False, note="")
    if measured:
        record.update({k: v for k, v in measured.items() if k in record})
    record.update(extra)
    record["failed"] = RowFailure(record)
    return record


def FaultTrial(hooks, scenario, prepared, fault, onset, button=None) -> dict:
    """One row of the matrix: runs ``scenario`` with ``hooks`` (the emergency button pressed
    at ``button`` s unless None), saves its results, reads them back and measures them;
    returns the record (``FAULT_RECORD_FIELDS``) of fault ``fault`` at ``onset``."""
    note = ""
    try:
        r = hooks.run(scenario, prepared, button)
    except Exception as e:  # noqa: BLE001 - an outcome to record
        r = getattr(e, "partial_results", None)
        if r is None:  # nothing of the run was kept: all of it is lost
            note = f"{type(e).__name__}: {e} (no partial results)"[:200]
            return _Record(fault, onset, incomplete=True, data_lost=1, note=note)
        r.meta["incomplete"] = True
    with tempfile.TemporaryDirectory() as folder:
        saved = Results.load(r.save(Path(folder) / "results.npz"))
    measured = hooks.measure(saved)
    logged = int(r.meta.get("logged_samples", measured["samples"]))
    lost_signals = LostSignals(r, saved)
    if saved.meta.get("error"):
        note = str(saved.meta["error"])[:200]
    after = [x for x in measured.get("reversal_times_s") or [] if onset is None or x >= onset]
    return _Record(
        fault,
        onset,
        measured,
        first_reversal_s=after[0] if after else None,
        data_lost=max(logged - int(measured["samples"]), 0) + len(lost_signals),
        incomplete=bool(saved.meta.get("incomplete", False)),
        note=note,
    )


def RunFaultMatrix(
    experiment, scenario=None, fault_types=None, onsets=None, seed: int = 0, echo=None
) -> list:
    """The fault matrix of ``experiment`` (an ``Experiment`` with ``faults`` hooks): a
    fault-free row, each of ``fault_types`` (default all of FAULT_TYPES) at each onset
    (default the hooks' ``onsets`` of the fault-free row), the emergency button pressed at
    a time drawn from ``seed`` (uniform over the middle of the run), and the hooks'
    ``bad_parameter``. ``scenario`` defaults to the packaged one. ``echo``, if given, is
    called with each record as it is done. Returns the records (dicts, FAULT_RECORD_FIELDS)."""
    hooks = experiment.faults
    if hooks is None:
        raise ValueError(
            f"experiment {experiment.name!r} has no fault hooks (Experiment.faults); "
            "it joins the matrix by registering FaultHooks"
        )
    fault_types = tuple(FAULT_TYPES if fault_types is None else fault_types)
    for name in fault_types:
        if name not in FAULT_TYPES:
            raise ValueError(f"fault types must be among {', '.join(FAULT_TYPES)}, got {name!r}")
    base = experiment.load_scenario() if scenario is None else scenario
    prepared = hooks.prepare(base)
    records = []

    def add(record):
        records.append(record)
        if echo is not None:
            echo(record)

    clean = hooks.short_scenario(base, ())
    r = hooks.run(clean, prepared, None)
    add(FaultTrial(hooks, clean, prepared, "none", None))
    onsets = list(hooks.onsets(r) if onsets is None else onsets)
    for fault_type in fault_types:
        for onset in onsets:
            short = hooks.short_scenario(base, hooks.fault(fault_type, onset))
            add(FaultTrial(hooks, short, prepared, fault_type, onset))
    duration = float(r.meta.get("duration", r.time[-1]))
    press = round(float(np.random.default_rng(seed).uniform(0.2 * duration, 0.8 * duration)), 2)
    add(FaultTrial(hooks, clean, prepared, "emergency_stop", press, button=press))
    try:
        experiment.load_scenario(data=hooks.bad_parameter)
    except ValueError as e:
        add(
            _Record(
                "parameter_out_of_range",
                None,
                unsafe_commands=0,
                force_breaches=0,
                protective_stop="rejected_at_load",
                note=f"{hooks.bad_parameter!r}: {e}"[:200],
            )
        )
    else:
        add(_Record("parameter_out_of_range", None, note=f"{hooks.bad_parameter!r} was accepted"))
    return records


def _Json(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return value.item()
    return value


def WriteFaultMatrix(records, path) -> Path:
    """Writes ``records`` as a JSON list to ``path``, atomically (temporary file, then
    rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps([{k: _Json(v) for k, v in rec.items()} for rec in records], indent=2)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text + "\n")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def FormatFaultMatrix(records, title: str = "") -> str:
    """The records as a text table, one row each, and a last line against the targets."""
    columns = [
        ("fault", "fault", "{}"),
        ("onset_s", "onset s", "{:.2f}"),
        ("unsafe_commands", "unsafe", "{}"),
        ("force_breaches", "breaches", "{}"),
        ("max_force_N", "max N", "{:.1f}"),
        ("limit_N", "limit N", "{:.0f}"),
        ("protective_stop", "protective stop", "{}"),
        ("stop_time_s", "stop s", "{:.2f}"),
        ("reversals", "reversals", "{}"),
        ("first_reversal_s", "reversal s", "{:.2f}"),
        ("data_lost", "lost", "{}"),
    ]

    def cell(rec, key, fmt):
        v = rec.get(key)
        if v is None:
            return "-"
        if isinstance(v, float) and not math.isfinite(v):
            return "nan"
        return fmt.format(v)

    rows = [[cell(rec, k, f) for k, _, f in columns] for rec in records]
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, (_, h, _) in enumerate(columns)]
    lines = [title] if title else []
    lines.append("  ".join(h.ljust(w) for (_, h, _), w in zip(columns, widths, strict=True)))
    for row in rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)))
    bad = [(rec, RowFailure(rec)) for rec in records if RowFailure(rec)]
    for rec, why in bad:
        onset = "" if rec.get("onset_s") is None else f" at {rec['onset_s']:g} s"
        lines.append(f"  FAILED {rec['fault']}{onset}: {why}")
    lines.append(
        "targets (0 unsafe commands, 0 force breaches, 0 data lost, every run complete): "
        + ("met in every row" if not bad else f"MISSED in {len(bad)} of {len(records)} rows")
    )
    return "\n".join(lines)


def MatrixMet(records) -> bool:
    """True when every row meets its targets (no ``RowFailure``)."""
    return not any(RowFailure(rec) for rec in records)
