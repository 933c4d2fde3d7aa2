"""Holds both arms still (as policy/examples/hold_policy.py:Hold) and, from episode `from_episode` on,
waits in `act` while the file `gate` exists (at most `max_s` seconds): a run that sits in an episode holding
its directory without writing to it, for the run-directory lock tests."""
import os
import time

import numpy as np


class Gate:
    def __init__(self, gate, from_episode=1, max_s=120.0):
        self.gate = str(gate)
        self.from_episode = int(from_episode)
        self.max_s = float(max_s)

    def reset(self, task, instruction):
        pass

    def act(self, obs):
        if int(obs["episode"]) >= self.from_episode:
            t0 = time.monotonic()
            while os.path.exists(self.gate) and time.monotonic() - t0 < self.max_s:
                time.sleep(0.02)
        return np.asarray(obs["proprio"][-1], dtype=np.float64)
