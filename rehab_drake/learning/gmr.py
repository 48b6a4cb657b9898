"""Gaussian Mixture Regression of a force over the phase (paper 000, eqs. 11-18).

A Gaussian mixture is fitted to the joint samples s_t = [x_t; F_t] with scikit-learn's
``GaussianMixture`` (full covariances). Conditioning every component on the input x gives
eqs. 13-15, and the law of total mean and variance collapses the mixture to one Gaussian
(eqs. 17-18): ``predict(x) -> (mu_F, sigma_F)``.

``reg_covar`` (added by scikit-learn to the covariance diagonals) defaults to 1e-6: with the
phase in [exp(-2), 1] and forces of a few newtons it only guards against a component that
collapses onto a single demonstration sample, and keeps every conditional variance
(eq. 14) positive.
"""

import dataclasses as dc
import math

import numpy as np
from scipy.linalg import cholesky, solve_triangular
from sklearn.mixture import GaussianMixture

#: Fewest samples per Gaussian that fit_gmr accepts.
MIN_SAMPLES_PER_COMPONENT = 10


@dc.dataclass(frozen=True, eq=False)
class GmrModel:
    """A fitted GMR of a scalar output over a scalar input (paper 000, eqs. 12-18).

    Attributes:
        mixture: the fitted ``sklearn.mixture.GaussianMixture`` over [input, output].
    """

    mixture: GaussianMixture

    def __post_init__(self):
        gm = self.mixture
        if getattr(gm, "covariance_type", None) != "full" or not hasattr(gm, "means_"):
            raise ValueError("mixture must be a fitted GaussianMixture with full covariances")
        if gm.means_.shape[1] != 2:
            raise ValueError(f"mixture must be over [input, output] (2 dimensions), got {gm.means_.shape[1]}")
        mu = gm.means_
        cov = gm.covariances_
        var_i = cov[:, 0, 0]
        if not np.all(var_i > 0):
            raise ValueError("every component needs a positive input variance")
        slope = cov[:, 1, 0] / var_i
        cond_var = cov[:, 1, 1] - cov[:, 1, 0] ** 2 / var_i  # eq. 14
        log_norm = np.log(gm.weights_) - 0.5 * np.log(2.0 * np.pi * var_i)  # eqs. 15-16
        consts = {
            "_mu_i": mu[:, 0].copy(),
            "_mu_o": mu[:, 1].copy(),
            "_half_prec": 0.5 / var_i,
            "_slope": slope,
            "_cond_var": np.maximum(cond_var, 0.0),
            "_log_norm": log_norm,
        }
        for name, value in consts.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        # plain-float copies for the scalar path
        object.__setattr__(self, "_rows", list(zip(*(consts[k].tolist() for k in consts), strict=True)))

    @property
    def n_components(self) -> int:
        return self.mixture.n_components

    def to_arrays(self, prefix: str = "") -> dict:
        """The mixture as plain arrays (``<prefix>weights`` (M,), ``<prefix>means`` (M, 2),
        ``<prefix>covariances`` (M, 2, 2)), e.g. to keep the model with a run's Results
        under ``gmr_``; ``from_arrays`` (or ``from_mapping`` with the same prefix) rebuilds
        it, predicting bit for bit the same."""
        gm = self.mixture
        arrays = dict(weights=gm.weights_.copy(), means=gm.means_.copy(), covariances=gm.covariances_.copy())
        return {f"{prefix}{k}": v for k, v in arrays.items()}

    @classmethod
    def from_mapping(cls, arrays, prefix: str = "gmr_") -> "GmrModel":
        """The model kept in ``arrays`` (a mapping such as a run's Results) by ``to_arrays``
        with ``prefix``."""
        return cls.from_arrays(
            arrays[f"{prefix}weights"], arrays[f"{prefix}means"], arrays[f"{prefix}covariances"]
        )

    @classmethod
    def from_arrays(cls, weights, means, covariances) -> "GmrModel":
        """The model whose mixture has these ``weights``, ``means`` and full ``covariances``
        (as ``to_arrays`` gives them)."""
        weights = np.asarray(weights, float)
        means = np.asarray(means, float)
        covariances = np.asarray(covariances, float)
        if weights.ndim != 1 or means.shape != (weights.size, 2) or covariances.shape != (weights.size, 2, 2):
            raise ValueError(
                f"weights (M,), means (M, 2) and covariances (M, 2, 2) expected, got "
                f"{weights.shape}, {means.shape}, {covariances.shape}"
            )
        if not (np.all(np.isfinite(weights)) and np.all(weights > 0) and abs(weights.sum() - 1.0) < 1e-6):
            raise ValueError(f"weights must be finite, > 0 and sum to 1, got {weights}")
        if not (np.all(np.isfinite(means)) and np.all(np.isfinite(covariances))):
            raise ValueError("means and covariances must be finite (no NaN or inf)")
        gm = GaussianMixture(n_components=weights.size, covariance_type="full")
        gm.weights_, gm.means_, gm.covariances_ = weights.copy(), means.copy(), covariances.copy()
        # what scikit-learn's own score_samples and predict read: the precisions' Cholesky
        # factors, computed as its fit does (the covariance's lower factor, inverted, transposed)
        eye = np.eye(2)
        gm.precisions_cholesky_ = np.array(
            [solve_triangular(cholesky(c, lower=True), eye, lower=True).T for c in covariances]
        )
        return cls(mixture=gm)

    def predict(self, x):
        """Mean and standard deviation of the output at input x (eqs. 13-18).

        Args:
            x: a scalar (the fast path, one control step) or an array of inputs.

        Returns:
            (mu, sigma): floats for a scalar x, else arrays of x's shape.
        """
        if np.ndim(x) == 0:
            return self.predict_scalar(float(x))
        x = np.asarray(x, float)
        flat = x.reshape(-1)
        if not np.all(np.isfinite(flat)):
            raise ValueError("x must be finite (no NaN or inf)")
        d = flat[:, None] - self._mu_i[None, :]
        h = self._responsibilities(d)  # eq. 15
        mu_k = self._mu_o[None, :] + self._slope[None, :] * d  # eq. 13
        mu = np.einsum("mk,mk->m", h, mu_k)  # eq. 17
        var = np.einsum("mk,mk->m", h, self._cond_var[None, :] + mu_k * mu_k) - mu * mu  # eq. 18
        sigma = np.sqrt(np.maximum(var, 0.0))
        return mu.reshape(x.shape), sigma.reshape(x.shape)

    def _responsibilities(self, d):
        """h_i (eqs. 15-16) from the offsets d = x - mu_i^I, shape (M samples, components)."""
        logp = self._log_norm[None, :] - self._half_prec[None, :] * d * d
        logp -= logp.max(axis=1, keepdims=True)
        h = np.exp(logp)
        return h / h.sum(axis=1, keepdims=True)

    def predict_scalar(self, x: float):
        """``predict`` for one float x, as (mu, sigma) floats: the control-step path, two
        short loops over the components in plain Python (no arrays)."""
        if not math.isfinite(x):
            raise ValueError(f"x must be finite, got {x}")
        best = -math.inf
        logs = []
        for mu_i, _, half_prec, _, _, log_norm in self._rows:
            d = x - mu_i
            lp = log_norm - half_prec * d * d
            logs.append(lp)
            if lp > best:
                best = lp
        h_sum = m1 = m2 = 0.0
        exp = math.exp
        for lp, (mu_i, mu_o, _, slope, cond_var, _) in zip(logs, self._rows, strict=True):
            h = exp(lp - best)
            mk = mu_o + slope * (x - mu_i)
            h_sum += h
            m1 += h * mk
            m2 += h * (cond_var + mk * mk)
        mu = m1 / h_sum
        var = m2 / h_sum - mu * mu
        return mu, math.sqrt(var) if var > 0.0 else 0.0

    def responsibilities(self, x):
        """h_i(x) of eq. 15, shape (len(x), M)."""
        x = np.atleast_1d(np.asarray(x, float)).reshape(-1)
        return self._responsibilities(x[:, None] - self._mu_i[None, :])


