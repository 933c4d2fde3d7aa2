"""Checks a `harness collect --format 3dfa` dataset the way 3DFA's loader reads it (nickgkan/3d_flowmatch_actor
@30bcf1a: datasets/utils.py read_zarr_with_cache, datasets/base.py BaseDataset, datasets/rlbench.py
Peract2Dataset), then against the run it came from. Runs in its own environment (zarr 2.18 + numcodecs).

usage: check_3dfa.py DATASET RUN (episodes.jsonl, or a `run --task all` directory)
"""
import json
import os
import random
import sys

import numpy as np
import zarr
from numcodecs import Blosc
from zarr import LRUStoreCache
from zarr.storage import DirectoryStore

PERACT2_TASKS = [
    'bimanual_push_box', 'bimanual_lift_ball', 'bimanual_dual_push_buttons', 'bimanual_pick_plate',
    'bimanual_put_item_in_drawer', 'bimanual_put_bottle_in_fridge', 'bimanual_handover_item',
    'bimanual_pick_laptop', 'bimanual_straighten_rope', 'bimanual_sweep_to_dustpan', 'bimanual_lift_tray',
    'bimanual_handover_item_easy', 'bimanual_take_tray_out_of_oven',
]
root, run_file = sys.argv[1], sys.argv[2]
collect = json.load(open(f"{root}/collect.json"))
demos = [json.loads(l) for l in open(f"{root}/demos.jsonl")]
run = {}
# The run: one task's directory (episodes.jsonl) or a `run --task all` directory (one per task).
for f in [run_file] if os.path.isfile(run_file) else [os.path.join(run_file, t, "episodes.jsonl") for t in sorted(os.listdir(run_file)) if os.path.isdir(os.path.join(run_file, t))]:
    for l in open(f):
        r = json.loads(l)
        run[(r["task"], r["episode"])] = r
size = collect["image_size"]

# read_zarr_with_cache, as the loader opens it.
annos = zarr.open_group(LRUStoreCache(DirectoryStore(f"{root}/train.zarr"), max_size=2**30), mode="r")
n = len(annos["action"])
# BaseDataset's sanity check: every key as long as `action`.
for key in annos:
    assert len(annos[key]) == n, f"length mismatch in {key}"
assert n == sum(d["rows"] for d in demos) and n > 0, (n, demos)

# The layout peract2_to_zarr.py creates: shapes, dtypes, chunks (1,)+row, Blosc lz4 clevel 1 shuffle.
expect = {
    "rgb": ((3, 3, size, size), np.uint8), "depth": ((3, size, size), np.float16),
    "proprioception": ((3, 2, 8), np.float32), "action": ((1, 2, 8), np.float32), "action_commanded": ((1, 2, 8), np.float32),
    "proprioception_joints": ((1, 2, 8), np.float32), "action_joints": ((1, 2, 8), np.float32),
    "extrinsics": ((3, 4, 4), np.float16), "intrinsics": ((3, 3, 3), np.float16),
    "task_id": ((), np.uint8), "variation": ((), np.uint8),
}
assert sorted(annos.keys()) == sorted(expect), sorted(annos.keys())
for key, (shape, dtype) in expect.items():
    a = annos[key]
    assert a.shape == (n,) + shape and a.dtype == dtype, (key, a.shape, a.dtype)
    assert a.chunks == (1,) + shape, (key, a.chunks)
    assert a.compressor == Blosc(cname="lz4", clevel=1, shuffle=Blosc.SHUFFLE), (key, a.compressor)

# Peract2Dataset.__getitem__ over chunk_size rows (what training does), with its instruction lookup.
instructions = json.load(open(f"{root}/instructions.json"))
collected = {t["task"] for t in collect["tasks"]}
chunk = 2
for i in range(n // chunk):
    idx = i * chunk
    tasks = [PERACT2_TASKS[int(t)] for t in annos["task_id"][idx:idx + chunk]]
    instr = [random.choice(instructions[PERACT2_TASKS[int(t)]][str(int(v))]) for t, v in zip(annos["task_id"][idx:idx + chunk], annos["variation"][idx:idx + chunk])]
    assert all(t.removeprefix("bimanual_") in collected for t in tasks) and all(isinstance(s, str) and s for s in instr), (tasks, instr)
    for key in ["rgb", "depth", "proprioception", "action", "extrinsics", "intrinsics"]:
        assert annos[key][idx:idx + chunk].shape[0] == chunk

rgb, depth = annos["rgb"][:], annos["depth"][:].astype(np.float32)
prop, action, commanded = annos["proprioception"][:], annos["action"][:], annos["action_commanded"][:]
pj, aj = annos["proprioception_joints"][:], annos["action_joints"][:]
E, K = annos["extrinsics"][:].astype(np.float64), annos["intrinsics"][:].astype(np.float64)

# Value ranges the loader and 3DFA's model assume.
assert rgb.std() > 10 and rgb.max() > 200, "images are not blank"
# Metric depth; 0 marks a pixel with no surface within the clip range (the harness's invalid value: a finger,
# or a surface the hand presses against, inside a wrist camera's 1 cm near plane: take_tray_out_of_oven's right
# wrist pressing the oven door down leaves 4% of its pixels at 0), which the static cameras never have and
# which must stay rare.
assert np.isfinite(depth).all() and depth.min() >= 0.0 and depth.max() < 10.0, (depth.min(), depth.max())
cams = collect["cameras"]
static = [i for i, c in enumerate(cams) if not c.startswith("wrist")]
assert all((depth[:, i] == 0).mean() == 0 for i in static), [(cams[i], (depth[:, i] == 0).mean()) for i in static]
assert (depth == 0).mean() < 1e-2, (depth == 0).mean()
for v in (prop, action, commanded):
    q = v[..., 3:7]
    assert np.allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-4), "unit xyzw quaternions"
    assert set(np.unique(v[..., 7])) <= {0.0, 1.0}, "gripper_open is 0 or 1"
    assert (np.abs(v[..., :3]) < 2.0).all(), "positions in metres near the table"
