"""The 3-PRS's task-to-joint command of paper 001 (Fig. 6, section 3.1), kept in the workspace."""

import dataclasses as dc
import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from rehab_drake.common.validation import check_int, check_positive, check_time_step, check_vector
from rehab_drake.models.ankle_3prs.kinematics import Ankle3PrsKinematics

__all__ = ["Ankle3PrsWorkspaceCommand", "Ankle3PrsWorkspaceCommandParams"]


@dc.dataclass(frozen=True)
class Ankle3PrsWorkspaceCommandParams:
    """Parameters of Ankle3PrsWorkspaceCommand. Paper 001 gives the 10 ms controller; the
    others are choices.

    Attributes:
        time_step: sample time in s, in (0, 0.1] (10 ms in paper 001).
        bisection_steps: halvings of the segment when a pose is clamped or rate limited
            (>= 1); the result is within 2^-bisection_steps of the segment's length of the
            edge (20: about 1 um per m).
        max_joint_speed: safety limit on the commanded joint rate in m/s (> 0): no joint's
            command moves by more than max_joint_speed * time_step in a step (0.5 m/s: 5 mm
            per 10 ms step).
    """

    time_step: float = 0.01
    bisection_steps: int = 20
    max_joint_speed: float = 0.5

    def __post_init__(self):
        check_time_step("time_step", self.time_step)
        check_int("bisection_steps", self.bisection_steps, lo=1)
        check_positive("max_joint_speed", self.max_joint_speed, "m/s")


