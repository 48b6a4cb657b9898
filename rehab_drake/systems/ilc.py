"""The ILC offset memory with admittance feedback of paper 001 (eqs. 14, 17-19)."""

import dataclasses as dc
import math
import typing

import numpy as np
from pydrake.systems.framework import LeafSystem

from rehab_drake.common.validation import (
    check_int,
    check_non_negative,
    check_positive,
    check_time_step,
    check_vector,
)
from rehab_drake.learning.rdmp import rbf_centers, rbf_sigmas

__all__ = ["IlcOffsetMemory", "IlcOffsetParams"]


@dc.dataclass(frozen=True)
class IlcOffsetParams:
    """Parameters of IlcOffsetMemory, one entry per degree of freedom in ``gain``,
    ``threshold`` and ``max_correction`` (all three the same length n).

    Paper 001 prints neither gains nor thresholds (only "low gains", section 4.5, and the
    13 N threshold of Fig. 9); the defaults below are the 3-PRS experiment's choices for the
    platform's [z, beta, gamma] (``rehab_drake.diagrams.ankle_ilc``), stated there.

    Attributes:
        gain: K of eq. 14, the admittance gain per degree of freedom (> 0; m/N for a heave,
            rad/(N m) for an angle).
        threshold: the therapist's threshold on |e_q| per degree of freedom (> 0; N or N m):
            the phase stops (eq. 15) by the excess over it, and a repetition in which |e_q|
            passed it updates the offset (section 4.5).
        max_correction: bound on |phi + K e_q| per degree of freedom (> 0; m or rad), a
            safety limit: the correction eq. 14 adds to q_DMP is clipped to it, and the clip
            is counted.
        n_basis: M kernels of eq. 18 (>= 2).
        alpha_x: the DMP's phase decay (> 0): the kernels span [exp(-alpha_x), 1] as the
            DMP's do. Must equal the DMP's.
        width_scale: kernel standard deviation in centre gaps (> 0).
        ridge: Tikhonov term of eq. 19's least squares, relative to the mean diagonal of its
            normal equations (>= 0).
        hold_repetitions: repetitions the patient must hold the adapted exercise (no
            threshold passed) before one step of the offset is removed, and again before each
            further step (end of section 5.2.1); 0 never removes it.
        restore_steps: steps in which the offset is removed (>= 1): step j leaves
            (1 - j / restore_steps) of the offset held when the removal began.
        time_step: sample time in s, in (0, 0.1] (10 ms in paper 001).
    """

    gain: typing.Tuple[float, ...] = (1.0e-4, 1.0e-3, 2.5e-3)
    threshold: typing.Tuple[float, ...] = (5.0, 3.0, 1.5)
    max_correction: typing.Tuple[float, ...] = (0.05, 0.2, 0.2)
    n_basis: int = 20
    alpha_x: float = 2.0
    width_scale: float = 0.75
    ridge: float = 1e-6
    hold_repetitions: int = 0
    restore_steps: int = 4
    time_step: float = 0.01

    def __post_init__(self):
        for name in ("gain", "threshold", "max_correction"):  # a scalar is one entry
            values = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            object.__setattr__(self, name, check_vector(name, values, lo=0.0, lo_open=True))
        n = len(self.gain)
        if len(self.threshold) != n or len(self.max_correction) != n:
            raise ValueError(
                "gain, threshold and max_correction must have one entry per degree of freedom, got "
                f"{len(self.gain)}, {len(self.threshold)} and {len(self.max_correction)}"
            )
        check_int("n_basis", self.n_basis, 2)
        check_positive("alpha_x", self.alpha_x)
        check_positive("width_scale", self.width_scale)
        check_non_negative("ridge", self.ridge)
        check_int("hold_repetitions", self.hold_repetitions, 0)
        check_int("restore_steps", self.restore_steps, 1)
        check_time_step("time_step", self.time_step)

    @property
    def n_dof(self) -> int:
        return len(self.gain)


