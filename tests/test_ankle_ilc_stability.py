"""Paper 001's learning stability (section 4.8, eqs. 20-26) on the measured heave loop
(rehab_drake/diagrams/ankle_ilc/stability.py), and the saved notebook's prediction against
its Fig. 9-like run (notebooks/ankle_ilc_stability.ipynb).

Measured here (0.1-50 Hz): K_s = 499.9 N/m (the foot's knee support, 500 N/m), G(1) = 1.000;
with the scenario's 1 Hz low-pass the admittance loop is stable up to K = 5.3e-4 m/N (K L
reaches -1 at 39 Hz) and eq. 26 as printed fails at every gain (max |1 / (1 + K L)| = 1.23 at
K = 1e-4, 1.60 at 2e-4, near 39 Hz, and above 1 from 0.8 Hz on); with eq. 23's kernel fit Q it
holds (max |Q / (1 + K L)| = 0.996 and 0.998, near 0.9 Hz). Unfiltered, the admittance loop is
unstable above K = 1.75e-5 m/N (40 Hz).
"""

import dataclasses as dc
import math
import re
from pathlib import Path

import nbformat
import numpy as np
import pytest

from rehab_drake.diagrams.ankle_ilc import stability as st
from rehab_drake.systems.ilc import IlcOffsetParams

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "ankle_ilc_stability.ipynb"
#: The memory's heave gains the analysis is checked at: its default and 2e-4 m/N.
GAINS = sorted({IlcOffsetParams().gain[0], 2.0e-4})


@pytest.fixture(scope="module")
def scenario():
    return st.AnalysisScenario()


@pytest.fixture(scope="module")
def measured(scenario):
    """The heave loop at 0.1-50 Hz: one 10 s multisine period (17.5 s simulated, 3-5 s)."""
    return st.MeasureHeaveLoop(scenario, st.FrequencyGrid(lowest=0.1, log_points=20, spacing_hz=0.5))


@pytest.fixture(scope="module")
def kernel_fit(scenario, measured):
    return st.KernelFitResponse(measured.frequencies, scenario.ilc, scenario.repetition_time)


def test_the_static_stiffness_is_the_knee_support(measured, scenario):
    assert scenario.foot.knee_vertical_stiffness == 500.0
    assert measured.static_stiffness == pytest.approx(500.0, rel=0.2)  # measured 499.9
    assert measured.static_gain == pytest.approx(1.0, abs=0.01)  # the integral removes the static error
    assert measured.static_response == pytest.approx(
        measured.static_stiffness * measured.static_gain, rel=1e-9
    )
    assert measured.knee_stiffness == 500.0


def test_the_measurement_is_linear_and_the_step_agrees(measured):
    f = measured.frequencies
    assert f[0] == pytest.approx(0.1) and f[-1] == pytest.approx(50.0)
    assert measured.distortion < 1e-3  # measured 1.7e-5
    for step, response in (
        (measured.step_force, measured.force),
        (measured.step_force_unfiltered, measured.force_unfiltered),
    ):
        pulse = st.ImpulseResponse(step)
        from_step = np.exp(-2j * np.pi * np.outer(f * measured.time_step, np.arange(pulse.size))) @ pulse
        assert np.abs(from_step / response - 1.0).max() < 0.01  # measured 8e-4
    assert measured.step_force[-1] == pytest.approx(measured.static_response, rel=0.01)


def test_another_tone_set_gives_the_same_response(measured):
    """The response does not depend on which frequencies are excited together (linearity),
    through the (frequencies, response) wrapper."""
    f, response = st.MeasureHeaveForceResponse(st.AnalysisScenario(), np.arange(0.5, 50.01, 2.5))
    assert f[-1] == pytest.approx(50.0)
    common = np.isin(np.round(measured.frequencies, 6), np.round(f, 6))
    assert common.sum() >= 10
    mine = np.isin(np.round(f, 6), np.round(measured.frequencies, 6))
    assert np.abs(response[mine] / measured.force[common] - 1.0).max() < 0.01