class Ankle3PrsWorkspaceCommand(LeafSystem):
    """Maps a commanded platform pose to the 3-PRS's joint command, never leaving the workspace.

    .. pydrake_system::

        name: Ankle3PrsWorkspaceCommand
        input_ports:
        - pose
        output_ports:
        - position
        - velocity
        - commanded_pose

    Paper 001, Fig. 6: the DMP and the ILC command the platform's heave, pitch and roll
    (``pose`` = [z, beta, gamma], m, rad, rad); the control unit maps them to the actuated
    joints q1, q6, q8 through the inverse kinematics of section 3.1
    (``Ankle3PrsKinematics.inverse``). An offset that would leave the workspace (a bar that
    cannot reach, a prismatic joint out of its stroke) is clamped to the workspace's edge
    along the way from the last safe pose, counted, and never commanded.

    Every ``time_step`` h the system reads the pose p and, with p_safe the last commanded
    pose (reachable by construction) and q_prev its joints:

    - non-finite p: the command is held (``velocity`` 0) and the step is counted
      (``GetFaultCount``);
    - reachable p: the target is p itself;
    - unreachable p: bisection on s in [0, 1] over p_safe + s (p - p_safe), for
      ``bisection_steps`` halvings, keeps the largest s found whose pose is reachable (one
      resolution step further along is not); that pose is the target and the step is
      counted (``GetClampCount``);
    - joint-rate limit: if a joint of the target's IK moves by more than
      dq_max = max_joint_speed h, a second bisection along the segment from p_safe to the
      target keeps the largest fraction whose pose is reachable with every |q - q_prev| <=
      dq_max, and the step is counted (``GetRateLimitCount``).

    ``position`` is then the IK of ``commanded_pose`` exactly and ``velocity`` is
    (q_k - q_{k-1}) / h; a reachable pose within the rate limit passes through unchanged.

    State: ``position`` q (3, m), ``velocity`` (3, m/s), ``commanded_pose`` (3) and the
    counts [clamps, rate limits, faults]. Initially the IK of ``initial_pose``, at rest,
    counts 0. Outputs are state, so ``position`` lags ``pose`` by one step and the system
    never forms an algebraic loop.

    Choices: the rate limit interpolates along the pose segment (the bisection above) rather
    than clipping each joint and solving the forward kinematics: clipped joints would leave
    the segment (the direction in joint space changes) and may need a Newton solve that can
    fail, whereas every commanded pose here is on the segment from p_safe, reachable, and
    consistent with ``position`` to rounding. The limit is on every joint (the max norm).
    Near the limit a step moves slightly less than dq_max (the bisection keeps the last
    accepted fraction). Bisection needs no monotonicity to be safe: only poses that pass the
    tests are kept. The system is float-only (its steps are logic and IK calls).

    Args:
        kinematics: the robot's kinematics; None takes the default geometry's.
        params: see Ankle3PrsWorkspaceCommandParams.
        initial_pose: (3,) reachable starting pose; None takes ``kinematics.home_pose``.

    References:
        Abu-Dakka et al., "Passive Exercise Adaptation for Ankle Rehabilitation Based on
        Learning Control Framework", Sensors 20(21), 2020 (paper 001), section 3.1 and Fig. 6.
    """

    def __init__(
        self,
        kinematics: Ankle3PrsKinematics | None = None,
        params: Ankle3PrsWorkspaceCommandParams = Ankle3PrsWorkspaceCommandParams(),
        initial_pose=None,
    ):
        super().__init__()
        kinematics = Ankle3PrsKinematics() if kinematics is None else kinematics
        if not isinstance(kinematics, Ankle3PrsKinematics):
            raise ValueError(f"kinematics must be an Ankle3PrsKinematics, got {type(kinematics)}")
        if not isinstance(params, Ankle3PrsWorkspaceCommandParams):
            raise ValueError(f"params must be an Ankle3PrsWorkspaceCommandParams, got {type(params)}")
        self._kin, self._params, self._h = kinematics, params, params.time_step
        self._dq_max = params.max_joint_speed * params.time_step
        pose0 = kinematics.home_pose if initial_pose is None else initial_pose
        pose0, q0 = self._reachable_or_raise("initial_pose", pose0)
        self._input = self.DeclareVectorInputPort("pose", 3)
        groups = [
            self.DeclareDiscreteState(q0),
            self.DeclareDiscreteState(3),
            self.DeclareDiscreteState(pose0),
            self.DeclareDiscreteState(3),  # [clamps, rate limits, faults]
        ]
        for name, group in zip(("position", "velocity", "commanded_pose"), groups[:3], strict=True):
            self.DeclareStateOutputPort(name, group)
        self._position, self._velocity, self._pose, self._counts = (int(g) for g in groups)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=params.time_step, offset_sec=0.0, update=self._update
        )

    # -- facts -----------------------------------------------------------------------------
    @property
    def kinematics(self) -> Ankle3PrsKinematics:
        return self._kin

    @property
    def params(self) -> Ankle3PrsWorkspaceCommandParams:
        return self._params

    # -- helpers ---------------------------------------------------------------------------
    def _ik(self, pose):
        """The joints of ``pose``, or None if it is outside the workspace."""
        try:
            return self._kin.inverse(pose)
        except ValueError:
            return None

    def _reachable_or_raise(self, name, pose):
        pose = np.array(check_vector(name, pose, 3))
        try:
            return pose, self._kin.inverse(pose)
        except ValueError as e:
            raise ValueError(f"{name} {pose.tolist()} is outside the workspace: {e}") from None

    def _bisect(self, start, q_start, end, accept):
        """(pose, q) at the largest s in [0, 1] that the halvings find with accept(q) true
        on start + s (end - start); s = 0 (start, q_start) is accepted by assumption."""
        lo, hi, best = 0.0, 1.0, (start, q_start)
        for _ in range(self._params.bisection_steps):
            mid = 0.5 * (lo + hi)
            pose = start + mid * (end - start)
            q = self._ik(pose)
            if q is not None and accept(q):
                lo, best = mid, (pose, q)
            else:
                hi = mid
        return best

    # -- the step --------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        # A pose inside the workspace and the rate limit (every step of a normal run) is
        # handled in plain floats: in pydrake each numpy call on a 3-vector costs about a
        # microsecond, a dozen times the float arithmetic, and ``Ankle3PrsKinematics.inverse``
        # spends more on checking and reshaping its argument than on its scalar IK, so the
        # step calls that scalar IK (``inverse_one``) and falls back on ``inverse`` when it
        # declines the pose, as ``inverse`` itself does. The arithmetic is the same, element by
        # element, so the results are the same to the bit. The update starts from the current
        # state (Drake's DiscreteValues), so the counts are written only when they change.
        states = context.get_discrete_state()
        q_prev = states.get_value(self._position).tolist()
        p = self._input.Eval(context).tolist()
        if not all(math.isfinite(v) for v in p):
            counts = states.get_value(self._counts).copy()
            counts[2] += 1.0  # hold the last command
            discrete_state.set_value(self._counts, counts)
            discrete_state.set_value(self._velocity, np.zeros(3))
            return  # the position and the pose are held (the update starts from them)
        q = self._kin.inverse_one(p[0], p[1], p[2])
        if q is None:
            q = self._ik(np.array(p))
        if q is not None:
            q = q.tolist()
        dq_max = self._dq_max
        if q is not None and max(abs(a - b) for a, b in zip(q, q_prev, strict=True)) <= dq_max:
            pose = p  # reachable and within the rate limit: passes through unchanged
        else:
            p_safe = states.get_value(self._pose).copy()
            q_prev_arr = np.array(q_prev)
            counts = states.get_value(self._counts).copy()
            pose = np.array(p)
            if q is None:  # clamp to the workspace's edge along p_safe -> p
                counts[0] += 1.0
                pose, q = self._bisect(p_safe, q_prev_arr, pose, lambda _: True)
                q = q.tolist()
            if max(abs(a - b) for a, b in zip(q, q_prev, strict=True)) > dq_max:  # joint-rate limit
                counts[1] += 1.0
                pose, q = self._bisect(
                    p_safe, q_prev_arr, pose, lambda qs: np.max(np.abs(qs - q_prev_arr)) <= dq_max
                )
                q = q.tolist()
            discrete_state.set_value(self._counts, counts)
        h = self._h
        discrete_state.set_value(self._position, np.array(q))
        discrete_state.set_value(
            self._velocity, np.array([(a - b) / h for a, b in zip(q, q_prev, strict=True)])
        )
        discrete_state.set_value(self._pose, np.array(pose))

    # -- context access --------------------------------------------------------------------
    def SetPose(self, context, pose):
        """Commands the reachable ``pose`` (3,) at rest and clears the counts; raises
        ValueError naming the pose if it is outside the workspace."""
        pose, q = self._reachable_or_raise("pose", pose)
        context.SetDiscreteState(self._position, q)
        context.SetDiscreteState(self._velocity, np.zeros(3))
        context.SetDiscreteState(self._pose, pose)
        context.SetDiscreteState(self._counts, np.zeros(3))

    def _count(self, context, i) -> int:
        return int(context.get_discrete_state(self._counts).get_value()[i])

    def GetClampCount(self, context) -> int:
        """Number of steps whose pose was outside the workspace (clamped to its edge)."""
        return self._count(context, 0)

    def GetRateLimitCount(self, context) -> int:
        """Number of steps whose joint change the max_joint_speed limit shortened."""
        return self._count(context, 1)

    def GetFaultCount(self, context) -> int:
        """Number of steps with a non-finite pose (command held)."""
        return self._count(context, 2)
