"""Checks a `harness collect --format lerobot` dataset as LeRobot v2.1 (the version openpi reads) lays it out,
with pyarrow in its own environment (the lerobot package itself pulls torch), then against the run.

usage: check_lerobot.py DATASET RUN (episodes.jsonl, or a `run --task all` directory)
"""
import json
import os
import struct
import sys

import numpy as np
import pyarrow.parquet as pq

root, run_file = sys.argv[1], sys.argv[2]
info = json.load(open(f"{root}/meta/info.json"))
episodes = [json.loads(l) for l in open(f"{root}/meta/episodes.jsonl")]
tasks = [json.loads(l) for l in open(f"{root}/meta/tasks.jsonl")]
stats = [json.loads(l) for l in open(f"{root}/meta/episodes_stats.jsonl")]
demos = [json.loads(l) for l in open(f"{root}/demos.jsonl")]
run = {}
# The run: one task's directory (episodes.jsonl) or a `run --task all` directory (one per task).
for f in [run_file] if os.path.isfile(run_file) else [os.path.join(run_file, t, "episodes.jsonl") for t in sorted(os.listdir(run_file)) if os.path.isdir(os.path.join(run_file, t))]:
    for l in open(f):
        r = json.loads(l)
        run[(r["task"], r["episode"])] = r

assert info["codebase_version"] == "v2.1" and info["total_episodes"] == len(episodes) == len(demos) == len(stats) > 0
assert info["total_frames"] == sum(e["length"] for e in episodes) and info["total_tasks"] == len(tasks)
assert info["splits"] == {"train": f"0:{len(episodes)}"} and info["video_path"] is None
fps = info["fps"]
feats = info["features"]
cams = [k for k in feats if k.startswith("observation.images.")]
assert cams == ["observation.images.front", "observation.images.wrist_left", "observation.images.wrist_right"], cams
for c in cams:
    assert feats[c]["dtype"] == "image" and feats[c]["names"] == ["height", "width", "channel"]
for k in ["observation.state", "action", "observation.eef_pose", "action.eef_keypose"]:
    assert feats[k]["dtype"] == "float32" and feats[k]["shape"] == [16] and len(feats[k]["names"]) == 16
for k in ["timestamp", "frame_index", "episode_index", "index", "task_index"]:
    assert k in feats
task_index = {t["task"]: t["task_index"] for t in tasks}

index = 0
for e, s, d in zip(episodes, stats, demos):
    i = e["episode_index"]
    path = root + "/" + info["data_path"].format(episode_chunk=i // info["chunks_size"], episode_index=i)
    t = pq.read_table(path)
    hf = json.loads(t.schema.metadata[b"huggingface"])["info"]["features"]
    assert all(hf[c]["_type"] == "Image" for c in cams), "images decode as HF Image"
    assert set(t.column_names) == set(feats), set(t.column_names) ^ set(feats)
    n = t.num_rows
    assert n == e["length"] == d["frames"], (n, e, d)
    col = {k: t.column(k).to_pylist() for k in t.column_names}
    assert col["frame_index"] == list(range(n)) and col["episode_index"] == [i] * n
    assert col["index"] == list(range(index, index + n))
    index += n
    assert np.allclose(col["timestamp"], np.arange(n) / fps, atol=1e-6), "fixed fps"
    assert col["task_index"] == [task_index[e["tasks"][0]]] * n
    h, w = feats[cams[0]]["shape"][:2]
    for c in cams:
        for img in col[c]:
            b = img["bytes"]
            assert b[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", b[16:24]) == (w, h), "a PNG of the feature's size"
    assert s["stats"]["observation.state"]["count"] == [n] and np.array(s["stats"][cams[0]]["mean"]).shape == (3, 1, 1)
    state = np.array(col["observation.state"], np.float32)
    assert np.allclose(s["stats"]["observation.state"]["mean"], state.mean(0), atol=1e-5)
    # Against the run: the demo's episode with its seed, one keyframe flag per keypose that has a frame (all
    # of them, or all but a last one that ended, on success, within its first frame interval: demos.jsonl's
    # `keyframes`), the keypose index counting up through them, the eef keypose the expert commanded, and the
    # joint command leading the state.
    r = run[(d["task"], d["episode"])]
    assert r["success"] and r["seed"] == d["seed"] and e["tasks"] == [r["instruction"]]
    kf = np.array(col["keyframe"])
    kp = np.array(col["keypose_index"])
    flagged = d.get("keyframes", r["keyposes"])
    where = (d["task"], d["episode"], int(kf.sum()), flagged, r["keyposes"], n)
    assert flagged in (r["keyposes"], r["keyposes"] - 1) and kf.sum() == flagged and kf[0], where
    if flagged < r["keyposes"]:
        # The keypose without a frame is the last, and it is short: the task held within its first interval.
        assert r["keypose_log"][-1]["success"], where
    assert (np.diff(kp) >= 0).all() and kp[-1] == flagged - 1, where
    assert (kp[kf] == np.arange(flagged)).all(), where
    assert (kf == np.r_[True, np.diff(kp) > 0]).all(), "a flag on the first frame of each keypose"
    target = np.array(col["action.eef_keypose"], np.float32)
    for k in range(flagged):
        a = r["keypose_log"][k]["action"]
        want = np.array([a[hd]["position"] + a[hd]["quat_xyzw"] + [float(a[hd]["gripper_open"])] for hd in ("left", "right")], np.float32).reshape(16)
        assert np.array_equal(target[kp == k][0], want)
    act = np.array(col["action"], np.float32)
    joints = [list(range(0, 7)), list(range(8, 15))]
    for j in joints:
        # The joint command of frame t is where the state of frame t+1 is heading: close on average, never
        # far (the position servos lag a fast move by a few tenths of a radian at most).
        lag = np.abs(act[:-1, j] - state[1:, j])
        assert lag.mean() < 0.05 and lag.max() < 0.5, (lag.mean(), lag.max())
    eef = np.array(col["observation.eef_pose"], np.float32)
    assert np.allclose(np.linalg.norm(eef[:, 3:7], axis=1), 1, atol=1e-4)
print(f"lerobot ok: {len(episodes)} episodes, {index} frames")