@pytest.mark.parametrize("gain", [1e-4, 2e-4, 5e-4])
def test_the_ratio_at_the_lowest_frequency_is_eq25_at_dc(measured, gain):
    loop = st.IlcLoop(measured.frequencies, measured.force)
    ratio = st.LearningRatio(loop, gain)
    assert abs(ratio[0]) == pytest.approx(1.0 / (1.0 + gain * measured.static_stiffness), rel=0.02)
    assert abs(st.LearningRatio(loop, [gain, 2 * gain])[0, 0]) == pytest.approx(abs(ratio[0]))


@pytest.mark.parametrize("gain", GAINS)
def test_filtered_admittance_loop_is_stable_but_eq26_as_printed_fails(measured, kernel_fit, gain):
    f = measured.frequencies
    loop = st.IlcLoop(f, measured.force)
    assert st.AdmittanceLoopIsStable(loop, gain, measured.static_response)
    ratio = np.abs(st.LearningRatio(loop, gain))
    assert ratio.max() > 1.1  # measured 1.23 (1e-4) and 1.60 (2e-4), near 39 Hz
    assert 0.5 < f[ratio > 1.0].min() < 1.5  # where the phase lag passes 90 degrees: 0.8-0.9 Hz
    assert np.all(ratio[f < 0.5] < 1.0)
    assert np.abs(st.LearningRatio(loop, gain, kernel_fit)).max() < 1.0  # measured 0.996, 0.998


@pytest.mark.parametrize("gain", GAINS)
def test_unfiltered_admittance_loop_is_unstable(measured, gain):
    loop = st.IlcLoop(measured.frequencies, measured.force_unfiltered)
    assert not st.AdmittanceLoopIsStable(loop, gain)
    margin, crossing = st.AdmittanceGainMargin(measured.frequencies, loop)
    assert margin < 5e-5 and margin < gain  # measured 1.75e-5 m/N
    assert 30.0 < crossing < 50.0  # measured 40.1 Hz
    assert st.AdmittanceLoopIsStable(loop, 0.9 * margin)
    assert not st.AdmittanceLoopIsStable(loop, 1.1 * margin)


def test_gain_margins_and_stable_ranges(measured, kernel_fit):
    f = measured.frequencies
    loop = st.IlcLoop(f, measured.force)
    loop_u = st.IlcLoop(f, measured.force_unfiltered)
    margin, crossing = st.AdmittanceGainMargin(f, loop)
    assert 3e-4 < margin < 1e-3 and 30.0 < crossing < 50.0  # measured 5.3e-4 m/N at 39 Hz
    assert st.StableGainRange(loop) is None  # eq. 26 as printed: no gain
    assert st.StableGainRange(loop_u) is None
    lo, hi = st.StableGainRange(loop, kernel_fit)
    assert lo < min(GAINS) and max(GAINS) < hi < margin  # measured (1e-7, 2.7e-4)
    lo_u, hi_u = st.StableGainRange(loop_u, kernel_fit)
    assert hi_u < 5e-5
    ratio, stable = st.StabilityMap(np.vstack([loop, loop_u]), [1e-4, 2e-4])
    assert stable.tolist() == [[True, True], [False, False]]
    assert ratio[0, 0] == pytest.approx(np.abs(st.LearningRatio(loop, 1e-4)).max())


def test_nyquist_test_on_a_pure_delay():
    """L = c z^-3: 1 + K c z^-3 has its zeros at |z| = (K c)^(1/3), stable iff K c < 1; L first
    reaches the negative real axis at w = pi / 3 and pi (16.7 and 50 Hz at 10 ms), at -c."""
    f = st.FrequencyGrid(lowest=0.1, log_points=10, spacing_hz=0.1)
    c = 400.0
    loop = c * np.exp(-3j * 2 * np.pi * f * 0.01)
    assert st.AdmittanceLoopIsStable(loop, 0.95 / c)
    assert not st.AdmittanceLoopIsStable(loop, 1.05 / c)
    margin, crossing = st.AdmittanceGainMargin(f, loop)
    assert margin == pytest.approx(1.0 / c, rel=1e-3)
    assert min(abs(crossing - 50.0 / 3.0), abs(crossing - 50.0)) < 0.02  # both reach -c
    margin, crossing = st.AdmittanceGainMargin(f, np.abs(loop))  # never negative
    assert margin == math.inf and math.isnan(crossing)
    # the ILC's sample: IlcLoop(R) = R e^{-jw}
    assert np.allclose(st.IlcLoop(f, np.ones_like(f)), np.exp(-2j * np.pi * f * 0.01))


