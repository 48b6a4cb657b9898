"""Passive ankle moments of paper 001 Table 1: the moment-angle curves (PassiveMomentCurve,
AnkleMomentCurves) and the system that applies them to the plant (PassiveAnkleTorque)."""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from rehab_drake.limbs.foot.params import FootParams
from rehab_drake.limbs.foot.plant import FootHandles

#: f is continued linearly beyond 1.25 times the range (bounded stiffness).
LINEAR_BEYOND = 1.25


def _f(u, k):
    """(exp(k u) - 1) / (exp(k) - 1), continued linearly (C1) beyond u = LINEAR_BEYOND."""
    if isinstance(u, float):  # the per-step path: math, no arrays
        den = math.expm1(k)
        if u > LINEAR_BEYOND:
            return (
                math.expm1(k * LINEAR_BEYOND) + k * math.exp(k * LINEAR_BEYOND) * (u - LINEAR_BEYOND)
            ) / den
        return math.expm1(k * u) / den
    u = np.asarray(u, float)
    den = math.expm1(k)
    uc = np.minimum(u, LINEAR_BEYOND)
    val = np.expm1(k * uc) / den
    slope = k * math.exp(k * LINEAR_BEYOND) / den
    return np.where(u > LINEAR_BEYOND, val + slope * (u - LINEAR_BEYOND), val)


class PassiveMomentCurve:
    """One ankle joint's passive moment-angle curve: tau(0) = 0, tau(pos_range) = -pos_moment,
    tau(-neg_range) = +neg_moment, exponential with exponent ``shape`` per range."""

    def __init__(self, pos_range, neg_range, pos_moment, neg_moment, shape):
        self.pos_range, self.neg_range = pos_range, neg_range
        self.shape = shape
        # tau(theta) = -a f(theta/pos) + b f(-theta/neg); two linear conditions on a, b.
        A = np.array(
            [
                [-1.0, float(_f(-pos_range / neg_range, shape))],
                [-float(_f(-neg_range / pos_range, shape)), 1.0],
            ]
        )
        self.a, self.b = np.linalg.solve(A, np.array([-pos_moment, neg_moment]))

    def __call__(self, theta):
        k = self.shape
        return -self.a * _f(theta / self.pos_range, k) + self.b * _f(-theta / self.neg_range, k)

    def slope(self, theta):
        """d tau / d theta (Nm/rad)."""
        k = self.shape

        def df(u):
            den = math.expm1(k)
            return np.where(
                u > LINEAR_BEYOND,
                k * math.exp(k * LINEAR_BEYOND) / den,
                k * np.exp(k * np.minimum(u, LINEAR_BEYOND)) / den,
            )

        theta = np.asarray(theta, float)
        return (
            -self.a * df(theta / self.pos_range) / self.pos_range
            - self.b * df(-theta / self.neg_range) / self.neg_range
        )


def AnkleMomentCurves(params: FootParams):
    """(dorsiflexion curve, inversion curve) of ``params`` (healthy or injured ranges)."""
    r = params.ranges()
    df = PassiveMomentCurve(
        r["dorsiflexion"],
        r["plantarflexion"],
        params.dorsiflexion_moment,
        params.plantarflexion_moment,
        params.shape,
    )
    inv = PassiveMomentCurve(
        r["inversion"], r["eversion"], params.inversion_moment, params.eversion_moment, params.shape
    )
    return df, inv


class PassiveAnkleTorque(LeafSystem):
    """Passive ankle moments of paper 001 Table 1, as generalized forces for the plant.

    .. pydrake_system::

        name: PassiveAnkleTorque
        input_ports:
        - plant_state
        output_ports:
        - ankle_torque
        - generalized_force

    ``plant_state`` is the plant's full state [q; v]. ``ankle_torque`` is
    [tau_dorsiflexion, tau_inversion] (Nm; anatomical signs, + = moment toward dorsiflexion /
    inversion) from the curves of AnkleMomentCurves, ``generalized_force`` the same placed at
    the two ankle joints' velocity indices of a vector of size plant.num_velocities(),
    for ``plant.get_applied_generalized_force_input_port()`` (sum it with other generalized
    forces if an experiment has more). The joints' viscous damping is the plant's (joint
    damping, implicit in the discrete solver), not this system's.

    Args:
        plant: the finalized plant holding the foot.
        handles: what AddFoot returned.

    References:
        Paper 001 Table 1 (ranges, maximum passive moments); curve form in this module.
    """

    def __init__(self, plant, handles: FootHandles):
        super().__init__()
        if not plant.is_finalized():
            raise ValueError("PassiveAnkleTorque needs a finalized plant")
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._iq = np.array([handles.dorsiflexion.position_start(), handles.inversion.position_start()])
        self._iv = np.array([handles.dorsiflexion.velocity_start(), handles.inversion.velocity_start()])
        self._curves = AnkleMomentCurves(handles.params)
        self._state = self.DeclareVectorInputPort("plant_state", self._nq + self._nv)
        self.DeclareVectorOutputPort("ankle_torque", 2, self._calc_torque)
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc_generalized)

    def _torque(self, context):
        x = self._state.Eval(context)
        q0, q1 = float(x[self._iq[0]]), float(x[self._iq[1]])
        if not (math.isfinite(q0) and math.isfinite(q1)):
            raise ValueError(f"PassiveAnkleTorque: ankle angles must be finite, got {[q0, q1]}")
        return np.array([self._curves[0](q0), self._curves[1](q1)])

    def _calc_torque(self, context, output):
        output.SetFromVector(self._torque(context))

    def _calc_generalized(self, context, output):
        tau = np.zeros(self._nv)
        tau[self._iv] = self._torque(context)
        output.SetFromVector(tau)


def AddPassiveAnkleTorque(builder, plant, handles: FootHandles, connect: bool = True) -> PassiveAnkleTorque:
    """Adds PassiveAnkleTorque (named ``passive_ankle_torque``), wires the plant's state into
    it and, if ``connect``, its generalized force into the plant's applied generalized force."""
    system = builder.AddNamedSystem("passive_ankle_torque", PassiveAnkleTorque(plant, handles))
    builder.Connect(plant.get_state_output_port(), system.get_input_port(0))
    if connect:
        builder.Connect(
            system.GetOutputPort("generalized_force"), plant.get_applied_generalized_force_input_port()
        )
    return system
