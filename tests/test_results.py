"""Results: named arrays that save to ``.npz`` and load back, a run of several parts as one
(``FromParts`` / ``Parts``), and a GMR kept in a run's Results (``GmrModel.to_arrays`` /
``from_arrays``)."""

import numpy as np
import pytest

from rehab_drake.common.results import Results
from rehab_drake.learning.gmr import GmrModel, fit_gmr


def test_parts_round_trip_through_the_file(tmp_path):
    high = Results({"time": np.arange(3.0), "p": np.ones((3, 2))}, meta={"help": "high"})
    low = Results({"time": np.arange(4.0)}, meta={"help": "low"})
    joined = Results.FromParts({"high": high, "low": low}, meta={"incomplete": True, "parts": "x"})
    assert joined.meta["parts"] == "high,low"  # a meta entry cannot change the part list
    back = Results.load(joined.save(tmp_path / "r.npz"))
    parts = back.Parts()
    assert list(parts) == ["high", "low"] and back.meta["incomplete"]
    np.testing.assert_array_equal(parts["high"]["p"], high["p"])
    assert parts["low"].meta == {"help": "low"} and Results(high).Parts() == {}


def test_names_that_would_not_load_back_are_refused():
    with pytest.raises(ValueError, match="must not start with 'meta__'"):
        Results({"meta__x": np.zeros(2)})
    with pytest.raises(ValueError, match="other than 'meta'"):
        Results.FromParts({"meta": Results({"time": np.zeros(2)})})
    with pytest.raises(ValueError, match="identifiers"):
        Results.FromParts({"a__b": Results()})


def test_a_gmr_kept_in_the_results_predicts_bit_for_bit(tmp_path):
    x = np.linspace(1.0, 0.1, 400)
    f = np.sin(4 * x) + 0.01 * np.random.default_rng(1).standard_normal(400)
    gmr = fit_gmr(x, f, n_components=4)
    r = Results({f"gmr_{k}": v for k, v in gmr.to_arrays().items()})
    r = Results.load(r.save(tmp_path / "g.npz"))
    again = GmrModel.from_arrays(r.gmr_weights, r.gmr_means, r.gmr_covariances)
    for a, b in zip(gmr.predict(x), again.predict(x), strict=True):
        np.testing.assert_array_equal(a, b)
    assert gmr.predict(0.5) == again.predict(0.5)
    bad = gmr.to_arrays()
    with pytest.raises(ValueError, match="weights must be finite, > 0 and sum to 1"):
        GmrModel.from_arrays(-bad["weights"], bad["means"], bad["covariances"])
    with pytest.raises(ValueError, match="finite"):
        GmrModel.from_arrays(bad["weights"], bad["means"] * np.nan, bad["covariances"])