def test_kernel_fit_keeps_slow_and_removes_fast(scenario):
    f = np.array([0.05, 0.1, 0.5, 1.2, 3.0, 10.0])
    q = st.KernelFitResponse(f, scenario.ilc, scenario.repetition_time)
    assert np.all(np.abs(q.imag) < 1e-9) and np.all((q.real >= 0.0) & (q.real <= 1.0 + 1e-12))
    assert q[0].real == pytest.approx(1.0, abs=1e-3) and q[2].real > 0.99
    assert 0.2 < q[3].real < 0.8  # the edge of M = 20 kernels over 8 s
    assert q[4].real < 0.05 and q[5].real < 0.01
    r, p = st.KernelFitMatrix(scenario.ilc, scenario.repetition_time)
    assert r.shape == (800, scenario.ilc.n_basis) and p.shape == (scenario.ilc.n_basis, 800)
    assert np.allclose(r @ (p @ r), r, atol=1e-4)  # a projection onto the kernels (to the ridge)


def test_lifted_rate(measured, scenario):
    radius, norm = st.LiftedLearningRate(measured.step_force, 1e-4, scenario.ilc, scenario.repetition_time)
    assert 0.95 < radius < 1.05 and radius <= norm + 1e-12  # measured 1.007, 1.025
    assert (
        st.LiftedLearningRate(measured.step_force_unfiltered, 1e-4, scenario.ilc, scenario.repetition_time)[0]
        > 1e6
    )  # the admittance loop diverges within the repetition


def test_force_at_another_knee_stiffness(measured):
    slope = 0.5 * measured.force
    b = dc.replace(measured, knee_stiffness=1500.0, force=measured.force + 1000.0 * slope)
    assert np.allclose(st.ForceResponseAtKneeStiffness(measured, b, 1000.0), measured.force + 500.0 * slope)
    both = st.ForceResponseAtKneeStiffness(measured, b, [500.0, 1500.0])
    assert np.allclose(both, [measured.force, b.force])
    with pytest.raises(ValueError, match="different knee"):
        st.ForceResponseAtKneeStiffness(measured, measured, 1000.0)


def test_bad_input_is_refused(scenario):
    with pytest.raises(ValueError, match="frequencies"):
        st.MeasureHeaveLoop(scenario, [0.1, 60.0])
    with pytest.raises(ValueError, match="rest"):
        st.MeasureHeaveLoop(scenario, [0.5], rest=0.5)
    with pytest.raises(ValueError, match="offset"):
        st.MeasureHeaveLoop(scenario, [0.5], offset=0.0)
    with pytest.raises(ValueError, match="poses"):
        st.MakeHeaveLoopDiagram(scenario, np.zeros((5, 2)))


def test_the_notebook_predicts_its_fig9_run():
    """The saved notebook (full mode) prints eq. 25's rate and the rate of its Fig. 9-like run."""
    nb = nbformat.read(NOTEBOOK, as_version=4)
    text = "".join(
        o.get("text", "")
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.outputs
        if o.get("output_type") == "stream"
    )
    predicted = float(re.search(r"predicted ratio ([0-9.]+)", text).group(1))
    measured = float(re.search(r"measured ratio ([0-9.]+)", text).group(1))
    assert predicted == pytest.approx(1.0 / (1.0 + 1e-4 * 500.0), abs=0.002)
    assert measured == pytest.approx(predicted, abs=0.005)
