"""Scalar figures read from a run's signals."""

import numpy as np


def CountReversals(nu) -> int:
    """Forward-to-backward changes of direction: nu crossing zero downwards."""
    nu = np.asarray(nu, float)
    return int(np.sum((nu[:-1] >= 0) & (nu[1:] < 0)))


def CountExceedances(z, z_lim: float, one_sided: bool = False) -> int:
    """Episodes of abnormal force: runs of samples with |z| >= z_lim (or z > z_lim)."""
    z = np.asarray(z, float)
    out = z > z_lim if one_sided else np.abs(z) >= z_lim
    return int(np.sum(out[1:] & ~out[:-1]) + (1 if out.size and out[0] else 0))


def TransitionTimes(t, nu, low: float = -0.95, high: float = 0.95):
    """Durations of each fall of nu from >= high to <= low, and of each rise back, in s.

    Returns (falls, rises): lists of durations, in the order they happen.
    """
    t, nu = np.asarray(t, float), np.asarray(nu, float)
    falls, rises = [], []
    state, start = None, None
    for ti, v in zip(t, nu, strict=True):
        if v >= high:
            if state == "low" and start is not None:
                rises.append(ti - start)
            state, start = "high", ti
        elif v <= low:
            if state == "high" and start is not None:
                falls.append(ti - start)
            state, start = "low", ti
    return falls, rises