def fit_gmr(
    phase,
    force,
    n_components: int = 8,
    random_state: int = 0,
    reg_covar: float = 1e-6,
    n_init: int = 1,
    max_iter: int = 500,
) -> GmrModel:
    """Fits the GMR of ``force`` over ``phase`` (paper 000, stage 2, eqs. 11-18).

    Args:
        phase: input samples x (any shape; flattened), e.g. the phase of n demonstrations.
        force: output samples F, the same number as ``phase``.
        n_components: number of Gaussians M (>= 1); the paper uses 8.
        random_state: seed of the k-means initialisation, for reproducible fits.
        reg_covar: added to the covariance diagonals (> 0); see the module docstring.
        n_init: number of initialisations scikit-learn tries (>= 1).
        max_iter: EM iterations (>= 1).

    Returns:
        The fitted GmrModel.

    Raises:
        ValueError: mismatched sizes, non-finite samples, fewer than
            MIN_SAMPLES_PER_COMPONENT samples per Gaussian, an input without spread, or a
            parameter out of range.
    """
    x = np.asarray(phase, float).reshape(-1)
    f = np.asarray(force, float).reshape(-1)
    if x.size != f.size:
        raise ValueError(f"phase and force must have as many samples, got {x.size} and {f.size}")
    if not isinstance(n_components, (int, np.integer)) or n_components < 1:
        raise ValueError(f"n_components must be an integer >= 1, got {n_components}")
    if not reg_covar > 0:
        raise ValueError(f"reg_covar must be > 0, got {reg_covar}")
    if not (isinstance(n_init, (int, np.integer)) and n_init >= 1):
        raise ValueError(f"n_init must be an integer >= 1, got {n_init}")
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter}")
    needed = MIN_SAMPLES_PER_COMPONENT * n_components
    if x.size < needed:
        raise ValueError(
            f"fit_gmr needs at least {MIN_SAMPLES_PER_COMPONENT} samples per Gaussian "
            f"({needed} for n_components={n_components}), got {x.size}"
        )
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(f))):
        raise ValueError("phase and force must be finite (no NaN or inf)")
    if not np.ptp(x) > 0:
        raise ValueError("phase must vary: all samples share one input value (singular data)")
    gm = GaussianMixture(
        n_components=n_components,
        covariance_type="full",
        reg_covar=reg_covar,
        random_state=random_state,
        n_init=n_init,
        max_iter=max_iter,
    )
    gm.fit(np.column_stack([x, f]))
    return GmrModel(mixture=gm)
