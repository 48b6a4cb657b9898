"""Fingerprints of every packaged scenario's results, recorded before the skeleton's
refactoring (the station/controller seam, one run contract) so a test can show that no
result moved.

``python tests/baseline.py [--full]`` records them (``tests/data/baseline_short.json``: each
packaged scenario shortened by ``SHORTEN``; with ``--full``, ``tests/data/baseline_full.json``:
the packaged scenarios as they are, minutes of simulation, compared on demand by
``python tests/baseline.py --check --full``; ``--only EXPERIMENT`` checks one experiment's).
A fingerprint holds each array's dtype,
shape and the SHA-256 of its bytes (bitwise identity), its nan-aware sum and absolute sum
(to say how far a moved result moved), and the meta entries that do not depend on the
machine's speed.
"""

import hashlib
import json
import re
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
SHORT_FILE = HERE / "data" / "baseline_short.json"
FULL_FILE = HERE / "data" / "baseline_full.json"

#: Each packaged scenario file (experiment, file name) and the YAML that shortens it for
#: the test: a few seconds of simulation each that still pass through every stage.
SHORTEN = {
    ("knee-self-paced", "knee_self_paced.yaml"): "n_demonstrations: 2\nstage3_duration: 12.0",
    ("knee-self-paced", "knee_identical_attempts.yaml"): "n_demonstrations: 2\nstage3_duration: 12.0",
    ("ankle-ilc", "ankle_ilc.yaml"): "dmp: {repetitions: 1}",
    ("ankle-ilc", "ankle_ilc_heave.yaml"): "dmp: {repetitions: 1}",
    ("ankle-ilc", "ankle_ilc_threshold.yaml"): "dmp: {repetitions: 1}",
    ("ankle-ilc", "ankle_ilc_restore.yaml"): "dmp: {repetitions: 3}",
    ("ankle-ilc", "ankle_ilc_estop.yaml"): "dmp: {repetitions: 2}",
    ("ankle-self-paced", "ankle_self_paced.yaml"): "n_demonstrations: 2\nstage3_duration: 5.0",
    ("ets-marse-vdc", "ets_marse_vdc.yaml"): "duration: 2.0",
    ("ets-marse-vdc", "ets_marse_vdc_band.yaml"): "duration: 1.0",
    ("ets-marse-vdc", "ets_marse_vdc_comparison.yaml"): "duration: 1.0\ncomparison: {subjects: 2}",
    ("ets-marse-vdc", "ets_marse_vdc_wall_mode1.yaml"): "walls: {duration: 4.0}",
    ("ets-marse-vdc", "ets_marse_vdc_wall_mode2.yaml"): "walls: {duration: 7.0}",
    ("hman-path", "hman_path.yaml"): "cycles: 3",
    ("hman-path", "hman_path_trials.yaml"): "cycles: 2\ntrials: {count: 1}",
    ("synthetic-self-paced", "synthetic_self_paced.yaml"): "duration: 5.0",
}

#: Meta entries that measure the machine, not the run.
_MACHINE = re.compile(r"wall|realtime")


def Fingerprint(results) -> dict:
    """The fingerprint of a Results (see the module's docstring)."""
    arrays = {}
    for name, value in sorted(results.items()):
        value = np.ascontiguousarray(value)
        entry = dict(dtype=str(value.dtype), shape=list(value.shape))
        entry["sha256"] = hashlib.sha256(value.tobytes()).hexdigest()
        if value.dtype.kind in "fiub":
            v = value.astype(float)
            entry["sum"] = float(np.nansum(v))
            entry["abs_sum"] = float(np.nansum(np.abs(v)))
        arrays[name] = entry
    meta = {}
    for key, value in sorted(results.meta.items()):
        if _MACHINE.search(key):
            continue
        value = value.item() if hasattr(value, "item") else value
        if isinstance(value, float) and not np.isfinite(value):
            value = repr(value)
        meta[key] = value
    return dict(arrays=arrays, meta=meta)


def Differences(recorded: dict, now: dict) -> list:
    """What ``now`` (a fingerprint) changed of ``recorded``: arrays missing or different,
    meta entries missing or different (arrays and entries ``now`` adds are not changes)."""
    lines = []
    for name, entry in recorded["arrays"].items():
        other = now["arrays"].get(name)
        if other is None:
            lines.append(f"{name}: missing")
        elif other["sha256"] != entry["sha256"]:
            lines.append(
                f"{name}: {entry['dtype']}{entry['shape']} sum {entry.get('sum')} -> "
                f"{other['dtype']}{other['shape']} sum {other.get('sum')}"
            )
    for key, value in recorded["meta"].items():
        if key not in now["meta"]:
            lines.append(f"meta {key}: missing")
        elif now["meta"][key] != value:
            lines.append(f"meta {key}: {value!r} -> {now['meta'][key]!r}")
    return lines


def RunPackaged(experiment_name: str, file_name: str, data=None):
    """The Results of ``experiment_name``'s packaged ``file_name`` with ``data`` over it,
    headless, through the experiment's own run."""
    from rehab_drake.diagrams.registry import GetExperiment

    experiment = GetExperiment(experiment_name)
    scenario = experiment.load_scenario(filename=experiment.scenario_file.parent / file_name, data=data)
    return _Run(experiment_name, scenario)


def _Run(name: str, scenario):
    """The experiment's ``run``, its Results named as they were when the baselines were
    recorded: the ETS-MARSE's as one Results of runs (``<run>__<key>``, ``meta["runs"]``;
    a single run as ``run``), the H-MAN study's rows as ``trials_<column>`` (without the
    machine's ``realtime_factor``)."""
    from rehab_drake.common.results import Results
    from rehab_drake.diagrams.registry import GetExperiment

    r = GetExperiment(name).run(scenario)
    if name == "ets-marse-vdc":
        parts = r.Parts() or {"run": r}
        r = Results.FromParts(parts)
        r.meta["runs"] = r.meta.pop("parts")
    if name == "hman-path" and scenario.study == "trials":
        r = Results({f"trials_{k[len('trial_') :]}": v for k, v in r.items() if k != "trial_realtime_factor"})
    return r


def Record(full: bool) -> dict:
    found = {}
    for (name, file_name), data in SHORTEN.items():
        key = f"{name}:{file_name}"
        print(f"recording {key}{' (full)' if full else ''}", file=sys.stderr, flush=True)
        found[key] = Fingerprint(RunPackaged(name, file_name, None if full else data))
    return found


def main(argv) -> int:
    full = "--full" in argv
    only = argv[argv.index("--only") + 1] if "--only" in argv else None
    path = FULL_FILE if full else SHORT_FILE
    if "--check" in argv:
        recorded = json.loads(path.read_text())
        bad = 0
        for key, fingerprint in recorded.items():
            name, file_name = key.split(":")
            if only is not None and name != only:
                continue
            data = None if full else SHORTEN[(name, file_name)]
            lines = Differences(fingerprint, Fingerprint(RunPackaged(name, file_name, data)))
            bad += bool(lines)
            print(f"{key}: {'identical' if not lines else 'CHANGED'}")
            for line in lines:
                print(f"  {line}")
        return 1 if bad else 0
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(Record(full), indent=1, sort_keys=True) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
