"""The reversible dynamic movement primitive of paper 000 (eqs. 1-4 and 7-10)."""

import dataclasses as dc
import math
import typing

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from rehab_drake.learning.rdmp import RdmpModel


@dc.dataclass(frozen=True)
class RdmpParams:
    """Parameters of ReversibleDmp; the defaults are paper 000's values (section IV-C).

    Attributes:
        K: stiffness of eq. 1 (> 0); K = 1, D = 2 is critically damped.
        D: damping of eq. 1 (> 0).
        alpha_x: canonical-system decay (> 0); must equal the model's.
        tau: temporal factor in s (> 0); None takes the demonstration's duration.
        time_step: sample time T_s of the control system in s, in (0, 0.1].
        nu_max: largest |nu| the phase follows (> 0). The paper keeps nu in [-1, 1] ("the
            nominal velocity will not be exceeded"); an input beyond it is saturated at run
            time and counted (see ``saturation_count``).
    """

    K: float = 1.0
    D: float = 2.0
    alpha_x: float = 2.0
    tau: typing.Optional[float] = None
    time_step: float = 0.01
    nu_max: float = 1.0

    def __post_init__(self):
        for name in ("K", "D", "alpha_x", "nu_max"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite value > 0, got {value}")
        if self.tau is not None and not (math.isfinite(self.tau) and self.tau > 0):
            raise ValueError(f"tau must be None or a finite value > 0 s, got {self.tau}")
        if not (math.isfinite(self.time_step) and 0 < self.time_step <= 0.1):
            raise ValueError(f"time_step must be in (0, 0.1] s, got {self.time_step}")


def _error_transition(K: float, D: float, h: float) -> np.ndarray:
    """expm([[0, 1], [-K, -D]] h): the exact step of e'' = -D e' - K e."""
    a = np.array([[0.0, 1.0], [-K, -D]]) * h
    # scaling and squaring of a Taylor series; the 2x2 matrix is tiny
    k = max(0, int(math.ceil(math.log2(max(np.abs(a).sum(axis=1).max(), 1e-300)))) + 1)
    a = a / 2**k
    out = np.eye(2)
    term = np.eye(2)
    for i in range(1, 20):
        term = term @ a / i
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


class ReversibleDmp(LeafSystem):
    """Reversible DMP whose phase a relative velocity nu moves forward or backward.

    .. pydrake_system::

        name: ReversibleDmp
        input_ports:
        - relative_velocity
        output_ports:
        - phase
        - position
        - velocity
        - acceleration

    Every ``time_step`` T_s the system reads nu_k and advances, for all n degrees of
    freedom at once (one phase shared by all, as section III-A says):

    - the canonical system of eq. 9, tau x' = -nu alpha_x x, solved exactly with nu held
      over the step: x_{k+1} = x_k exp(-nu_k alpha_x T_s / tau), clipped to [x_f, x_0]
      (section III-A); while clipped the phase rate and its derivative are zero;
    - x'' from eq. 10 with nu' = (nu_k - nu_{k-1}) / T_s;
    - the desired trajectory y_x (eq. 2-3) and its derivatives from eqs. 7-8 through the
      model's analytic df_p/dx and d2f_p/dx2;
    - the transformation system of eq. 1, y'' = y_x'' - D (y' - y_x') - K (y - y_x). Writing
      e = y - y_x, eq. 1 is the homogeneous e'' = -D e' - K e; it is integrated exactly
      (matrix exponential over T_s), and y = y_x + e. Started on the path (the default
      context), e stays 0, so the position equals the demonstration at the current phase
      whatever nu does; started off it (``SetState``), y converges with K and D.

    The outputs are state, so the system never forms an algebraic loop (a gate that reads
    ``phase`` and feeds ``relative_velocity`` back is fine). At run time a non-finite nu
    holds the phase (nu treated as 0) and |nu| > nu_max is saturated; both are counted
    (``fault_count``, ``saturation_count``), never passed on as NaN. K, D and tau are numeric
    parameters, so a sweep changes a Context instead of rebuilding the diagram. The system
    is float-only: its kernel window is chosen from the phase's value, which AutoDiff
    scalars would not differentiate through.

    Args:
        model: the fitted forcing term (``rehab_drake.learning.fit_rdmp``).
        params: see RdmpParams.

    References:
        Escarabajal et al., "Imitation Learning-based System for the Execution of Self-paced
        Robotic-assisted Passive Rehabilitation Exercises", IEEE RA-L 8(7), 2023, eqs. 1-10.
        Sidiropoulos and Doulgeri, "A Reversible Dynamic Movement Primitive formulation",
        ICRA 2021.
    """

    # indices of the internal state group
    _XDOT, _NU_PREV, _FAULTS, _SATURATIONS = 0, 1, 2, 3
    _N_INTERNAL_SCALARS = 4

    def __init__(self, model: RdmpModel, params: RdmpParams = RdmpParams()):
        super().__init__()
        if not isinstance(model, RdmpModel):
            raise ValueError(f"model must be an RdmpModel (from fit_rdmp), got {type(model)}")
        if abs(params.alpha_x - model.alpha_x) > 1e-12 * model.alpha_x:
            raise ValueError(
                f"params.alpha_x ({params.alpha_x}) must equal the model's alpha_x "
                f"({model.alpha_x}): the kernels were placed on that canonical system"
            )
        self._model = model
        self._params = params
        n = model.n_dof
        self._n = n
        self._h = params.time_step
        self._f0 = model.evaluate(model.x0)[0]
        tau = model.duration if params.tau is None else params.tau
        self._param_index = self.DeclareNumericParameter(
            BasicVector(np.array([params.K, params.D, tau]))
        )
        self._nu = self.DeclareVectorInputPort("relative_velocity", 1)
        x0, xdot0, y0, yd0, ydd0 = self._on_path(model.x0, 1.0, 0.0, params.alpha_x / tau)
        self._phase = self.DeclareDiscreteState(np.array([x0]))
        self._position = self.DeclareDiscreteState(y0)
        self._velocity = self.DeclareDiscreteState(yd0)
        self._acceleration = self.DeclareDiscreteState(ydd0)
        internal = np.zeros(self._N_INTERNAL_SCALARS + 2 * n)
        internal[self._XDOT] = xdot0
        internal[self._NU_PREV] = 1.0
        self._internal = self.DeclareDiscreteState(internal)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=params.time_step, offset_sec=0.0, update=self._update
        )
        self.DeclareStateOutputPort("phase", self._phase)
        self.DeclareStateOutputPort("position", self._position)
        self.DeclareStateOutputPort("velocity", self._velocity)
        self.DeclareStateOutputPort("acceleration", self._acceleration)
        # plain ints for the per-step accessors
        self._phase, self._position, self._velocity, self._acceleration, self._internal = (
            int(i)
            for i in (
                self._phase, self._position, self._velocity, self._acceleration, self._internal
            )
        )
        self._phi_key = None
        self._error_map(params.K, params.D)
        self._nu_max = params.nu_max
        self._xf, self._x0 = model.xf, model.x0
        # [1, k_s w] and the constant of eq. 2, so y_x = k_s f_p + (y_0 - k_s f_p(x_0))
        self._wext_scaled = np.hstack([np.ones((model.n_basis, 1)), model.weights * model.k_s])
        self._path_offset = np.zeros((3, n))
        self._path_offset[0] = model.y0 - model.k_s * self._f0

    # -- helpers ---------------------------------------------------------------------------
    @property
    def model(self) -> RdmpModel:
        return self._model

    @property
    def params(self) -> RdmpParams:
        return self._params

    def _error_map(self, K, D):
        """(3, 2) map from [e; e'] at step k to the error's share of [y; y'; y''] at k + 1.

        Updates ``self._phi`` (the exact step of eq. 1's error dynamics) when K or D change.
        """
        if (K, D) != self._phi_key:
            self._phi = _error_transition(K, D, self._h)
            self._phi_key = (K, D)
            self._error_rows = np.array([[1.0, 0.0], [0.0, 1.0], [-K, -D]]) @ self._phi
        return self._error_rows

    def _on_path(self, x, nu, nudot, a_over_tau):
        """Phase rate and the trajectory (y_x and derivatives) at phase x, nu (eqs. 2-10)."""
        m = self._model
        xdot = -nu * a_over_tau * x
        xddot = -a_over_tau * (nu * xdot + nudot * x)
        f, f1, f2 = m.evaluate(x)
        y = m.k_s * (f - self._f0) + m.y0
        yd = m.k_s * f1 * xdot
        ydd = m.k_s * (f2 * xdot * xdot + f1 * xddot)
        return x, xdot, y, yd, ydd

    # -- the step --------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        K, D, tau = context.get_numeric_parameter(self._param_index).get_value().tolist()
        h = self._h
        m = self._model
        x = context.get_discrete_state(self._phase).get_value()[0]
        internal = context.get_discrete_state(self._internal).get_value()
        nu_prev, faults, saturations = internal[1:4].tolist()
        nu = float(self._nu.Eval(context)[0])
        if not math.isfinite(nu):
            nu = 0.0
            faults += 1.0
        elif abs(nu) > self._nu_max:
            nu = math.copysign(self._nu_max, nu)
            saturations += 1.0
        a_over_tau = m.alpha_x / tau
        x_new = x * math.exp(-nu * a_over_tau * h)  # eq. 9, exact over the step
        clipped = False
        if x_new <= self._xf:
            x_new, clipped = self._xf, nu > 0
        elif x_new >= self._x0:
            x_new, clipped = self._x0, nu < 0
        if clipped:
            xdot = xddot = 0.0
        else:
            xdot = -nu * a_over_tau * x_new  # eq. 9
            xddot = -a_over_tau * (nu * xdot + (nu - nu_prev) / h * x_new)  # eq. 10
        # eqs. 2, 7, 8: rows y_x, y_x', y_x'' (k_s is folded into the weights)
        out = m._local(x_new, self._wext_scaled, xdot, xddot)
        out += self._path_offset
        e = internal[4:]
        has_error = e.any()
        if has_error:  # off the path: eq. 1's error, stepped exactly
            e = e.reshape(2, self._n)
            out += self._error_map(K, D) @ e
        discrete_state.set_value(self._phase, [x_new])
        discrete_state.set_value(self._position, out[0])
        discrete_state.set_value(self._velocity, out[1])
        discrete_state.set_value(self._acceleration, out[2])
        new_internal = discrete_state.get_mutable_value(self._internal)
        new_internal[:4] = (xdot, nu, faults, saturations)
        new_internal[4:] = (self._phi @ e).ravel() if has_error else 0.0

    # -- context access --------------------------------------------------------------------
    def SetState(self, context, phase: float, position=None, velocity=None, nu_prev=1.0):
        """Sets the phase (in [x_f, x_0]) and, optionally, a position and velocity off the path.

        Without ``position``/``velocity`` the system starts on the demonstrated path.
        """
        m = self._model
        if not (math.isfinite(phase) and m.xf <= phase <= m.x0):
            raise ValueError(f"phase must be in [x_f, x_0] = [{m.xf}, {m.x0}], got {phase}")
        K, D, tau = context.get_numeric_parameter(self._param_index).get_value()
        x, xdot, y, yd, ydd = self._on_path(phase, nu_prev, 0.0, m.alpha_x / tau)
        n = self._n
        for name, value in (("position", position), ("velocity", velocity)):
            if value is not None:
                value = np.asarray(value, float)
                if value.shape != (n,) or not np.all(np.isfinite(value)):
                    raise ValueError(f"{name} must be a finite array of size {n}, got {value}")
        e = np.zeros(n) if position is None else np.asarray(position, float) - y
        edot = np.zeros(n) if velocity is None else np.asarray(velocity, float) - yd
        context.SetDiscreteState(self._phase, [x])
        context.SetDiscreteState(self._position, y + e)
        context.SetDiscreteState(self._velocity, yd + edot)
        context.SetDiscreteState(self._acceleration, ydd - D * edot - K * e)
        internal = np.zeros(self._N_INTERNAL_SCALARS + 2 * n)
        internal[self._XDOT] = xdot
        internal[self._NU_PREV] = nu_prev
        internal[4 : 4 + n] = e
        internal[4 + n :] = edot
        context.SetDiscreteState(self._internal, internal)

    def fault_count(self, context) -> int:
        """Number of steps whose nu was not finite (the phase was held)."""
        return int(context.get_discrete_state(self._internal).get_value()[self._FAULTS])

    def saturation_count(self, context) -> int:
        """Number of steps whose |nu| exceeded nu_max (saturated)."""
        return int(context.get_discrete_state(self._internal).get_value()[self._SATURATIONS])

    def set_gains(self, context, K=None, D=None, tau=None):
        """Changes K, D or tau in ``context`` (numeric parameters), validated as RdmpParams."""
        values = context.get_numeric_parameter(self._param_index).get_value().copy()
        for i, (name, value) in enumerate((("K", K), ("D", D), ("tau", tau))):
            if value is not None:
                if not (math.isfinite(value) and value > 0):
                    raise ValueError(f"{name} must be a finite value > 0, got {value}")
                values[i] = value
        context.get_mutable_numeric_parameter(self._param_index).SetFromVector(values)
