"""Holds both arms still (as policy/examples/hold_policy.py:Hold) and checks its own per-episode state on
every action: the episode it was reset for and the number of actions it has taken since. An action for
another episode, or at a step its counter does not expect (a second client's `reset` or `act` reached the
same instance), raises, so the episode fails with that reason: the per-connection instance test of
policy/examples/serve_policy.py."""
import time

import numpy as np


class Stateful:
    def __init__(self, sleep_s=0.02):
        self.sleep_s = float(sleep_s)
        self.episode, self.steps = None, 0

    def reset(self, task, instruction):
        self.episode, self.steps, self.instruction = None, 0, instruction

    def act(self, obs):
        if self.episode is None:
            self.episode = int(obs["episode"])
        if int(obs["episode"]) != self.episode or int(obs["step"]) != self.steps or obs["instruction"] != self.instruction:
            raise RuntimeError(
                f"shared state: this instance was reset for episode {self.episode} ({self.instruction!r}) and took {self.steps} "
                f"actions, but got step {int(obs['step'])} of episode {int(obs['episode'])} ({obs['instruction']!r})"
            )
        self.steps += 1
        # Long enough for the other client's actions to come in between.
        time.sleep(self.sleep_s)
        return np.asarray(obs["proprio"][-1], dtype=np.float64)
