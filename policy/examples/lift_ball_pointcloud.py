"""A camera-only lift_ball policy: finds the ball in the observed point cloud and squeezes it.

It sees what any learned policy sees (the harness's observation contract, docs/policy-interface.md): RGB, depth and
world-frame point clouds of the front and wrist cameras. It segments the ball by colour, fits a sphere to
its points by least squares, and places the same four keyposes as the task expert around the fitted
centre. No simulator state is used.

    harness run --task lift_ball --episodes 10 --policy python:policy/examples/lift_ball_pointcloud.py:PointCloudLiftBall
"""
import numpy as np

TABLE_Z = 0.752


def quat_xyzw_from_matrix(r):
    """Rotation matrix (columns = tool x, y, z axes) to a quaternion x, y, z, w."""
    m = r
    t = np.trace(m)
    if t > 0:
        s = np.sqrt(t + 1.0) * 2
        return np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s])
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2
    q = np.zeros(4)
    q[i] = 0.25 * s
    q[j] = (m[j, i] + m[i, j]) / s
    q[k] = (m[k, i] + m[i, k]) / s
    q[3] = (m[k, j] - m[j, k]) / s
    return q


def tool_quat(approach):
    """Tool z along `approach`, finger opening (tool y) vertical."""
    z = approach / np.linalg.norm(approach)
    y = np.array([0.0, 0.0, 1.0])
    y = y - z * z.dot(y)
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return quat_xyzw_from_matrix(np.stack([x, y, z], axis=1))


def fit_sphere(points):
    """Least-squares sphere through points: |p|^2 = 2 c.p + (r^2 - |c|^2)."""
    a = np.hstack([2 * points, np.ones((len(points), 1))])
    b = (points ** 2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = sol[:3]
    r = np.sqrt(max(sol[3] + c.dot(c), 0.0))
    return c, r


class PointCloudLiftBall:
    def __init__(self, approach_gap=0.10, squeeze=0.025, lift=0.20, below_center=0.01):
        self.approach_gap = float(approach_gap)
        self.squeeze = float(squeeze)
        self.lift = float(lift)
        self.below_center = float(below_center)

    def reset(self, task, instruction):
        if task != "lift_ball":
            raise ValueError(f"this example only solves lift_ball, not {task}")

    def ball_points(self, obs):
        rgb = obs["rgb"].reshape(-1, 3).astype(np.int32)
        pcd = obs["pcd"].reshape(-1, 3)
        # The ball is the blue object: blue clearly dominates red and green.
        blue = (rgb[:, 2] > rgb[:, 0] + 60) & (rgb[:, 2] > rgb[:, 1] + 15)
        valid = np.isfinite(pcd).all(axis=1) & (pcd[:, 2] > TABLE_Z + 0.005)
        return pcd[blue & valid].astype(np.float64)

    def act(self, obs):
        pts = self.ball_points(obs)
        if len(pts) < 50:
            raise RuntimeError(f"ball not found in the point cloud ({len(pts)} points)")
        center, radius = fit_sphere(pts)
        step = int(obs["step"])
        rest_z = TABLE_Z + radius
        contact_z = rest_z - self.below_center
        surface = np.sqrt(max(radius ** 2 - self.below_center ** 2, 0.0))
        plan = [(surface + self.approach_gap, 0.0), (surface + 0.01, 0.0), (surface - self.squeeze, 0.0), (surface - self.squeeze, self.lift)]
        if step >= len(plan):
            raise RuntimeError("plan complete but the ball is not lifted")
        dist, lift = plan[step]
        y = np.array([0.0, 1.0, 0.0])
        rows = []
        for side in (-1.0, 1.0):  # left arm (+y side, approaching along -y), then right arm
            p = center - y * side * dist
            p[2] = contact_z + lift
            q = tool_quat(y * side)
            rows.append(np.concatenate([p, q, [0.0, 1.0]]))  # gripper closed, ignore collisions
        return np.stack(rows)
