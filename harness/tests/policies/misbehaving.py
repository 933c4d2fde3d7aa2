"""Policies that misbehave on odd episodes and solve lift_ball (via the point-cloud example) on even ones,
for the adapter tests: the bad episodes must fail with a precise reason while the run goes on."""
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "policy", "examples"))
from lift_ball_pointcloud import PointCloudLiftBall  # noqa: E402


class Misbehaving(PointCloudLiftBall):
    def __init__(self, mode, sleep_s=3.0):
        super().__init__()
        self.mode = mode
        self.sleep_s = float(sleep_s)

    def act(self, obs):
        if int(obs["episode"]) % 2 == 0:
            return super().act(obs)
        if self.mode == "raise":
            raise ValueError("deliberate failure")
        if self.mode == "nan":
            a = super().act(obs)
            a[1, 1] = np.nan
            return a
        if self.mode == "shape":
            return np.zeros((3, 8))
        if self.mode == "sleep":
            time.sleep(self.sleep_s)
            return super().act(obs)
        raise AssertionError(self.mode)


class RequireMasks(PointCloudLiftBall):
    """Solves lift_ball, but only if the depth-corruption masks arrive with the observation, aligned with
    the images: (V, H, W) uint8, and zero depth wherever the block mask is set."""

    def act(self, obs):
        for key in ("mask_hole", "mask_block"):
            if key not in obs:
                raise KeyError(f"{key} missing; keys: {sorted(obs)}")
            if obs[key].shape != obs["depth"].shape or obs[key].dtype != np.uint8:
                raise ValueError(f"{key} has shape {obs[key].shape} {obs[key].dtype}")
        if (obs["depth"][obs["mask_block"] == 1] != 0).any():
            raise ValueError("depth left inside the block mask")
        return super().act(obs)
