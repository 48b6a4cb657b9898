"""The user's wrench at a handle's grip centre from a wrist force/torque sensor's reading:
the sensor's payload compensation and the shift to the grip, in the robot's base frame."""

import numpy as np
from pydrake.systems.framework import LeafSystem

__all__ = ["TaskWrench"]


class TaskWrench(LeafSystem):
    """The user's wrench at the grip centre in the robot's base frame from the sensor's reading.

    .. pydrake_system::

        name: TaskWrench
        input_ports:
        - sensor_wrench
        - body_poses
        output_ports:
        - wrench

    ``sensor_wrench`` is ForceTorqueSensor's reading [m; f] (what the load, the sensor body
    and the handle, exerts on the link it is welded to, in the weld's child frame at its
    origin); ``wrench`` is [m; f] about the grip centre (frame ``handle_frame``), in the
    base frame (body ``base_name``), with the load's weight (its mass at its centre, at the
    present pose) taken out: what the user (or a band) applies, as JointAdmittance's
    ``handle_wrench`` takes it. The load's inertial forces (its mass times the handle's
    acceleration: 0.13 kg on the ETS-MARSE, < 0.1 N there) are not removed. A reading of
    exactly zero (ForceTorqueSensor's ZeroOrderHold before its first sample, at t = 0) gives
    zero: otherwise the first step would read minus the load's weight (-1.28 N on the
    ETS-MARSE).

    Any handle robot whose sensor carries the handle (the models' ``ft_sensor_weld``, the
    ``ft_sensor`` and ``handle`` bodies, the ``handle_point`` frame: the ETS-MARSE's on
    ``link_7``, base ``link_0``; the H-MAN's on its carriage, base ``hman_base``) can use it:
    it is a real sensor's payload compensation, in the sensor's driver or the robot's side,
    before any controller reads the force.

    Args:
        plant: the finalized MultibodyPlant (read at construction; its body poses at run
            time through ``body_poses``).
        robot: the robot's model instance.
        weld_name: the sensor's weld joint (the sensor body is its child).
        base_name: the body whose frame the output is expressed in.
        load_bodies: the bodies the sensor carries (its own and the handle), whose weight
            is taken out.
        handle_frame: the grip centre's frame.
    """

    def __init__(
        self,
        plant,
        robot,
        weld_name: str = "ft_sensor_weld",
        base_name: str = "link_0",
        load_bodies=("ft_sensor", "handle"),
        handle_frame: str = "handle_point",
    ):
        super().__init__()
        ctx = plant.CreateDefaultContext()
        joint = plant.GetJointByName(weld_name, robot)
        self._sensor_body = joint.child_body().index()
        self._X_SJ = joint.frame_on_child().CalcPoseInBodyFrame(ctx)
        handle = plant.GetFrameByName(handle_frame, robot)
        self._handle_body = handle.body().index()
        self._p_HQ = handle.GetFixedPoseInBodyFrame().translation().copy()
        self._base_body = plant.GetBodyByName(base_name, robot).index()
        # the load: the bodies welded beyond the sensor weld (sensor + handle), in S
        m, h = 0.0, np.zeros(3)
        X_WS = plant.get_body(self._sensor_body).EvalPoseInWorld(ctx)
        for name in load_bodies:
            body = plant.GetBodyByName(name, robot)
            X_SB = X_WS.inverse() @ body.EvalPoseInWorld(ctx)
            m += body.default_mass()
            h += body.default_mass() * (X_SB @ np.asarray(body.default_com()))
        self._weight = m * np.asarray(plant.gravity_field().gravity_vector(), float)
        self._p_SC = h / m
        self.load_mass = m
        self._sensor = self.DeclareVectorInputPort("sensor_wrench", 6)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        self.DeclareVectorOutputPort("wrench", 6, self._calc)

    def _calc(self, context, output):
        w = self._sensor.Eval(context)
        if not np.any(w):
            # the sensor's hold before its first sample (t = 0) reads exactly zero, which a
            # loaded sensor never does: no reading yet, no force (not minus the weight)
            output.SetFromVector(np.zeros(6))
            return
        poses = self._poses.Eval(context)
        X_WS = poses[int(self._sensor_body)]
        X_WJ = X_WS @ self._X_SJ
        R_WJ = X_WJ.rotation().matrix()
        f = R_WJ @ w[3:]
        p_WQ = poses[int(self._handle_body)] @ self._p_HQ
        m = R_WJ @ w[:3] + np.cross(X_WJ.translation() - p_WQ, f)
        p_WC = X_WS @ self._p_SC
        f = f - self._weight
        m = m - np.cross(p_WC - p_WQ, self._weight)
        R_0W = poses[int(self._base_body)].rotation().matrix().T
        output.SetFromVector(np.concatenate([R_0W @ m, R_0W @ f]))
