"""Exercise paths of the 3-PRS ankle robot (paper 001): a tour of its workspace.

``WorkspacePoses`` gives platform poses [z, beta, gamma]: sines in heave, pitch
(inversion/eversion) and roll (dorsiflexion/plantarflexion) about the home pose, faded in so
the path starts at rest; ``WorkspaceTrajectory`` the joint trajectory for the plant's PD.
"""

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from rehab_drake.common.validation import check_positive
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics


def WorkspacePoses(
    t,
    amplitude=(0.05, 0.20, 0.30),
    period=(8.0, 5.0, 4.0),
    ramp=1.0,
    kinematics: Ankle3PrsKinematics | None = None,
):
    """Poses [z, beta, gamma] at times ``t`` (T,): sines about the home pose, faded in over
    ``ramp`` seconds (cubic) so the path starts at rest at home."""
    kin = kinematics or Ankle3PrsKinematics()
    t = np.atleast_1d(np.asarray(t, float))
    s = np.clip(t / ramp, 0.0, 1.0) if ramp > 0 else np.ones_like(t)
    fade = s * s * (3 - 2 * s)
    poses = np.tile(kin.home_pose, (len(t), 1))
    for k in range(3):
        poses[:, k] += fade * amplitude[k] * np.sin(2 * np.pi * t / period[k])
    return poses


def WorkspaceTrajectory(duration: float, dt: float = 0.01, kinematics=None, **kwargs) -> PiecewisePolynomial:
    """Joint trajectory q(t) (cubic, at rest at both ends) from the IK of WorkspacePoses
    (``kwargs``: its amplitude, period and ramp) over ``duration`` s."""
    kin = kinematics or Ankle3PrsKinematics()
    check_positive("duration", duration, "s")
    t = np.arange(0.0, duration + dt + 1e-12, dt)
    q = kin.inverse(WorkspacePoses(t, kinematics=kin, **kwargs))
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(t, q.T, np.zeros(3), np.zeros(3))


def RepetitionPoses(t, duration: float, amplitude=(0.03, 0.15, 0.2), kinematics=None):
    """Poses [z, beta, gamma] of one repetition of a therapist's exercise at times ``t``
    (T,) in [0, duration]: out from the home pose and back, at rest at both ends.

    With u = t / duration: heave z and roll gamma (dorsiflexion) rise and return as
    sin^2(pi u) (one bump); pitch beta (inversion, then eversion) swings as
    sin(2 pi u) sin^2(pi u) / 0.6495 (a peak of +-1). ``amplitude`` (z m, beta rad, gamma
    rad) scales each; 0 leaves a degree of freedom at home. Repeated end to end, the
    repetitions join with continuous velocity and acceleration (the curves are periodic in
    u), as paper 001's repeated exercises (section 5.2.1) do.
    """
    kin = kinematics or Ankle3PrsKinematics()
    check_positive("duration", duration, "s")
    a = np.asarray(amplitude, float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"amplitude must be 3 finite numbers (z m, beta rad, gamma rad), got {amplitude!r}")
    u = np.atleast_1d(np.asarray(t, float)) / duration
    if np.any((u < -1e-12) | (u > 1 + 1e-12)):
        raise ValueError(f"t must lie in [0, duration = {duration}] s")
    bump = np.sin(np.pi * u) ** 2
    swing = np.sin(2 * np.pi * u) * bump / 0.649519052838329
    return kin.home_pose + np.column_stack([a[0] * bump, a[1] * swing, a[2] * bump])
