"""Kinematics of the robots: one module per robot.

- ``lower_limb_pr4``: ``LowerLimbPr4Kinematics`` (3UPS+RPU, paper 000)
- ``ankle_3prs``: ``Ankle3PrsKinematics`` (3-PRS, paper 001)
- ``ets_marse``: exoskeleton forward kinematics, Jacobian and the pseudo-inverse step (paper 002)
"""
