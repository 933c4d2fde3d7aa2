"""Solves lift_ball (via the point-cloud example) on some episodes and holds still on the others, chosen by
where the ball starts (so by the episode's seed): success rates that differ from seed to seed, for the
tests of averaging seeds in `harness table`."""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "policy", "examples"))
from lift_ball_pointcloud import PointCloudLiftBall, fit_sphere  # noqa: E402


class SomeEpisodes(PointCloudLiftBall):
    def reset(self, task, instruction):
        super().reset(task, instruction)
        self.hold = None

    def act(self, obs):
        if self.hold is None:
            center, _ = fit_sphere(self.ball_points(obs))
            # Millimetres of the ball's start along x, odd or even: about half the episodes.
            self.hold = int(round(center[0] * 1000)) % 2 == 1
        if self.hold:
            return np.asarray(obs["proprio"][-1], dtype=np.float64)
        return super().act(obs)
