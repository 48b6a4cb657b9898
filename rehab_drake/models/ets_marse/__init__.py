"""ETS-MARSE 7-DOF upper-limb exoskeleton (paper 002): SDF file and its generator."""
