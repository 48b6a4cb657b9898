"""The desired force and moment profiles of paper 001 (eq. 13) as a system."""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from rehab_drake.learning.profiles import ForceProfileModel

__all__ = ["DesiredForceProfile", "DesiredForceProfile_"]


@TemplateSystem.define("DesiredForceProfile_")
def DesiredForceProfile_(T):
    class Impl(LeafSystem_[T]):
        """The desired wrench [M_d(chi); F_d(chi)] over the DMP's phase, and the force error.

        .. pydrake_system::

            name: DesiredForceProfile
            input_ports:
            - phase
            - wrench (optional)
            output_ports:
            - desired_wrench
            - force_error

        ``desired_wrench`` (6) is eq. 13 of paper 001 at the ``phase`` input chi (1),

            F_d(chi) = (sum_i w_i^F Psi_i(chi) / sum_i Psi_i(chi)) chi,
            M_d(chi) = (sum_i w_i^M Psi_i(chi) / sum_i Psi_i(chi)) chi,

        in Drake's SpatialForce order [M_d; F_d] = [tau_x, tau_y, tau_z, f_x, f_y, f_z]
        (N m, N), the sensor's order and frame (``ForceTorqueSensor``: the wrench on the
        robot at the sensor weld, in the weld's child frame), as ``fit_force_profile`` fitted
        it. It equals ``model.predict(chi)``.

        ``force_error`` (6) is e = [M_d(chi); F_d(chi)] - w, with w the measured ``wrench``
        input (6) in the same order and frame: the difference that eq. 14's admittance law
        (e_q = F_d(chi) - F) and the ILC offset memory act on. The ``wrench`` input is needed
        only when ``force_error`` is evaluated.

        Direct feedthrough, no state: each output is a cheap function of its inputs, and
        declares exactly those as its prerequisites (``desired_wrench`` on ``phase`` only,
        ``force_error`` on ``phase`` and ``wrench``). Fed from a phase that is a state
        output (``PhaseStoppingDmp``) and a sampled wrench (``ForceTorqueSensor``, whose
        output reads state), neither forms an algebraic loop.

        Choices. A non-finite phase is a fault upstream (PhaseStoppingDmp never outputs one)
        and raises a RuntimeError (a stop, not a made-up profile). A non-finite measured
        wrench passes into ``force_error`` as NaN, so that the consumer (the ILC, which must
        hold its last safe command and count the fault) sees it rather than a substitute
        value that would hide it. Supports float and AutoDiffXd (``TemplateSystem``), so a
        diagram holding it can be linearised.

        Args:
            model: the fitted profile (``rehab_drake.learning.fit_force_profile``).

        References:
            Abu-Dakka et al., "Passive Exercise Adaptation for Ankle Rehabilitation Based on
            Learning Control Framework", Sensors 20(21), 2020 (paper 001), section 4.1 and
            eqs. 13-14.
        """

        def _construct(self, model: ForceProfileModel, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(model, ForceProfileModel):
                raise ValueError(
                    f"model must be a ForceProfileModel (from fit_force_profile), got {type(model)}"
                )
            self._model = model
            self._phase = self.DeclareVectorInputPort("phase", 1)
            self._wrench = self.DeclareVectorInputPort("wrench", 6)
            phase_ticket = self.input_port_ticket(self._phase.get_index())
            wrench_ticket = self.input_port_ticket(self._wrench.get_index())
            self.DeclareVectorOutputPort(
                "desired_wrench", 6, self._calc_desired, prerequisites_of_calc={phase_ticket}
            )
            self.DeclareVectorOutputPort(
                "force_error", 6, self._calc_error, prerequisites_of_calc={phase_ticket, wrench_ticket}
            )

        def _construct_copy(self, other, converter=None):
            self._construct(other.model, converter=converter)

        @property
        def model(self) -> ForceProfileModel:
            return self._model

        def _desired(self, context):
            x = self._phase.Eval(context)[0]
            value = x if isinstance(x, float) else x.value()
            if not math.isfinite(value):
                raise RuntimeError(f"DesiredForceProfile: the phase input must be finite, got {value}")
            return self._model.Evaluate(x)

        def _calc_desired(self, context, output):
            output.SetFromVector(self._desired(context))

        def _calc_error(self, context, output):
            output.SetFromVector(self._desired(context) - np.asarray(self._wrench.Eval(context)))

    return Impl


DesiredForceProfile = DesiredForceProfile_[None]
