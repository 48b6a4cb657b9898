"""H-MAN planar end-effector robot (paper 003): SDF file and its generator."""
