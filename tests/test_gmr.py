"""fit_gmr / GmrModel: paper 000, eqs. 11-18."""

import numpy as np
import pytest
from scipy.stats import norm

from rehab_drake.learning import GmrModel, fit_gmr

PHASE = np.exp(-2.0 * np.linspace(0.0, 1.0, 2150))


def true_mean(x):
    return 10.0 + 5.0 * np.sin(4.0 * x)


def true_sd(x):
    return 0.5 + x


@pytest.fixture(scope="module")
def synthetic():
    """Five demonstrations on one phase grid, with a known mean and spread."""
    rng = np.random.default_rng(0)
    x = np.tile(PHASE, 5)
    f = true_mean(x) + true_sd(x) * rng.standard_normal(x.size)
    return x, f, fit_gmr(x, f, n_components=8, random_state=0)


def test_recovers_the_mean_and_spread(synthetic):
    """Mean within 5 % pointwise; spread within 5 % RMS over the phase (pointwise the
    unimodal approximation of 8 Gaussians ripples up to about 10 %)."""
    _, _, gmr = synthetic
    xs = np.linspace(0.16, 0.98, 200)
    mu, sigma = gmr.predict(xs)
    assert np.max(np.abs(mu / true_mean(xs) - 1)) < 0.05
    rel = sigma / true_sd(xs) - 1
    assert np.sqrt(np.mean(rel**2)) < 0.05
    assert np.max(np.abs(rel)) < 0.15


def _reference_predict(gm, x):
    """Eqs. 12-18 written out from the mixture's parameters with scipy's normal pdf."""
    pi, mu, cov = gm.weights_, gm.means_, gm.covariances_
    lik = np.array([pi[i] * norm.pdf(x, mu[i, 0], np.sqrt(cov[i, 0, 0])) for i in range(len(pi))])
    h = lik / lik.sum(axis=0)  # eqs. 15-16
    mu_k = np.array(
        [mu[i, 1] + cov[i, 1, 0] / cov[i, 0, 0] * (x - mu[i, 0]) for i in range(len(pi))]
    )  # eq. 13
    var_k = np.array([cov[i, 1, 1] - cov[i, 1, 0] ** 2 / cov[i, 0, 0] for i in range(len(pi))])
    m = (h * mu_k).sum(axis=0)  # eq. 17
    v = (h * (var_k[:, None] + mu_k**2)).sum(axis=0) - m**2  # eq. 18
    return m, np.sqrt(v)


def test_predict_agrees_with_eqs_12_18_from_the_mixture(synthetic):
    _, _, gmr = synthetic
    assert gmr.mixture.n_components == 8 and gmr.mixture.covariance_type == "full"
    xs = np.linspace(0.1, 1.05, 97)
    mu, sigma = gmr.predict(xs)
    ref_mu, ref_sigma = _reference_predict(gmr.mixture, xs)
    np.testing.assert_allclose(mu, ref_mu, rtol=1e-10)
    np.testing.assert_allclose(sigma, ref_sigma, rtol=1e-8)


def test_scalar_fast_path_equals_the_batch(synthetic):
    _, _, gmr = synthetic
    xs = np.linspace(0.13, 1.0, 31)
    mu, sigma = gmr.predict(xs)
    for i, x in enumerate(xs):
        m, s = gmr.predict(float(x))
        assert isinstance(m, float) and isinstance(s, float)
        assert m == pytest.approx(mu[i], rel=1e-12)
        assert s == pytest.approx(sigma[i], rel=1e-9)
    assert gmr.predict(xs.reshape(31, 1))[0].shape == (31, 1)


def test_fit_is_reproducible(synthetic):
    x, f, gmr = synthetic
    again = fit_gmr(x, f, n_components=8, random_state=0)
    np.testing.assert_array_equal(again.mixture.means_, gmr.mixture.means_)


def test_responsibilities_sum_to_one(synthetic):
    h = synthetic[2].responsibilities(np.linspace(0.1, 1, 10))
    assert h.shape == (10, 8)
    np.testing.assert_allclose(h.sum(axis=1), 1.0)


def test_far_from_the_data_stays_finite(synthetic):
    gmr = synthetic[2]
    for x in (-5.0, 0.0, 3.0):
        m, s = gmr.predict(x)
        assert np.isfinite(m) and np.isfinite(s) and s > 0


def test_rejects_bad_data():
    x = np.linspace(0.1, 1, 200)
    with pytest.raises(ValueError, match="as many samples"):
        fit_gmr(x, x[:-1])
    with pytest.raises(ValueError, match="at least 10 samples per Gaussian"):
        fit_gmr(x[:50], x[:50], n_components=8)
    with pytest.raises(ValueError, match="finite"):
        fit_gmr(np.r_[x[:-1], np.nan], x)
    with pytest.raises(ValueError, match="singular"):
        fit_gmr(np.full(200, 0.5), x)
    with pytest.raises(ValueError, match="n_components"):
        fit_gmr(x, x, n_components=0)
    with pytest.raises(ValueError, match="reg_covar"):
        fit_gmr(x, x, reg_covar=0.0)
    with pytest.raises(ValueError, match="finite"):
        fit_gmr(x, x, n_components=2).predict(np.nan)
    with pytest.raises(ValueError, match="finite"):
        fit_gmr(x, x, n_components=2).predict(np.array([0.5, np.inf]))


def test_model_rejects_a_mixture_of_the_wrong_kind():
    from sklearn.mixture import GaussianMixture

    data = np.random.default_rng(0).standard_normal((100, 3))
    with pytest.raises(ValueError, match="2 dimensions"):
        GmrModel(GaussianMixture(2, random_state=0).fit(data))
    with pytest.raises(ValueError, match="full"):
        GmrModel(GaussianMixture(2, covariance_type="diag", random_state=0).fit(data[:, :2]))
