"""Nothing lost (issue 12): atomic result files, and a run interrupted by an exception in a
system still writes what it logged, marked incomplete, as ``results.partial.npz`` (the
signals: ``test_interrupt``)."""

import numpy as np
import pytest

from rehab_drake.cli import main
from rehab_drake.common.results import Results

SHORT = "n_demonstrations: 2\nn_basis: 400\nhealthy_check: false\n"


def test_save_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "r.npz"
    Results({"x": np.arange(5.0)}, meta={"a": 1}).save(path)
    assert oct(path.stat().st_mode & 0o777) != oct(0o600)  # an ordinary file, not mkstemp's

    def broken(f, **arrays):
        f.write(b"PK\x03\x04 half a file")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", broken)
    with pytest.raises(OSError, match="disk full"):
        Results({"x": np.zeros(3)}).save(path)
    # the old file is intact and no temporary file is left behind
    assert np.array_equal(Results.load(path).x, np.arange(5.0)) and Results.load(path).meta == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["r.npz"]


def test_an_exception_in_a_system_saves_the_logs_so_far(tmp_path, monkeypatch, capsys):
    """The supervisor raises 2 s into stage 3: the file holds stage 1 and stage 3 so far."""
    import rehab_drake.systems.safety_supervisor as supervisor_module
    from rehab_drake.systems.safety_supervisor import SafetySupervisor

    stage3_start = 2 * 2152  # two 21.51 s demonstrations, one update per 10 ms

    class Failing(SafetySupervisor):
        calls = 0

        def _update(self, context, discrete_state):
            Failing.calls += 1
            if Failing.calls > stage3_start + 200:
                raise RuntimeError("a system failed")
            super()._update(context, discrete_state)

    monkeypatch.setattr(supervisor_module, "SafetySupervisor", Failing)  # what AddWrenchSupervisor builds
    args = [
        "simulate",
        "knee-self-paced",
        "--out",
        str(tmp_path),
        "--quiet",
        "--no-record",
        "--scenario-text",
        SHORT,
    ]
    assert main(args) == 1  # the run failed: exit 1, one line saying why and where its logs are
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "rehab-drake: error: the run failed: RuntimeError: a system failed"
    )
    assert err[0].endswith(f"partial results in {tmp_path / 'knee_self_paced' / 'results.partial.npz'}")
    assert not (tmp_path / "knee_self_paced" / "results.npz").exists()
    r = Results.load(tmp_path / "knee_self_paced" / "results.partial.npz")
    assert r.incomplete and "RuntimeError: a system failed" in r.meta["error"]
    assert r.meta["interrupted_in"] == "stage3 3"
    assert r.demo_force.shape[0] == 2  # stage 1 complete
    assert 150 < len(r.time) < 300 and r.time[-1] < 3.0  # stage 3 up to the failure
    assert r.phase.shape == r.time.shape and r.wrench.shape == (len(r.time), 6)
    assert len(r.safety) == len(r.time)
