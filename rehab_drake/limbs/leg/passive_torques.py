"""The impaired knee's torque as a Python system: LegPassiveTorques (the strap of paper
000's Fig. 1b), its impairment a numeric parameter so each trial changes a Context and,
with ``LegParams.attempts_vary``, its attempts discrete state (paper 000, Fig. 7)."""

import typing

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from rehab_drake.limbs.leg.params import ImpairmentTorque, LegTone
from rehab_drake.limbs.leg.plant import LegHandles, SetLegTone
from rehab_drake.limbs.leg.riener_edrich import RienerEdrichLegTorques, RienerEdrichLinearTone


class LegPassiveTorques(LeafSystem):
    """The impaired knee's torque: the strap of the paper's Fig. 1b.

    .. pydrake_system::

        name: LegPassiveTorques
        input_ports:
        - leg_state
        output_ports:
        - generalized_force
        - attempt_state (with attempts_vary)

    ``leg_state`` is the leg instance's state [a, b, c, a_dot, b_dot, c_dot] (connect
    ``plant.get_state_output_port(leg.model_instance)``); ``generalized_force`` has the
    plant's ``num_velocities()`` entries, zero except at the knee (connect to
    ``plant.get_applied_generalized_force_input_port()``): the impairment of
    ``PassiveTorques``, a stiff one-sided torque beyond the knee's range limit, and, with
    the Riener-Edrich tone (``LegParams.tone_model``), that tone's remainder beyond the
    plant's springs on all three joints (``LegTone.ResidualTorques``). The muscle tone's
    springs are in the plant (springs and joint damping, ``SetLegTone``), gravity too. The
    impairment is a numeric parameter (``SetTone``), so each trial changes a Context.

    With ``leg.params.attempts_vary`` the patient changes between attempts (LegParams
    explains the model): discrete state [attempts, in_range, relaxation, scale] (the
    attempts begun, 1 while the knee is in its range, the limit's relaxation in rad, the
    factor on k_i and d_i), updated every ``ATTEMPT_STEPS`` plant steps; the torque uses the limit
    ``knee_limit - relaxation`` and ``scale k_i``, ``scale d_i``. The update counts an
    attempt when the knee's flexion falls below that limit and ends it when the flexion
    rises above the limit plus ``attempt_exit_deg``, which sets the next attempt's
    relaxation and scale (``LegParams.attempt_variation``). The state holds offsets from
    the numeric parameter, so ``SetTone`` after resetting the state is safe. ``attempt_state``
    outputs the state. The update runs every fourth plant step (40 ms at 10 ms), not
    every step: the knee's torque stays one callback per plant step, the attempts (seconds
    long) add one per four, and the limit only changes while the knee is out of its range
    (zero torque), so the sampling never reaches the torque. Without ``attempts_vary``
    there is no state and no event: the system is as it was.

    Args:
        plant: the finalized plant holding the leg.
        leg: the handles ``AddLeg`` returned.
        tone: the initial tone (default: ``leg.params.trial_tone()``, the patient's mean).

    References: paper 000 Sec. IV-B 1 (relaxed limb's residual, trial-varying forces) and
    Fig. 1b (the impairment strap).
    """

    #: The attempts' update runs every ATTEMPT_STEPS plant steps (a power of two, so its
    #: event times are the plant's own to the bit and add no simulator steps).
    ATTEMPT_STEPS = 4

    def __init__(self, plant, leg: LegHandles, tone: typing.Optional[LegTone] = None):
        super().__init__()
        if not plant.is_finalized():
            raise ValueError("plant must be finalized before LegPassiveTorques reads it")
        self._plant = plant
        self._leg = leg
        self._nv = plant.num_velocities()
        self._knee_v = leg.knee.velocity_start()
        tone = tone or leg.params.trial_tone()
        self._tone_index = self.DeclareNumericParameter(BasicVector(tone.impairment_vector()))
        # the Riener-Edrich tone's remainder beyond the plant's springs: its reference is
        # the leg's (fixed), the trial's stiffness and rest a numeric parameter
        self._reference = tuple(tone.riener_edrich)
        self._elastic_index = None
        if self._reference:
            self._elastic_index = self.DeclareNumericParameter(
                BasicVector(np.concatenate([tone.stiffness, tone.rest]))
            )
            self._leg_v = [j.velocity_start() for j in leg.joints]
            self._k0, self._rest0 = RienerEdrichLinearTone(self._reference[:3], self._reference[3])
        self._state = self.DeclareVectorInputPort("leg_state", 6)
        params = leg.params
        self._attempts = None
        if params.attempts_vary:
            self._exit = np.deg2rad(params.attempt_exit_deg)
            self._attempts = self.DeclareDiscreteState(np.array([0.0, 0.0, 0.0, 1.0]))
            step = plant.time_step() if plant.time_step() > 0 else 0.01
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=self.ATTEMPT_STEPS * step, offset_sec=0.0, update=self._update_attempts
            )
            self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc_attempts)
            self.DeclareStateOutputPort("attempt_state", self._attempts)
        else:
            self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc)

    def SetTone(self, root_context, tone: LegTone) -> None:
        """Sets one trial in the diagram's ``root_context``: this system's impairment and,
        through ``SetLegTone``, the plant's springs and damping."""
        if tuple(tone.riener_edrich) != self._reference:
            raise ValueError(
                "tone.riener_edrich must be the tone model this system was built for "
                f"({self._reference or 'linear'}), got {tone.riener_edrich or 'linear'}"
            )
        context = self.GetMyContextFromRoot(root_context)
        context.get_mutable_numeric_parameter(self._tone_index).SetFromVector(tone.impairment_vector())
        if self._elastic_index is not None:
            context.get_mutable_numeric_parameter(self._elastic_index).SetFromVector(
                np.concatenate([tone.stiffness, tone.rest])
            )
        SetLegTone(self._plant, self._plant.GetMyMutableContextFromRoot(root_context), self._leg, tone)

    def GetTone(self, context) -> np.ndarray:
        """The impairment parameters (LegTone.impairment_vector()) in this system's context."""
        return context.get_numeric_parameter(self._tone_index).get_value().copy()

    def GetAttemptState(self, context) -> dict:
        """The attempts in this system's ``context``: ``attempts`` begun, ``in_range``,
        the current ``knee_limit`` (rad) and ``scale`` of k_i and d_i. Needs attempts_vary."""
        if self._attempts is None:
            raise ValueError("GetAttemptState needs LegParams.attempts_vary")
        n, inside, relax, scale = context.get_discrete_state(self._attempts).get_value()
        limit = context.get_numeric_parameter(self._tone_index).get_value()[0]
        return dict(attempts=int(n), in_range=bool(inside), knee_limit=limit - relax, scale=scale)

    def _update_attempts(self, context, discrete_state):
        n, inside, relax, scale = context.get_discrete_state(self._attempts).get_value()
        limit = context.get_numeric_parameter(self._tone_index).get_value()[0] - relax
        b = self._state.Eval(context)[1]
        if not inside and b < limit:
            discrete_state.set_value(self._attempts, [n + 1.0, 1.0, relax, scale])
        elif inside and b > limit + self._exit:
            relax, scale = self._leg.params.attempt_variation(int(n))
            discrete_state.set_value(self._attempts, [n, 0.0, relax, scale])

    def _calc_attempts(self, context, output):
        x = self._state.Eval(context)
        limit, k_i, d_i = context.get_numeric_parameter(self._tone_index).get_value()
        _, _, relax, scale = context.get_discrete_state(self._attempts).get_value()
        out = np.zeros(self._nv)
        out[self._knee_v] = ImpairmentTorque(limit - relax, scale * k_i, scale * d_i, x[1], x[4])
        self._add_residual(context, x, out)
        output.SetFromVector(out)

    def _add_residual(self, context, x, out):
        if self._elastic_index is None:
            return
        # RienerEdrichResidualTorques with the reference's tangent (k0, rest0) computed once
        elastic = context.get_numeric_parameter(self._elastic_index).get_value()
        k, rest, q = elastic[:3], elastic[3:], x[:3]
        tone = (k / self._k0) * RienerEdrichLegTorques(q - (rest - self._rest0), self._reference[3])
        tau = tone + k * (q - rest)
        for i, v in enumerate(self._leg_v):
            out[v] += tau[i]

    def _calc(self, context, output):
        x = self._state.Eval(context)
        limit, k_i, d_i = context.get_numeric_parameter(self._tone_index).get_value()
        out = np.zeros(self._nv)
        out[self._knee_v] = ImpairmentTorque(limit, k_i, d_i, x[1], x[4])
        self._add_residual(context, x, out)
        output.SetFromVector(out)


def AddLegPassiveTorques(
    builder, plant, leg: LegHandles, tone: typing.Optional[LegTone] = None, connect: bool = True
) -> LegPassiveTorques:
    """Adds ``LegPassiveTorques`` named "leg_passive_torques" and wires it to ``plant``.

    With ``connect`` its output feeds ``plant.get_applied_generalized_force_input_port()``
    (leave it False to sum it with other generalized forces yourself).
    """
    system = builder.AddNamedSystem("leg_passive_torques", LegPassiveTorques(plant, leg, tone))
    builder.Connect(plant.get_state_output_port(leg.model_instance), system.get_input_port(0))
    if connect:
        builder.Connect(system.get_output_port(0), plant.get_applied_generalized_force_input_port())
    return system
