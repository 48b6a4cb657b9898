"""What the knee self-paced run shows in numbers: counts of the gate's signals, the run's
metrics and its one-screen summary.

Three words, one meaning each, here, in the summaries and in the notebook:

- an **exceedance** is an episode of abnormal force: a run of samples with the z-score
  beyond the threshold (z > z_lim under the one-sided rule, |z| >= z_lim as printed);
- a **reversal** is a change of direction from forward to backward: nu crossing zero
  downwards (each one caused by an exceedance, but a brief exceedance may cause none);
- an **attempt** is one push of the patient's knee into its restricted range: it begins
  when the knee's flexion falls below the range limit and ends when it is back above it
  by the exit margin (1 deg), as the leg model defines it (``LegParams``). Paper 000's
  subject made three attempts that pushed the force out of the band;
- a **forward pass** is a stretch of forward motion: the first, and one more after each
  recovery from backward to forward (nu crossing zero upwards).
"""

import dataclasses as dc

import numpy as np

from rehab_drake.diagrams.registry import ExperimentMetrics


def CountReversals(nu) -> int:
    """Forward-to-backward changes of direction: nu crossing zero downwards."""
    nu = np.asarray(nu, float)
    return int(np.sum((nu[:-1] >= 0) & (nu[1:] < 0)))


def CountForwardPasses(nu) -> int:
    """Forward passes: 1 (the first) plus the backward-to-forward changes of direction."""
    nu = np.asarray(nu, float)
    return 1 + int(np.sum((nu[:-1] < 0) & (nu[1:] >= 0))) if nu.size else 0


def KneeAttempts(knee_deg, limit_deg, exit_deg: float = 1.0, attempt_count=None, in_range=None):
    """The attempts in a stage-3 run: a list of (first sample, last sample, limit (deg),
    least flexion (deg)), one per push of the knee below its range limit.

    ``limit_deg`` is the limit per sample (a scalar for a patient who meets the same limit
    every time). With ``attempt_count`` and ``in_range`` (the leg system's own state per
    sample, when its attempts vary), attempt k is the stretch where the count is k and the
    knee is in its range; otherwise it is found as the leg defines it: from flexion below
    the limit until flexion is ``exit_deg`` above it again.
    """
    knee = np.asarray(knee_deg, float)
    limit = np.broadcast_to(np.asarray(limit_deg, float), knee.shape)
    spans = []
    if attempt_count is not None:
        count = np.asarray(attempt_count, float).round().astype(int)
        inside = np.asarray(in_range, float) > 0.5
        for k in range(1, int(count.max(initial=0)) + 1):
            idx = np.flatnonzero((count == k) & inside)
            if idx.size:
                spans.append((int(idx[0]), int(idx[-1])))
    else:
        start = None
        for i, (b, lim) in enumerate(zip(knee, limit, strict=True)):
            if start is None and b < lim:
                start = i
            elif start is not None and b > lim + exit_deg:
                spans.append((start, i))
                start = None
        if start is not None:
            spans.append((start, len(knee) - 1))
    return [(a, b, float(limit[a]), float(knee[a : b + 1].min())) for a, b in spans]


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


@dc.dataclass(frozen=True)
class KneeSelfPacedMetrics(ExperimentMetrics):
    """Figures read from a run (SI; angles in degrees); ``results`` and ``scenario`` are the
    run's (ExperimentMetrics).

    tracking_rms, tracking_max: [X_m, Z_m] error of the platform against the reference
        over all demonstrations (m).
    demo_spread: mean over the phase of the force's standard deviation across the
        demonstrations (N): they differ from each other.
    check_max_abs_z: largest |z| of the healthy run through the gate.
    check_reversals: reversals in that run (must be 0).
    reversals, exceedances, attempts, forward_passes: of stage 3, as the module defines
        them.
    peak_z: largest stage-3 z-score.
    fall_times, rise_times: durations of nu from 0.95 to -0.95 and back (s).
    knee_limit_deg, knee_min_deg: the impairment's first limit and the least knee flexion
        in stage 3.
    attempt_limits_deg, attempt_min_deg: each attempt's range limit (it relaxes from one
        attempt to the next when the patient's attempts vary) and least knee flexion.
    knee_overshoot_deg: how far the knee was pushed past its limit, the largest over the
        attempts (limit - least flexion; 0 if it never reached the limit).
    phase_went_back: the phase rose (went back) and then fell (forward) again.
    completed: the phase reached the end of the exercise (x_f); completion_time: when (s),
        NaN if it did not.
    max_gap: largest loop-closure gap in every run (m).
    nan_signals: logged signals holding NaN or infinity.
    """

    tracking_rms: tuple
    tracking_max: tuple
    demo_spread: float
    check_max_abs_z: float
    check_reversals: int
    reversals: int
    exceedances: int
    attempts: int
    forward_passes: int
    peak_z: float
    fall_times: tuple
    rise_times: tuple
    knee_limit_deg: float
    knee_min_deg: float
    attempt_limits_deg: tuple
    attempt_min_deg: tuple
    knee_overshoot_deg: float
    phase_went_back: bool
    completed: bool
    completion_time: float
    max_gap: float
    nan_signals: tuple

    def __post_init__(self):
        for f in dc.fields(self):
            if f.name not in ("results", "scenario"):
                object.__setattr__(self, f.name, PlainValue(getattr(self, f.name)))

    def __str__(self) -> str:
        return FormatMetrics(self)

    def scalars(self) -> dict:
        """What a sweep tabulates per run: ``check_reversals`` (the healthy check's
        reversals through the gate, -1 without the check), ``reversals`` and ``attempts``
        of stage 3, the tracking RMS per axis, ``nan_signals`` as a count, and the other
        plain numbers."""
        return dict(
            check_reversals=int(self.check_reversals),
            check_max_abs_z=float(self.check_max_abs_z),
            reversals=int(self.reversals),
            exceedances=int(self.exceedances),
            attempts=int(self.attempts),
            forward_passes=int(self.forward_passes),
            peak_z=float(self.peak_z),
            knee_min_deg=float(self.knee_min_deg),
            knee_overshoot_deg=float(self.knee_overshoot_deg),
            completed=bool(self.completed),
            completion_time=float(self.completion_time),
            demo_spread=float(self.demo_spread),
            tracking_rms_x=float(self.tracking_rms[0]),
            tracking_rms_z=float(self.tracking_rms[1]),
            max_gap=float(self.max_gap),
            nan_signals=len(self.nan_signals),
        )


