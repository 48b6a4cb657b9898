"""Joint position control: a PID whose P and D parts are the plant's own PD."""

import dataclasses as dc
import math
import typing

import numpy as np
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import Multiplexer


def _check_gains(name, values, n=None):
    values = [float(v) for v in values]
    if n is not None and len(values) != n:
        raise ValueError(f"{name} must have {n} entries, got {len(values)}")
    if not values or not all(math.isfinite(v) and v >= 0 for v in values):
        raise ValueError(f"{name} must be finite values >= 0, got {values}")
    return values


@dc.dataclass(frozen=True)
class JointPidParams:
    """Joint PID gains, per actuated joint; defaults: the 3UPS+RPU robot's real PID.

    The gains of the lab's position PID for the 4-DOF knee robot
    (``shared/reference/lower_limb_pr4_facts.md``), SI per prismatic joint: kp in N/m,
    kd in N s/m, ki in N/(m s).

    Attributes:
        kp, kd: proportional and derivative gains (>= 0), set on the plant's PD.
        ki: integral gains (>= 0).
        integral_limit: bound of each joint's integral action |ki int e dt|, N (> 0): the
            integrator stops growing at the bound (anti-windup), so a blocked joint (a limb
            that resists) cannot wind up a large force.
        time_step: sample time of the integral action, s, in (0, 0.1].
    """

    kp: typing.List[float] = dc.field(default_factory=lambda: [27394.2] * 3 + [255168.2])
    kd: typing.List[float] = dc.field(default_factory=lambda: [109.75] * 3 + [17927.45])
    ki: typing.List[float] = dc.field(default_factory=lambda: [5000.0] * 3 + [50000.0])
    integral_limit: float = 300.0
    time_step: float = 0.01

    def __post_init__(self):
        kp = _check_gains("kp", self.kp)
        n = len(kp)
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "kd", _check_gains("kd", self.kd, n))
        object.__setattr__(self, "ki", _check_gains("ki", self.ki, n))
        if not (math.isfinite(self.integral_limit) and self.integral_limit > 0):
            raise ValueError(f"integral_limit must be a finite value > 0 N, got {self.integral_limit}")
        if not (math.isfinite(self.time_step) and 0 < self.time_step <= 0.1):
            raise ValueError(f"time_step must be in (0, 0.1] s, got {self.time_step}")


class JointPidIntegral(LeafSystem):
    """The integral action of a joint PID: u_I = ki int (q_d - q) dt, bounded.

    .. pydrake_system::

        name: JointPidIntegral
        input_ports:
        - desired_position
        - plant_state
        output_ports:
        - actuation

    The proportional and derivative parts run inside the discrete MultibodyPlant (its own
    PD, implicit in the SAP solver, which keeps the closed chains closed where an explicit
    PD into the actuation port would not); this system adds the integral part as the
    plant's feed-forward actuation. Every ``time_step`` the error of the actuated joints
    (``position_indices`` into ``plant_state``) is integrated; each joint's integral action
    is clamped to ``integral_limit`` (anti-windup by clamping the accumulator, so it never
    holds more than the limit). A non-finite desired or measured position leaves the
    integral as it was (never NaN on the actuators).

    Args:
        position_indices: indices of the actuated joints' positions in the plant state.
        state_size: size of the plant state vector.
        params: see JointPidParams.
    """

    def __init__(self, position_indices, state_size: int, params: JointPidParams = JointPidParams()):
        super().__init__()
        idx = np.asarray(position_indices, int)
        if idx.ndim != 1 or idx.size != len(params.ki):
            raise ValueError(f"position_indices must list {len(params.ki)} joints (one per gain), got {idx}")
        if idx.min() < 0 or idx.max() >= state_size:
            raise ValueError(f"position_indices must be in [0, {state_size}), got {idx}")
        self._idx = idx
        self._ki_h = np.asarray(params.ki) * params.time_step
        self._limit = params.integral_limit
        n = idx.size
        self._desired = self.DeclareVectorInputPort("desired_position", n)
        self._state = self.DeclareVectorInputPort("plant_state", state_size)
        u = self.DeclareDiscreteState(n)
        self._u = int(u)
        self.DeclarePeriodicDiscreteUpdateEvent(params.time_step, 0.0, self._update)
        self.DeclareStateOutputPort("actuation", u)

    def _update(self, context, discrete_state):
        error = self._desired.Eval(context) - self._state.Eval(context)[self._idx]
        if not math.isfinite(error @ error):
            return
        u = context.get_discrete_state(self._u).get_value() + self._ki_h * error
        discrete_state.set_value(self._u, np.minimum(np.maximum(u, -self._limit), self._limit))


def AddJointPid(
    builder,
    plant,
    model_instance,
    desired_position,
    desired_velocity,
    params: JointPidParams = JointPidParams(),
    name: str = "joint_pid",
):
    """Closes a joint PID on the actuated joints of ``model_instance``.

    Sets the plant's PD gains (kp, kd) on the instance's actuators, feeds
    [desired_position; desired_velocity] (two output ports) to its desired-state input and
    adds a JointPidIntegral on its actuation input. The actuators' order is the plant's
    (``plant.GetJointActuatorIndices(model_instance)``). Returns the integral system.
    """
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(model_instance)]
    if len(actuators) != len(params.kp):
        raise ValueError(
            f"params has gains for {len(params.kp)} joints; the model has {len(actuators)} actuators"
        )
    for actuator, kp, kd in zip(actuators, params.kp, params.kd, strict=True):
        actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))
    n = len(actuators)
    mux = builder.AddNamedSystem(f"{name}_desired_state", Multiplexer([n, n]))
    builder.Connect(desired_position, mux.get_input_port(0))
    builder.Connect(desired_velocity, mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), plant.get_desired_state_input_port(model_instance))
    indices = [a.joint().position_start() for a in actuators]
    integral = builder.AddNamedSystem(
        f"{name}_integral",
        JointPidIntegral(indices, plant.num_multibody_states(), params),
    )
    builder.Connect(desired_position, integral.GetInputPort("desired_position"))
    builder.Connect(plant.get_state_output_port(), integral.GetInputPort("plant_state"))
    builder.Connect(integral.GetOutputPort("actuation"), plant.get_actuation_input_port(model_instance))
    return integral
