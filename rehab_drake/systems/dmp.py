"""The DMP with phase stopping of paper 001 (eqs. 9-12, 15-16)."""

import dataclasses as dc
import math
import typing

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from rehab_drake.common.validation import (
    check_int,
    check_non_negative,
    check_positive,
    check_time_step,
    check_vector,
)
from rehab_drake.learning.dmp import DmpModel
from rehab_drake.systems.canonical import CanonicalSystem

__all__ = ["PhaseStoppingDmp", "PhaseStoppingDmpParams", "transformation_step"]


@dc.dataclass(frozen=True)
class PhaseStoppingDmpParams:
    """Parameters of PhaseStoppingDmp.

    Paper 001 fixes the structure (alpha_z = 4 beta_z, one phase, a 10 ms controller) but
    prints no values for the gains; the defaults are those of the DMP formulation it cites
    (Ijspeert et al. 2013: alpha_z = 25) and of paper 000's canonical system (alpha_x = 2),
    with a unit phase-stopping gain. Each is a choice stated here.

    Attributes:
        alpha_z: gain of eq. 9 (> 0); beta_z = alpha_z / 4. Must equal the model's.
        alpha_x: decay of the phase, eq. 11 (> 0). Must equal the model's.
        alpha_px: phase-stopping gain of eq. 15, per unit of epsilon (>= 0; 0 disables it).
        alpha_py: position coupling of eq. 16 (>= 0). 0 (the default) leaves it out: in
            paper 001 epsilon is the force error (section 4.5) and the robot is meant to leave
            q_DMP by eq. 14's correction, so pulling the DMP toward the measured position would
            undo that correction. With alpha_py > 0 the ``measured_position`` input must be
            connected.
        tau: temporal factor in s (> 0); None takes the demonstration's duration.
        time_step: sample time of the controller in s, in (0, 0.1] (10 ms in paper 001).
        repetitions: how many times the exercise runs (>= 1). When the phase has reached
            its end chi_f and repetitions remain, the next step starts the next repetition:
            the phase jumps back to 1 and the joints go on from where they are (an exercise
            that starts and ends at rest at one pose repeats without a jump). These
            boundaries are what ``IlcOffsetMemory`` learns at (paper 001, section 4.4: "all
            trials have the same phase even though they have different durations").
    """

    alpha_z: float = 25.0
    alpha_x: float = 2.0
    alpha_px: float = 1.0
    alpha_py: float = 0.0
    tau: typing.Optional[float] = None
    time_step: float = 0.01
    repetitions: int = 1

    def __post_init__(self):
        check_int("repetitions", self.repetitions, 1, 1000)  # paper 001 runs 15; 1000 are hours
        check_positive("alpha_z", self.alpha_z)
        check_positive("alpha_x", self.alpha_x)
        check_non_negative("alpha_px", self.alpha_px)
        check_non_negative("alpha_py", self.alpha_py)
        if self.tau is not None:
            check_positive("tau", self.tau, "s")
        check_time_step("time_step", self.time_step)

    @property
    def beta_z(self) -> float:
        """alpha_z / 4: eqs. 9-10 critically damped (section 4.2)."""
        return self.alpha_z / 4.0


_J = np.arange(20.0)
_INV_FACT = 1.0 / np.cumprod(np.concatenate([[1.0], _J[1:]]))