def PlainValue(value):
    """``value`` with numpy scalars (in tuples and lists too) as Python numbers, so a
    metrics object prints as ``0.25``, never ``np.float64(0.25)``."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (tuple, list)):
        return type(value)(PlainValue(v) for v in value)
    return value


def FormatMetrics(metrics) -> str:
    """A metrics dataclass as one ``name: value`` line per field, floats to 4 significant
    digits."""

    def text(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        if isinstance(v, tuple):
            return "(" + ", ".join(text(x) for x in v) + ")"
        return str(v)

    fields = [f for f in dc.fields(metrics) if f.repr]
    width = max(len(f.name) for f in fields)
    lines = [type(metrics).__name__]
    lines += [f"  {f.name:<{width}}  {text(getattr(metrics, f.name))}" for f in fields]
    return "\n".join(lines)


def MeasureKneeSelfPaced(r, scenario=None) -> KneeSelfPacedMetrics:
    """The metrics of a ``RunKneeSelfPaced`` results object (``scenario``: the one it ran,
    kept with the metrics; everything measured comes from ``r`` and its meta)."""
    n_t = r.demo_pose.shape[1]
    err = r.demo_pose[:, :, :2] - r.path_pose[None, :n_t, :2]
    falls, rises = TransitionTimes(r.time, r.nu)
    knee_deg = np.rad2deg(r.leg[:, 1])
    limit = float(r.meta["knee_limit_deg"])
    if "leg_attempt" in r:  # [attempts begun, in range, relaxation (rad), stiffness scale]
        state = r.leg_attempt
        attempts = KneeAttempts(knee_deg, limit - np.rad2deg(state[:, 2]), None, state[:, 0], state[:, 1])
    else:
        attempts = KneeAttempts(knee_deg, limit)
    x_f = float(r.meta["x_f"])
    done = np.flatnonzero(r.phase <= x_f * (1 + 1e-6))
    dphase = np.diff(r.phase)
    back = np.flatnonzero(dphase > 0)
    went_back = bool(back.size and np.any(dphase[back[0] :] < 0))
    has_check = "check_z" in r
    return KneeSelfPacedMetrics(
        tracking_rms=tuple(np.sqrt(np.mean(err**2, axis=(0, 1)))),
        tracking_max=tuple(np.abs(err).max(axis=(0, 1))),
        demo_spread=float(np.mean(np.std(r.demo_force, axis=0))),
        check_max_abs_z=float(np.abs(r.check_z[1:]).max()) if has_check else float("nan"),
        check_reversals=CountReversals(r.check_nu) if has_check else -1,
        reversals=CountReversals(r.nu),
        exceedances=CountExceedances(r.z, r.meta["z_lim"], bool(r.meta["one_sided"])),
        attempts=len(attempts),
        forward_passes=CountForwardPasses(r.nu),
        peak_z=float(np.max(r.z)),
        fall_times=tuple(falls),
        rise_times=tuple(rises),
        knee_limit_deg=limit,
        knee_min_deg=float(knee_deg.min()),
        attempt_limits_deg=tuple(a[2] for a in attempts),
        attempt_min_deg=tuple(a[3] for a in attempts),
        knee_overshoot_deg=max([a[2] - a[3] for a in attempts], default=0.0),
        phase_went_back=went_back,
        completed=bool(done.size),
        completion_time=float(r.time[done[0]]) if done.size else float("nan"),
        max_gap=float(max(np.max(r.demo_gap), np.max(r.gap), np.max(r.check_gap) if has_check else 0.0)),
        nan_signals=tuple(r.has_nan()),
        results=r,
        scenario=scenario,
    )


def FormatKneeSelfPacedSummary(m: KneeSelfPacedMetrics) -> str:
    """A one-screen summary of a run (the experiment's ``summary``): stage times, tracking,
    reversals, peak z, the protective stop."""
    r = m.results
    meta = r.meta
    demo_s = meta["demo_duration"]
    n = r.demo_force.shape[0]
    lines = ["rehab_drake: self-paced knee extension (paper 000) on the 3UPS+RPU robot"]
    stages = [
        ("stage 1", f"{n} healthy demonstrations", n * demo_s, meta["wall_stage1"]),
        ("stage 2", "GMR fit (offline)", None, meta["wall_stage2"]),
    ]
    if "wall_check" in meta:
        stages.append(("check", "healthy run through the gate", demo_s, meta["wall_check"]))
    stages.append(
        ("stage 3", "impaired leg, gate closing the loop", meta["stage3_duration"], meta["wall_stage3"])
    )
    for name, what, sim, wall in stages:
        rate = f"{sim:6.1f} s simulated, {sim / wall:5.1f}x real time" if sim else " " * 37
        lines.append(f"  {name:<8s}{what:<38s}{wall:6.2f} s wall  {rate}")
    lines.append(
        f"  tracking (stage 1): RMS X_m {1e3 * m.tracking_rms[0]:.2f} mm, Z_m "
        f"{1e3 * m.tracking_rms[1]:.2f} mm; max {1e3 * m.tracking_max[0]:.2f} / "
        f"{1e3 * m.tracking_max[1]:.2f} mm"
    )
    if np.isfinite(m.check_max_abs_z):
        lines.append(
            f"  healthy check: max |z| {m.check_max_abs_z:.2f} (z_lim {meta['z_lim']:g}), "
            f"{m.check_reversals} reversals"
        )
    fall = f"{max(m.fall_times):.2f} s" if m.fall_times else "-"
    rise = f"{min(m.rise_times):.2f} s" if m.rise_times else "-"
    lines.append(
        f"  stage 3: {m.attempts} attempts, {m.exceedances} exceedances of the band, "
        f"{m.reversals} reversals, {m.forward_passes} forward passes; peak z {m.peak_z:.1f}; "
        f"nu 0.95 -> -0.95 in {fall}, back in {rise}"
    )
    for k, (lim, least) in enumerate(zip(m.attempt_limits_deg, m.attempt_min_deg, strict=True)):
        lines.append(
            f"  attempt {k + 1}: knee limit {lim:.1f} deg flexion, least {least:.1f} deg "
            f"(pushed {lim - least:+.1f} deg past it; margin {meta['knee_margin_deg']:g})"
        )
    if m.completed:
        lines.append(f"  exercise completed at {m.completion_time:.1f} s (the phase reached x_f)")
    else:
        lines.append(
            f"  exercise not completed: lowest phase {r.phase.min():.3f} (it ends at {meta['x_f']:.4f})"
        )
    lines.append(
        f"  loop-closure gap: max {1e6 * m.max_gap:.2f} um; NaN in logs: {', '.join(m.nan_signals) or 'none'}"
    )
    faults = int(r.gate_faults[-1]) + (int(r.check_gate_faults[-1]) if "check_gate_faults" in r else 0)
    lines.append(
        f"  safety: {faults} non-finite force samples at the gate, {meta['nu_faults']} non-finite "
        f"and {meta['nu_saturations']} saturated nu at the RDMP"
    )
    if meta.get("safety_enabled"):
        lines.append(
            f"  protective stop (supervisor, limit {meta['force_limit_N']:g} N): {FormatKneeStops(r)}"
        )
    elif "safety_enabled" in meta:
        lines.append("  protective stop: supervisor off (safety.enabled: false)")
    return "\n".join(lines)


def FormatKneeStops(r) -> str:
    """Stage 3's protective stop as text: "none", or its reason and time."""
    from rehab_drake.systems import StopReason

    if "safety" not in r or not r.safety.size:
        return "none"
    stopped = np.flatnonzero(r.safety[:, 0] == 1.0)
    if not stopped.size:
        return f"none in stage 3 ({int(r.meta.get('safety_stops', 0))} in all stages)"
    k = stopped[0]
    return f"{StopReason(int(r.safety[k, 1])).label} at {r.time[k]:.2f} s in stage 3, the robot held"


def ReversalTimes(t, nu) -> list:
    """The times (s) of the reversals: the first sample after each downward zero crossing
    of nu."""
    nu = np.asarray(nu, float)
    return [float(x) for x in np.asarray(t)[np.flatnonzero((nu[:-1] >= 0) & (nu[1:] < 0)) + 1]]


def KneeForceOnLimb(wrench) -> np.ndarray:
    """|[Fx, Fy, Fz]| of the sensor's (tared) wrenches, N: the force the supervisor compares
    with the body region's limit."""
    w = np.asarray(wrench, float)
    return np.linalg.norm(w[..., 3:6], axis=-1)
