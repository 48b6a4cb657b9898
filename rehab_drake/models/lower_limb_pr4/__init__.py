"""The 4-DOF 3UPS+RPU lower-limb parallel robot of paper 000 (SDFormat and its generator)."""
