"""Reads a `harness repair-data` directory as a training machine would: meta.json, and every shard with
Hugging Face's safetensors package (safetensors.numpy.load_file). Checks the tensors' names, dtypes and
shapes, the masks against the depths, the index tensors against meta.json's splits, and prints a JSON
summary on its last line. Usage: PYTHONPATH=<reader env> python3 check_shards.py DIR"""

import json
import os
import sys

import numpy as np
from safetensors.numpy import load_file


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def main(root):
    meta = json.load(open(os.path.join(root, "meta.json")))
    cams = meta["cameras"]
    h, w = meta["image_size"]
    c = meta["corruptions_per_view"]
    pool = meta["corruptions"]
    val_every = meta["config"]["val_every"]
    shard_views = meta["config"]["shard_views"]
    tasks = meta["tasks"]
    expected = {
        "rgb": (np.uint8, (h, w, 3)),
        "depth": (np.float32, (h, w)),
        "corrupted": (np.float32, (c, h, w)),
        "mask": (np.uint8, (c, h, w)),
        "corruption": (np.int32, (c,)),
        "extrinsics": (np.float32, (4, 4)),
        "task": (np.int32, ()),
        "episode": (np.int32, ()),
        "step": (np.int32, ()),
        "tick": (np.int32, ()),
        "camera": (np.int32, ()),
        "kind": (np.uint8, ()),
    }
    on_disk = sorted(f for f in os.listdir(root) if f.endswith(".safetensors"))
    listed = sorted(s["file"] for name in meta["splits"] for s in meta["splits"][name]["shards"])
    check(on_disk == listed, f"shards on disk {on_disk} are not those meta.json lists {listed}")
    summary = {}
    removed_share = {}
    for split, info in meta["splits"].items():
        shards = sorted(info["shards"], key=lambda s: s["index"])
        arrays = {k: [] for k in expected}
        for s in shards:
            t = load_file(os.path.join(root, s["file"]))
            check(set(t) == set(expected), f"{s['file']}: tensors {sorted(t)}")
            n = s["views"]
            check(0 < n <= shard_views, f"{s['file']}: {n} views, at most {shard_views}")
            for k, (dtype, shape) in expected.items():
                a = t[k]
                check(a.dtype == dtype, f"{s['file']}: {k} is {a.dtype}, not {np.dtype(dtype)}")
                check(a.shape == (n,) + shape, f"{s['file']}: {k} has shape {a.shape}, not {(n,) + shape}")
                arrays[k].append(a)
        if not shards:
            check(info["views"] == 0 and not info["episodes"], f"{split}: episodes without shards")
            summary[split] = {"views": 0, "shards": 0, "episodes": []}
            continue
        a = {k: np.concatenate(v) for k, v in arrays.items()}
        n = len(a["depth"])
        check(n == info["views"], f"{split}: {n} views, meta.json says {info['views']}")
        depth, corrupted, mask = a["depth"], a["corrupted"], a["mask"]
        check(np.isfinite(depth).all() and (depth >= 0).all(), f"{split}: clean depth negative or not finite")
        check((depth > 0).any(), f"{split}: no surface in any view")
        check(np.isfinite(corrupted).all() and (corrupted >= 0).all(), f"{split}: corrupted depth negative or not finite")
        check(set(np.unique(mask)) <= {0, 1}, f"{split}: mask values {np.unique(mask)}")
        clean = np.broadcast_to(depth[:, None], corrupted.shape)
        check((corrupted[mask == 0] == clean[mask == 0]).all(), f"{split}: corrupted differs from depth where mask is 0")
        check((corrupted[mask == 1] != clean[mask == 1]).all(), f"{split}: corrupted equals depth where mask is 1")
        ids = a["corruption"]
        check(((ids >= 0) & (ids < len(pool))).all(), f"{split}: corruption ids outside the pool")
        check(all(len(set(r)) == c for r in ids.tolist()), f"{split}: a view draws one corruption twice")
        for cid, corr in enumerate(pool):
            sel = ids == cid
            if not sel.any():
                continue
            m, cd = mask[sel], corrupted[sel]
            if corr["removes_only"]:
                check((cd[m == 1] == 0).all(), f"{split}: {corr['spec']} changed a value instead of removing it")
            removed_share.setdefault(corr["spec"], []).append(float(m.mean()))
        check(((a["camera"] >= 0) & (a["camera"] < len(cams))).all(), f"{split}: camera index out of range")
        check(set(np.unique(a["kind"])) <= {0, 1, 2}, f"{split}: kind values {np.unique(a['kind'])}")
        check((a["rgb"].reshape(n, -1).max(axis=1) > 0).all(), f"{split}: a black image")
        check(np.allclose(a["extrinsics"][:, 3], [0, 0, 0, 1]), f"{split}: extrinsics' last row")
        episodes = []
        for e in info["episodes"]:
            tid = tasks.index(e["task"])
            check(tid == e["task_id"], f"{e['task']}: task id {e['task_id']}, tasks lists it at {tid}")
            lo, hi = e["first_view"], e["first_view"] + e["views"]
            rows = slice(lo, hi)
            check(hi <= n, f"{split}: episode {e['episode']} runs past the split's views")
            check((a["task"][rows] == tid).all() and (a["episode"][rows] == e["episode"]).all(),
                  f"{split}: views {lo}..{hi} are not all {e['task']} episode {e['episode']}")
            keyposes = int((a["kind"][rows] == 0).sum()) // len(cams)
            check(keyposes in (e["keyposes"], e["keyposes"] + 1),
                  f"{split}: {e['task']} episode {e['episode']}: {keyposes} keypose observations for {e['keyposes']} keyposes")
            check(((a["tick"][rows][1:] - a["tick"][rows][:-1]) >= 0).all(), f"{split}: ticks go back within an episode")
            if val_every:
                r = e["episode"] % val_every
                want = "val" if r == val_every - 2 else "test" if r == val_every - 1 else "train"
            else:
                want = "train"
            check(want == split, f"episode {e['episode']} is in {split}, the rule says {want}")
            episodes.append({"task": e["task"], "episode": e["episode"], "seed": e["seed"]})
        check(sum(e["views"] for e in info["episodes"]) == n, f"{split}: the episodes' views do not add up")
        summary[split] = {"views": n, "shards": len(shards), "episodes": episodes}
    summary["removed_share"] = {k: sum(v) / len(v) for k, v in removed_share.items()}
    print(json.dumps(summary))


if __name__ == "__main__":
    main(sys.argv[1])