class IlcOffsetMemory(LeafSystem):
    """Admittance feedback and an offset learned over repetitions, indexed by the phase.

    .. pydrake_system::

        name: IlcOffsetMemory
        input_ports:
        - phase
        - reference_position
        - force_error
        - relative_velocity (optional)
        output_ports:
        - commanded_position
        - offset
        - error_norm
        - repetition

    Every ``time_step`` h the system reads the DMP's phase chi, its position q_DMP(chi)
    (``reference_position``, n) and the force error e_q = F_d(chi) - F (``force_error``, n,
    the wrench the robot exerts on the patient in the coordinates dual to q) and outputs

    - ``commanded_position`` q_c = q_DMP(chi) + phi_l(chi) + K e_q, eq. 14, with the offset
      phi_l(chi) of eq. 18 learned up to repetition l, the correction phi_l + K e_q clipped
      to +-``max_correction`` (a safety limit);
    - ``offset`` phi_l(chi) (n);
    - ``error_norm`` epsilon = |max(|e_q| - threshold, 0)|, the excess of the force error
      over the therapist's threshold, for PhaseStoppingDmp's eq. 15: the phase slows only
      while the force passes the threshold (section 5.2.1);
    - ``repetition`` l, the number of repetitions finished.

    Offset learning (eqs. 17-19). Each step adds the sample delta_t = phi_l(chi_t) + K e_q(chi_t)
    (eq. 17, as commanded after the clip) to the normal equations of eq. 19's least squares
    over the kernels r(chi) = Psi(chi) chi / sum Psi(chi) of eq. 18, A += w r r^T,
    B += w r delta^T. The weight w = ln(chi_{t-1} / chi_t) is the nominal time the step
    advanced, so every repetition contributes the same sampling of the phase however long
    the phase stopping made it (section 4.4: "all trials have the same phase even though they
    have different durations"), and a held phase adds nothing. When the phase jumps back up
    (the DMP starting its next repetition, ``PhaseStoppingDmpParams.repetitions``) the
    repetition has ended, an event inside this update: if |e_q| passed the threshold in it,
    the new weights solve (A + ridge) W = B and phi_{l+1} is the fit of delta (eq. 19);
    otherwise the offset is kept (the patient holds the adapted exercise) and, after
    ``hold_repetitions`` such repetitions, one step of it is removed (range restoring, end
    of section 5.2.1). A repetition that passes the threshold again learns from the offset it
    has, and the count starts over.

    Choices where the paper is unclear. The threshold gates the learning per repetition
    rather than sample by sample: a gate sample by sample puts a step into q_c where the force
    crosses the threshold, and a learning that stops at the threshold approaches it from
    above without ever passing under it; learning from the whole repetition's error while any
    of it passes the threshold lowers the whole profile, so the exercise keeps its shape while
    its range shrinks (Fig. 10) and the first repetition wholly under the threshold ends the
    adaptation (Fig. 9). Eq. 14's admittance term K e_q acts throughout, as printed. The
    phase-stopping error is the excess over the threshold, not |e_q| itself, since the paper
    stops the phase only "whenever the sensed forces exceed a threshold" (section 5.2.1).

    Safe states. A non-finite input (phase, reference or force error) holds the last
    command, adds no sample, outputs epsilon = inf (which holds PhaseStoppingDmp) and is
    counted (``GetFaultCount``). ``relative_velocity`` (optional, the emergency stop's) at 0
    suspends the learning while the exercise is held: no sample is added and the threshold
    does not count, but q_c = q_DMP + phi + K e_q goes on following the force (with the
    phase held, q_DMP and phi stand still), so the command the stop returns to moves
    continuously and the hand-back makes no jump (a command frozen at the press would jump
    by K times the force's change when the exercise resumes). Before the first active sample
    (e.g. while the foot settles and the sensor is tared) the memory holds its initial
    command. A threshold below the resting force (|e_q| above it at the first active
    sample, chi = 1 at rest) would adapt at rest and stop the phase for ever: it raises a
    RuntimeError naming ``threshold``. Outputs are state (one step behind the inputs), so no
    algebraic loop.

    Stability (section 4.8). Against a stiffness K_s the force falls by eq. 25's
    1 / (1 + K_s K) per repetition at low frequency (measured on the 3-PRS with the foot:
    0.9526 against 0.9524 predicted). Eq. 26 as printed (Q = I) cannot hold for a loop with
    lag; it is the least-squares fit of eq. 19 over M kernels, a low-pass in the phase (eq.
    23's Q), that makes the learning converge, and eq. 14's feedback within the repetition
    must itself be stable (on the 3-PRS a low-passed force sensor is needed):
    notebooks/ankle_ilc_stability.ipynb.

    Args:
        params: see IlcOffsetParams (its length n sets the ports' sizes).
        initial_position: (n,) the command before the first active sample (default zeros;
            the ankle experiment passes the robot's home pose).

    References:
        Abu-Dakka et al., "Passive Exercise Adaptation for Ankle Rehabilitation Based on
        Learning Control Framework", Sensors 20(21), 2020 (paper 001), eqs. 14, 15, 17-19,
        sections 4.4-4.7 and 5.2.1.
    """

    def __init__(self, params: IlcOffsetParams = IlcOffsetParams(), initial_position=None):
        super().__init__()
        if not isinstance(params, IlcOffsetParams):
            raise ValueError(f"params must be an IlcOffsetParams, got {type(params)}")
        n, m = params.n_dof, params.n_basis
        self._n, self._m, self._params = n, m, params
        self._centers = rbf_centers(m, params.alpha_x)
        self._sigmas = rbf_sigmas(self._centers, params.width_scale)
        self._gain = np.array(params.gain)
        self._threshold = np.array(params.threshold)
        self._limit = np.array(params.max_correction)
        # the same as plain floats, for the step (see ``_update``)
        self._gain_list = [float(v) for v in params.gain]
        self._threshold_list = [float(v) for v in params.threshold]
        self._limit_list = [float(v) for v in params.max_correction]
        start = np.zeros(n) if initial_position is None else np.asarray(initial_position, float)
        if start.shape != (n,) or not np.all(np.isfinite(start)):
            raise ValueError(f"initial_position must be {n} finite numbers, got {initial_position!r}")
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self._reference = self.DeclareVectorInputPort("reference_position", n)
        self._error = self.DeclareVectorInputPort("force_error", n)
        self._nu = self.DeclareVectorInputPort("relative_velocity", 1)
        self._q_c = self.DeclareDiscreteState(start)
        self._offset = self.DeclareDiscreteState(n)
        self._eps = self.DeclareDiscreteState(1)
        self._reps = self.DeclareDiscreteState(1)
        self._weights = self.DeclareDiscreteState(m * n)
        self._restore_from = self.DeclareDiscreteState(m * n)
        self._normal = self.DeclareDiscreteState(m * m + m * n)  # A, B of eq. 19
        # [previous phase, passed this repetition, repetitions held, restore step, faults,
        #  clips, started, largest excess this repetition]
        self._internal = self.DeclareDiscreteState(np.array([1.0, 0, 0, 0, 0, 0, 0, 0]))
        self.DeclareStateOutputPort("commanded_position", self._q_c)
        self.DeclareStateOutputPort("offset", self._offset)
        self.DeclareStateOutputPort("error_norm", self._eps)
        self.DeclareStateOutputPort("repetition", self._reps)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=params.time_step, offset_sec=0.0, update=self._update
        )

    @property
    def params(self) -> IlcOffsetParams:
        return self._params

    @property
    def n_dof(self) -> int:
        return self._n

    def _regressor(self, x: float) -> np.ndarray:
        """r(chi) = Psi(chi) chi / sum Psi(chi) of eq. 18 (M,)."""
        q = 0.5 * ((x - self._centers) / self._sigmas) ** 2
        psi = np.exp(q.min() - q)
        return psi * (x / psi.sum())

    def EvalOffset(self, weights: np.ndarray, phase) -> np.ndarray:
        """phi(chi) of eq. 18 for weights (M, n) at a phase (scalar -> (n,), (T,) -> (T, n))."""
        x = np.atleast_1d(np.asarray(phase, float))
        out = np.array([self._regressor(float(v)) for v in x]) @ np.asarray(weights).reshape(self._m, self._n)
        return out[0] if np.ndim(phase) == 0 else out

    def _end_repetition(self, internal, weights, restore_from, normal):
        """The offset for the next repetition (eq. 19 or a restoring step), at the boundary."""
        m, n, p = self._m, self._n, self._params
        passed, held, step = internal[1] > 0, int(internal[2]), int(internal[3])
        if passed:
            a = normal[: m * m].reshape(m, m)
            b = normal[m * m :].reshape(m, n)
            ridge = p.ridge * max(np.trace(a) / m, 1e-12)
            weights = np.linalg.solve(a + ridge * np.eye(m), b).ravel()
            held, step = 0, 0
        elif p.hold_repetitions > 0 and np.any(weights != 0.0):
            held += 1
            if held >= p.hold_repetitions:
                if step == 0:
                    restore_from = weights.copy()
                step += 1
                weights = restore_from * max(0.0, 1.0 - step / p.restore_steps)
                held = 0
        internal[1:4] = (0.0, held, step)
        internal[7] = 0.0
        return weights, restore_from

    def _update(self, context, discrete_state):
        # The n-vectors (force error, offset, command: 3 on the ankle) are handled as plain
        # floats and lists, element by element in the order of the vector form: in pydrake
        # each numpy call on a 3-vector costs about a microsecond, a dozen times the float
        # arithmetic. numpy stays where the arrays are long (the M kernels, eq. 19's normal
        # equations) and for the products it rounds with fused multiply-adds (eq. 18's
        # offset, the norm of the excess), so the results are the same to the bit. The
        # update starts from the current state (Drake's DiscreteValues), so the groups that
        # change only at a repetition's end (the weights, the count) are written only then,
        # and eq. 19's sums in place.
        m, n = self._m, self._n
        states = context.get_discrete_state()
        internal = states.get_value(self._internal).tolist()
        suspended = self._nu.HasValue(context) and float(self._nu.Eval(context)[0]) == 0.0
        if suspended and internal[6] == 0.0:
            return  # not started yet (the foot settling, the sensor taring): hold the start
        x = float(self._phase.Eval(context)[0])
        reference = self._reference.Eval(context).tolist()
        e = self._error.Eval(context).tolist()
        if not (
            math.isfinite(x) and all(math.isfinite(v) for v in reference) and all(math.isfinite(v) for v in e)
        ):
            internal[4] += 1.0  # the command held (the update starts from it)
            discrete_state.get_mutable_value(self._eps)[0] = math.inf
            discrete_state.set_value(self._internal, np.array(internal))
            return
        excess = [max(abs(ej) - tj, 0.0) for ej, tj in zip(e, self._threshold_list, strict=True)]
        passed = any(v > 0.0 for v in excess)
        if internal[6] == 0.0 and not suspended:
            if passed:
                k = int(np.argmax(excess))
                raise RuntimeError(
                    f"IlcOffsetMemory: threshold[{k}] = {self._threshold[k]} is below the force error "
                    f"at rest, |e_q[{k}]| = {abs(e[k]):.4g} at the first sample (phase {x:.4g}): the "
                    f"memory would adapt at rest and hold the phase; raise threshold[{k}] above it"
                )
            internal[6] = 1.0
        weights = states.get_value(self._weights)
        normal = discrete_state.get_mutable_value(self._normal)  # A, B of eq. 19, as they are
        x_prev = internal[0]
        if x > x_prev + 1e-12:  # the phase jumped back: a repetition has ended
            restore_from = states.get_value(self._restore_from).copy()
            weights, restore_from = self._end_repetition(internal, weights.copy(), restore_from, normal)
            discrete_state.set_value(self._weights, weights)
            discrete_state.set_value(self._restore_from, restore_from)
            normal[:] = 0.0
            discrete_state.get_mutable_value(self._reps)[0] = states.get_value(self._reps)[0] + 1.0
            x_prev = 1.0
        r = self._regressor(x)
        offset = r @ weights.reshape(m, n)  # eq. 18
        gains = self._gain_list  # eq. 17's delta, eq. 14's correction:
        raw = [oj + gj * ej for oj, gj, ej in zip(offset.tolist(), gains, e, strict=True)]
        correction = [
            -lj if v < -lj else lj if v > lj else v for v, lj in zip(raw, self._limit_list, strict=True)
        ]
        if correction != raw:
            internal[5] += 1.0
        w = math.log(max(x_prev, x) / x)  # nominal time advanced this step
        if w > 0.0 and not suspended:
            normal[: m * m] += w * np.multiply.outer(r, r).ravel()
            normal[m * m :] += w * np.multiply.outer(r, correction).ravel()
        if passed and not suspended:
            internal[1] = 1.0
            internal[7] = max(internal[7], max(excess))
        internal[0] = x
        discrete_state.set_value(
            self._q_c, np.array([qj + cj for qj, cj in zip(reference, correction, strict=True)])
        )
        discrete_state.set_value(self._offset, offset)
        # |excess|; 0 exactly when no entry passes (np.linalg.norm's value there)
        discrete_state.get_mutable_value(self._eps)[0] = float(np.linalg.norm(excess)) if passed else 0.0
        discrete_state.set_value(self._internal, np.array(internal))

    # -- context access --------------------------------------------------------------------
    def GetWeights(self, context) -> np.ndarray:
        """The offset's weights w of eq. 18 in use (M, n)."""
        return context.get_discrete_state(self._weights).get_value().reshape(self._m, self._n).copy()

    def SetWeights(self, context, weights) -> None:
        """Sets the offset's weights (M, n), e.g. to carry a learned offset to a new session."""
        w = np.asarray(weights, float)
        if w.shape != (self._m, self._n) or not np.all(np.isfinite(w)):
            raise ValueError(f"weights must be a finite ({self._m}, {self._n}) array, got shape {w.shape}")
        context.SetDiscreteState(self._weights, w.ravel())

    def GetFaultCount(self, context) -> int:
        """Steps with a non-finite input (the command held)."""
        return int(context.get_discrete_state(self._internal).GetAtIndex(4))

    def GetClipCount(self, context) -> int:
        """Steps whose correction was clipped to max_correction."""
        return int(context.get_discrete_state(self._internal).GetAtIndex(5))

    def GetRestoreStep(self, context) -> int:
        """Range-restoring steps taken since the last adaptation (0 while adapting)."""
        return int(context.get_discrete_state(self._internal).GetAtIndex(3))

    def IsAdaptingThisRepetition(self, context) -> bool:
        """True once |e_q| has passed the threshold in the repetition under way."""
        return bool(context.get_discrete_state(self._internal).GetAtIndex(1) > 0)
