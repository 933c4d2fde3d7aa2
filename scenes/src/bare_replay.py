# The benchmark's denominator (scenes/src/bare.rs): an episode's physics and render calls issued bare from
# Python. Only `harness bench` loads this; no run does.
import time

import numpy as np
import mujoco


def bare_replay(sim, qpos, qvel, ctrls, step_chunks, render_calls, cam_ids):
    """The same mj_step and render calls an episode made, from the same initial state with the same control
    sequence, issued directly from Python with no harness logic in between: the denominator of the
    benchmark's overhead ratio. Returns (physics_s, render_s)."""
    d = sim.d
    mujoco.mj_resetData(sim.m, d)
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    mujoco.mj_forward(sim.m, d)
    ctrls = np.asarray(ctrls, dtype=np.float64).reshape(len(step_chunks), sim.m.nu)
    t0 = time.perf_counter()
    for k, n in enumerate(step_chunks):
        d.ctrl[:] = ctrls[k]
        mujoco.mj_step(sim.m, d, nstep=int(n))
    t1 = time.perf_counter()
    V = len(cam_ids)
    rgb = np.empty((V, sim.height, sim.width, 3), dtype=np.uint8)
    depth = np.empty((V, sim.height, sim.width), dtype=np.float32)
    seg = np.empty((V, sim.height, sim.width), dtype=np.int32)
    for _ in range(render_calls):
        sim.render(cam_ids, True, True, False, rgb, depth, seg)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1