def transformation_step(alpha_z: float, beta_z: float, tau: float, s: float) -> tuple:
    """The exact step of eqs. 9-10 (paper 001), critically damped (alpha_z = 4 beta_z), over
    s > 0 s with the input u = alpha_z beta_z g + f linear over the step.

    Per degree of freedom, x = [q; z] obeys x' = A x + B u with A = [[0, 1/tau],
    [-alpha_z beta_z/tau, -alpha_z/tau]], B = [0; 1/tau]. A has the double eigenvalue
    lambda = -alpha_z / (2 tau), so exp(A r) = exp(lambda r) (I + r N) with N = A - lambda I
    nilpotent, and with E_m = int_0^s r^m exp(lambda r) dr:

        Phi = exp(lambda s) (I + s N),   I0 = E_0 I + E_1 N,   I1 = E_1 I + E_2 N,
        x_+ = Phi x + I0 B u_k + (I0 B - I1 B / s) (u_{k+1} - u_k).

    E_m is summed as a power series for |lambda s| <= 1 (no cancellation when nu, and so s,
    is tiny) and by parts otherwise.

    Returns:
        (Phi (2, 2), G0 (2,), G1 (2,)): x_+ = Phi x + G0 u_k + G1 (u_{k+1} - u_k).
    """
    if abs(alpha_z - 4.0 * beta_z) > 1e-12 * alpha_z:
        raise ValueError(f"alpha_z must be 4 beta_z, got {alpha_z} and {beta_z}")
    lam = -alpha_z / (2.0 * tau)
    ls = lam * s
    els = math.exp(ls)
    if abs(ls) <= 1.0:
        p = ls**_J * _INV_FACT
        e0 = s * float(p @ (1.0 / (_J + 1.0)))
        e1 = s * s * float(p @ (1.0 / (_J + 2.0)))
        e2 = s**3 * float(p @ (1.0 / (_J + 3.0)))
    else:
        e0 = (els - 1.0) / lam
        e1 = (s * els - e0) / lam
        e2 = (s * s * els - 2.0 * e1) / lam
    nil = np.array([[alpha_z / (2.0 * tau), 1.0 / tau], [-alpha_z * beta_z / tau, -alpha_z / (2.0 * tau)]])
    eye = np.eye(2)
    phi = els * (eye + s * nil)
    b = np.array([0.0, 1.0 / tau])
    i0b = (e0 * eye + e1 * nil) @ b
    i1b = (e1 * eye + e2 * nil) @ b
    return phi, i0b, i0b - i1b / s


