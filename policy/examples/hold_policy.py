"""The smallest useful policy: keep both arms where they are (the Python twin of the built-in `noop`).

What `harness bench-policy` times the adapters with (its own cost is negligible, so the measured time is
the adapter's). The documented template for a policy of your own, with every action column explained, is
policy/examples/template_policy.py.
"""
import numpy as np


class Hold:
    def reset(self, task, instruction):
        pass

    def act(self, obs):
        now = obs["proprio"][-1]  # (2, 8): left, right × [x, y, z, qx, qy, qz, qw, open]
        return np.asarray(now, dtype=np.float64)