assert np.allclose(E[:, :, 3], [0, 0, 0, 1], atol=1e-3), "camera-to-world 4x4"
R = E[:, :, :3, :3]
assert np.allclose(R @ R.transpose(0, 1, 3, 2), np.eye(3), atol=3e-3), "rotations (float16)"
assert np.allclose(K[:, :, 2], [0, 0, 1]) and (K[:, :, 0, 0] > 0).all(), "pinhole K"
for d in demos:
    rows = slice(d["first_row"], d["first_row"] + d["rows"])
    assert (annos["task_id"][rows] == PERACT2_TASKS.index("bimanual_" + d["task"])).all() and (annos["variation"][rows] == d["variation"]).all(), d
    assert d["instruction"] in instructions["bimanual_" + d["task"]][str(d["variation"])]

# Against the run: each demo is a successful run episode with its seed and variation, its rows one per
# keypose, the action_commanded rows the keyposes the run's expert commanded, the action rows (3DFA's) the
# eef state reached at the next keyframe.
for d in demos:
    r = run[(d["task"], d["episode"])]
    assert r["success"] and r["seed"] == d["seed"] and r["variation"] == d["variation"] and r["keyposes"] == d["rows"], (d, r["seed"])
    rows = range(d["first_row"], d["first_row"] + d["rows"])
    for k, row in enumerate(rows):
        a = r["keypose_log"][k]["action"]
        want = np.array([a[h]["position"] + a[h]["quat_xyzw"] + [float(a[h]["gripper_open"])] for h in ("left", "right")], np.float32)
        assert np.array_equal(commanded[row, 0], want), (row, commanded[row, 0], want)
        # History: 3DFA's (k-2, k-1, k) with the first repeated.
        prev = [prop[max(row - j, d["first_row"]), 2] for j in (2, 1, 0)]
        assert np.array_equal(prop[row], np.stack(prev)), row
        if k + 1 < d["rows"]:
            # The action is where the arm then got: the next keyframe's eef state (3DFA's states[1:]) ...
            assert np.array_equal(action[row, 0], prop[row + 1, 2]), row
            # ... which is the commanded keypose within the controller's 5 mm and 0.05 rad reach tolerance
            # when it was reached (and the gripper state commanded).
            if all(r["keypose_log"][k]["reached"]):
                err = np.linalg.norm(commanded[row, 0, :, :3] - action[row, 0, :, :3], axis=-1)
                assert (err < 0.006).all(), (row, err)
                dot = np.abs((commanded[row, 0, :, 3:7] * action[row, 0, :, 3:7]).sum(-1)).clip(0, 1)
                assert (2 * np.arccos(dot) < 0.051).all(), (row, 2 * np.arccos(dot))
            assert np.array_equal(commanded[row, 0, :, 7], action[row, 0, :, 7]), row
            # action_joints is the next keyframe's joints (3DFA's states[1:]).
            assert np.array_equal(aj[row], pj[row + 1]), row
        assert np.allclose(pj[row, 0, :, 7], prop[row, 2, :, 7]), "joint rows carry the same gripper state"

if collected != {"lift_ball"}:
    print(f"3dfa ok: {n} rows of {len(demos)} demos")
    sys.exit(0)
# Depth back-projects to the ball: at keyframe 3 (after the squeeze) the tcps press on either side of the
# 0.30 m ball, so its centre is about their midpoint, and the front camera sees its surface 0.15 m from it.
d = demos[0]
row = d["first_row"] + 3
centre = prop[row, 2, :, :3].mean(axis=0).astype(np.float64)
z = depth[row, 0]
v, u = np.mgrid[0:size, 0:size]
x = (u - K[row, 0, 0, 2]) / K[row, 0, 0, 0] * z
y = (v - K[row, 0, 1, 2]) / K[row, 0, 1, 1] * z
cam = np.stack([x, y, z, np.ones_like(z)], -1).reshape(-1, 4)
world = (E[row, 0] @ cam.T).T[:, :3]
dist = np.linalg.norm(world - centre, axis=1)
on_ball = np.abs(dist - 0.15) < 0.015
assert on_ball.sum() > 0.02 * size * size, (on_ball.sum(), centre)
print(f"3dfa ok: {n} rows, {on_ball.sum()} front pixels on the ball")