class PhaseStoppingDmp(LeafSystem):
    """A DMP of n joints with one shared phase that slows while an error is large.

    .. pydrake_system::

        name: PhaseStoppingDmp
        input_ports:
        - error_norm
        - measured_position (optional)
        - relative_velocity (optional)
        output_ports:
        - phase
        - position
        - velocity

    Every ``time_step`` h the system reads epsilon_k (``error_norm``, epsilon = |e_q| of
    section 4.5) and advances all n degrees of freedom together:

    - the phase stopping of eq. 15, tau chi' = -alpha_x chi / (1 + alpha_px epsilon), read
      as the canonical system of paper 000's eq. 9 with the relative velocity
      nu = 1 / (1 + alpha_px epsilon); the phase steps exactly, clipped to [chi_f, 1]
      (``CanonicalSystem.step``, shared with ``ReversibleDmp``). With epsilon = 0 the phase
      reaches chi_f = exp(-alpha_x) after tau seconds;
    - the transformation system of eqs. 9-10 with alpha_z = 4 beta_z and the forcing term of
      eq. 12, f_q(chi) = D (sum_i w_i Psi_i / sum_i Psi_i) chi, D = diag(g - y_0), so a new
      goal (``SetGoal``) scales the movement's amplitude;
    - optionally the coupling term of eq. 16, tau q' = z + alpha_py (q~ - q), toward the
      ``measured_position`` q~ (see PhaseStoppingDmpParams.alpha_py);
    - optionally a ``relative_velocity`` nu_ext in [0, 1] that multiplies eq. 15's nu: 0
      holds the whole DMP (the phase and the joints), as ``SoftEmergencyStop`` asks while
      its button is pressed (section 4.7); unconnected, it is 1. A value outside [0, 1] or
      non-finite holds the DMP for the step and is counted as a fault.

    Choice where the paper is unclear. Eq. 15 slows only the phase; the second-order system
    of eqs. 9-10 would then keep moving toward the attractor of the frozen forcing term, and a
    "stopped" exercise would drift away from the demonstrated pose. Here nu scales time for
    the whole DMP, as paper 000's relative velocity does (tau -> tau / nu in eqs. 9-11): the
    DMP advances by nu h of its nominal time each step, so for any nu the position follows
    the demonstrated path over the phase, and when the phase stops the position stops with
    it. Eqs. 9-10 are linear in (q, z) and are integrated exactly over the step
    (``transformation_step``, with f_q linear over the step between its values at chi_k and
    chi_{k+1}).

    The phase rests at chi_f once it has run out (the end of a repetition, ``IsFinished``);
    the DMP then settles on g + f_q(chi_f) / (alpha_z beta_z), which is the goal g when the
    demonstration ends at rest (its forcing term, tau^2 q'' - alpha_z (beta_z (g - q) -
    tau q'), is then zero at the end).

    Outputs are state, so the system never forms an algebraic loop. At run time a non-finite
    or negative epsilon (a norm cannot be negative) holds the whole DMP for that step (nu
    treated as 0) and is counted (``GetFaultCount``), as is a non-finite measured position
    (its coupling is skipped); nothing non-finite reaches an output. tau, the goal g and the
    start y_0 that eq. 12's D uses are numeric parameters, so a sweep changes a Context.
    The system is float-only (its kernel window is chosen from the phase's value).

    Args:
        model: the fitted forcing term (``rehab_drake.learning.fit_dmp``).
        params: see PhaseStoppingDmpParams.
        goal: (n,) goal g; None takes the demonstration's.
        start: (n,) start y_0 of the movement (the initial position); None takes the
            demonstration's.

    References:
        Abu-Dakka et al., "Passive Exercise Adaptation for Ankle Rehabilitation Based on
        Learning Control Framework", Sensors 20(21), 2020 (paper 001), eqs. 9-12 and 15-16.
        Ijspeert, Nakanishi and Schaal, "Movement imitation with nonlinear dynamical systems
        in humanoid robots", ICRA 2002 (phase stopping). Ijspeert et al., "Dynamical
        movement primitives", Neural Computation 25, 2013.
    """

    def __init__(
        self,
        model: DmpModel,
        params: PhaseStoppingDmpParams = PhaseStoppingDmpParams(),
        goal=None,
        start=None,
    ):
        super().__init__()
        if not isinstance(model, DmpModel):
            raise ValueError(f"model must be a DmpModel (from fit_dmp), got {type(model)}")
        if not isinstance(params, PhaseStoppingDmpParams):
            raise ValueError(f"params must be a PhaseStoppingDmpParams, got {type(params)}")
        for name in ("alpha_x", "alpha_z"):
            mine, theirs = getattr(params, name), getattr(model, name)
            if abs(mine - theirs) > 1e-12 * theirs:
                raise ValueError(
                    f"params.{name} ({mine}) must equal the model's {name} ({theirs}): the "
                    "forcing term was fitted with it"
                )
        n = model.n_dof
        goal = model.g if goal is None else np.array(check_vector("goal", goal, n))
        start = model.y0 if start is None else np.array(check_vector("start", start, n))
        self._model = model
        self._params = params
        self._n = n
        self._h = params.time_step
        self._az, self._bz = model.alpha_z, model.beta_z
        self._canonical = CanonicalSystem(alpha_x=model.alpha_x, xf=model.xf, x0=model.x0)
        self._wext = np.hstack([np.ones((model.n_basis, 1)), model.basis.weights])
        self._scaled = model.scaled
        self._cache = {}
        # The step's constants as plain floats and lists (see ``_update``): the model's
        # properties (xf reads an array element) and numpy scalars cost more per call.
        self._xf, self._x0, self._alpha_x = model.xf, model.x0, model.alpha_x
        self._alpha_px, self._alpha_py = params.alpha_px, params.alpha_py
        self._repetitions = params.repetitions
        self._k = self._az * self._bz
        self._scaled_list = [bool(v) for v in model.scaled]
        self._last_basis = None  # (chi, the normalised expansion at chi), see ``_basis``
        tau = model.duration if params.tau is None else params.tau
        self._param_index = self.DeclareNumericParameter(BasicVector(np.concatenate([[tau], goal, start])))
        self._epsilon = self.DeclareVectorInputPort("error_norm", 1)
        self._measured = self.DeclareVectorInputPort("measured_position", n)
        self._nu_ext = self.DeclareVectorInputPort("relative_velocity", 1)
        groups = [
            self.DeclareDiscreteState(np.array([model.x0])),
            self.DeclareDiscreteState(np.array(start, float)),
            self.DeclareDiscreteState(n),
            # [z (n) of eqs. 9-10, nu_{k-1}, fault count, repetition index]
            self.DeclareDiscreteState(np.concatenate([np.zeros(n), [1.0, 0.0, 0.0]])),
        ]
        for name, group in zip(("phase", "position", "velocity"), groups, strict=False):
            self.DeclareStateOutputPort(name, group)
        self._phase, self._position, self._velocity, self._internal = (int(g) for g in groups)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=params.time_step, offset_sec=0.0, update=self._update
        )

    # -- facts -----------------------------------------------------------------------------
    @property
    def model(self) -> DmpModel:
        return self._model

    @property
    def params(self) -> PhaseStoppingDmpParams:
        return self._params

    @property
    def canonical(self) -> CanonicalSystem:
        return self._canonical

    # -- helpers ---------------------------------------------------------------------------
    def _basis(self, x: float) -> list:
        """sum_i w_i Psi_i(chi) / sum_i Psi_i(chi) of eq. 12 at a scalar phase chi (n floats):
        f_q(chi) = D (this) chi. Memoised on the last phase (a pure function of chi): each
        step needs it at chi_k and chi_{k+1}, and chi_{k+1} is the next step's chi_k, so a
        step evaluates the kernels once instead of twice (an evaluation is some twenty numpy
        calls)."""
        last = self._last_basis
        if last is not None and last[0] == x:
            return last[1]
        value = self._model.basis.evaluate_local(x, self._wext)[0].tolist()
        self._last_basis = (x, value)
        return value

    def _transition(self, s, tau):
        """(Phi, G0, G1) of eqs. 9-10 over s seconds of nominal time with the input
        u = alpha_z beta_z g + f_q linear over the step: [q; z]_+ = Phi [q; z] + G0 u_k
        + G1 (u_{k+1} - u_k). Phi is an array, G0 and G1 lists of floats (for ``_update``).
        Cached by (s, tau): a constant epsilon reuses one."""
        key = (s, tau)
        hit = self._cache.get(key)
        if hit is None:
            phi, g0, g1 = transformation_step(self._az, self._bz, tau, s)
            hit = (phi, g0.tolist(), g1.tolist())
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    # -- the step --------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        # The n-vectors here are a few entries (3 on the ankle), so the step works on plain
        # floats and lists: in pydrake each numpy call on a 3-vector costs about a
        # microsecond, a dozen times the float arithmetic. The operations are those of the
        # vector form (eqs. 9-12, 15-16), element by element in the same order, so the
        # results are the same to the bit. The one numpy call left, Phi [q; z], is a matrix
        # product that numpy rounds with fused multiply-adds, which plain floats cannot
        # reproduce.
        h, n = self._h, self._n
        states = context.get_discrete_state()
        (x,) = states.get_value(self._phase).tolist()
        y = states.get_value(self._position).tolist()
        internal = states.get_value(self._internal).tolist()
        z = internal[:n]
        nu_prev, faults, repetition = internal[n:]
        if x <= self._xf and repetition + 1 < self._repetitions:
            x, repetition = self._x0, repetition + 1  # the next repetition starts
        p = context.get_numeric_parameter(self._param_index).get_value().tolist()
        tau, g, y0 = p[0], p[1 : n + 1], p[n + 1 :]
        eps = float(self._epsilon.Eval(context)[0])
        if math.isfinite(eps) and eps >= 0.0:
            # eq. 15 as a relative velocity: ``phase_stop_nu`` without its argument checks
            # (eps has just passed them, alpha_px did at construction)
            nu = 1.0 / (1.0 + self._alpha_px * eps)
        else:
            nu, faults = 0.0, faults + 1.0  # hold the DMP this step
        if self._nu_ext.HasValue(context):
            nu_ext = float(self._nu_ext.Eval(context)[0])
            if 0.0 <= nu_ext <= 1.0:  # False for NaN
                nu *= nu_ext
            else:
                nu, faults = 0.0, faults + 1.0
        x_new = self._canonical.step(x, nu, nu_prev, self._alpha_x / tau, h).x  # eq. 15
        s = nu * h  # nominal time advanced by the transformation system
        if s > 0.0:
            k, scaled = self._k, self._scaled_list
            fx, fx_new = self._basis(x), self._basis(x_new)
            phi, (a0, a1), (b0, b1) = self._transition(s, tau)
            free = (phi @ np.array((y, z))).tolist()  # Phi [q; z]
            y_new, z_new = [], []
            for j in range(n):  # eqs. 9-10 per degree of freedom
                gj = g[j]
                amplitude = gj - y0[j] if scaled[j] else 1.0  # eq. 12's D
                base = k * gj
                u0 = base + amplitude * fx[j] * x  # alpha_z beta_z g + f_q(chi_k), eq. 12
                u1 = base + amplitude * fx_new[j] * x_new
                du = u1 - u0
                y_new.append(free[0][j] + a0 * u0 + b0 * du)
                z_new.append(free[1][j] + a1 * u0 + b1 * du)
        else:
            y_new, z_new = y, z
        c = nu / tau
        v_new = [c * zj for zj in z_new]
        if self._alpha_py > 0.0:  # eq. 16's coupling, as an exact relaxation over h
            q_meas = self._measured.Eval(context).tolist()
            if all(math.isfinite(v) for v in q_meas):
                alpha_py = self._alpha_py
                relax = 1.0 - math.exp(-alpha_py * h / tau)
                rate = alpha_py / tau
                pull = [qm - yj for qm, yj in zip(q_meas, y_new, strict=True)]
                y_new = [yj + relax * pj for yj, pj in zip(y_new, pull, strict=True)]
                v_new = [vj + rate * pj for vj, pj in zip(v_new, pull, strict=True)]
            else:
                faults += 1.0
        discrete_state.get_mutable_value(self._phase)[0] = x_new
        discrete_state.set_value(self._position, np.array(y_new))
        discrete_state.set_value(self._velocity, np.array(v_new))
        discrete_state.set_value(self._internal, np.array([*z_new, nu, faults, repetition]))

    # -- context access --------------------------------------------------------------------
    def SetState(self, context, phase: float | None = None, position=None, velocity=None):
        """Sets the phase (in [chi_f, 1], default 1), the position (default: the start y_0)
        and the velocity (default 0; read at nu = 1), and clears the fault count and the
        repetition index."""
        m, n = self._model, self._n
        phase = m.x0 if phase is None else phase
        if not (math.isfinite(phase) and m.xf <= phase <= m.x0):
            raise ValueError(f"phase must be in [x_f, x_0] = [{m.xf}, {m.x0}], got {phase}")
        p = context.get_numeric_parameter(self._param_index).get_value()
        tau = float(p[0])
        y = p[n + 1 :].copy() if position is None else np.array(check_vector("position", position, n))
        v = np.zeros(n) if velocity is None else np.array(check_vector("velocity", velocity, n))
        context.SetDiscreteState(self._phase, [phase])
        context.SetDiscreteState(self._position, y)
        context.SetDiscreteState(self._velocity, v)
        context.SetDiscreteState(self._internal, np.concatenate([tau * v, [1.0, 0.0, 0.0]]))

    def SetGoal(self, context, goal, start=None):
        """Changes the goal g (and optionally the start y_0) of eqs. 9 and 12 in ``context``:
        eq. 12's D = diag(g - y_0) rescales the movement. The state is left as it is."""
        n = self._n
        values = context.get_numeric_parameter(self._param_index).get_value().copy()
        values[1 : n + 1] = check_vector("goal", goal, n)
        if start is not None:
            values[n + 1 :] = check_vector("start", start, n)
        context.get_mutable_numeric_parameter(self._param_index).SetFromVector(values)

    def SetTau(self, context, tau: float):
        """Changes the temporal factor tau (s, > 0) in ``context``."""
        values = context.get_numeric_parameter(self._param_index).get_value().copy()
        values[0] = check_positive("tau", tau, "s")
        context.get_mutable_numeric_parameter(self._param_index).SetFromVector(values)

    def GetFaultCount(self, context) -> int:
        """Number of steps with a non-finite or negative epsilon (DMP held) or a non-finite
        measured position (coupling skipped)."""
        return int(context.get_discrete_state(self._internal).get_value()[self._n + 1])

    def GetRelativeVelocity(self, context) -> float:
        """The nu of the last step, 1 / (1 + alpha_px epsilon) (0 after a fault)."""
        return float(context.get_discrete_state(self._internal).get_value()[self._n])

    def GetRepetition(self, context) -> int:
        """Index of the repetition under way (0 for the first; ``params.repetitions``)."""
        return int(context.get_discrete_state(self._internal).get_value()[self._n + 2])

    def IsFinished(self, context) -> bool:
        """True once the phase of the last repetition has reached its end chi_f."""
        done = self.GetRepetition(context) + 1 >= self._params.repetitions
        return bool(done and context.get_discrete_state(self._phase).GetAtIndex(0) <= self._model.xf)
