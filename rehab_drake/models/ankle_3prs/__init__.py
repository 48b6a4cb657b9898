"""The 3-PRS ankle robot of paper 001: ankle_3prs.sdf and its generator."""
