"""A template for your own policy: copy this file, keep the three methods, replace the body of `act`.

Run it with

    harness run --task lift_ball --episodes 5 --policy python:policy/examples/template_policy.py:TemplatePolicy

(`--policy-arg dz=-0.1` reaches `__init__` as the keyword argument dz; `--python-path DIR` puts DIR on
sys.path for your own packages). As it stands it lowers both grippers 5 cm from where they started (the
start pose is near the top of the arms' reach: a move up is out of reach) and holds them there, open:
every keypose it returns is a valid, reachable one, so a first run records no rejected keypose
(episodes.jsonl, `keypose_log[].rejected` all null) and fails only because it does not solve the task.

An action is one keypose per arm, a (2, 9) array (rows: left arm, right arm), in the world frame:

    column 0-2  x, y, z          gripper tip position, metres
    column 3-6  qx, qy, qz, qw   gripper orientation, a unit quaternion in x, y, z, w order (a zero
                                 quaternion is refused, the episode fails)
    column 7    open             gripper open (> 0.5) or closed
    column 8    ignore_collisions  plan the move ignoring collisions (> 0.5), as RLBench's flag; the
                                 column may be left out ((2, 8) arrays)

The observation `obs` is a dict; `obs["proprio"]` is (3, 2, 8): the last three keyposes' tip poses, oldest
first, each (left, right) × [x, y, z, qx, qy, qz, qw, open], so `obs["proprio"][-1]` is where the tips are
now. The camera views (rgb, depth, point clouds, intrinsics and extrinsics) are in the same dict.
"""
import numpy as np


class TemplatePolicy:
    def __init__(self, dz=-0.05, **policy_args):
        # Every --policy-arg key=value arrives here as a keyword argument.
        self.dz = float(dz)
        self.policy_args = policy_args
        self.start = None

    def reset(self, task, instruction):
        # Called before each episode's first action: forget the last episode.
        self.task, self.instruction = task, instruction
        self.start = None

    def act(self, obs):
        now = np.asarray(obs["proprio"][-1], dtype=np.float64)  # (2, 8): where the tips are now
        if self.start is None:
            self.start = now.copy()
        action = np.zeros((2, 9))
        action[:, 0:3] = self.start[:, 0:3] + [0.0, 0.0, self.dz]  # a small move down from the start
        q = self.start[:, 3:7]
        action[:, 3:7] = q / np.linalg.norm(q, axis=1, keepdims=True)  # keep the orientation (unit quaternions)
        action[:, 7] = 1.0  # grippers open
        action[:, 8] = 0.0  # plan with collision checking
        return action
