"""Shared settings of the simulator tests."""

#: Resolution factors that keep a cell cheap: 320 x 256 depth and RGB.
FAST = {"depth_scale": 0.25, "rgb_scale": 0.25}
