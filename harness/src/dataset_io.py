# Dataset writers and reader of `harness collect` / `harness offline-eval`, run in the embedded interpreter
# with the real libraries (zarr-python 2.18 + numcodecs for 3DFA's zarr, pyarrow for LeRobot's parquet), so
# the files are what those libraries write by construction. Arrays arrive from Rust as raw little-endian
# bytes with their shape; nothing here decides content, only layout.
import json
import os

import numpy as np


def _arr(buf, dtype, shape):
    return np.frombuffer(buf, dtype=dtype).reshape(shape)


class Zarr3dfa:
    """3DFA's PerAct2 zarr (data_processing/peract2_to_zarr.py): one group, one row per keyframe, arrays
    created with chunks (1,)+row shape and Blosc(lz4, clevel 1, byte shuffle)."""

    def __init__(self, path, ncam, height, width):
        import zarr
        from numcodecs import Blosc

        self.ncam, self.h, self.w = ncam, height, width
        self.root = zarr.open_group(path, mode="w")
        comp = Blosc(cname="lz4", clevel=1, shuffle=Blosc.SHUFFLE)
        self.shapes = {
            "rgb": ((ncam, 3, height, width), "uint8"),
            "depth": ((ncam, height, width), "float16"),
            "proprioception": ((3, 2, 8), "float32"),
            "action": ((1, 2, 8), "float32"),
            "action_commanded": ((1, 2, 8), "float32"),
            "proprioception_joints": ((1, 2, 8), "float32"),
            "action_joints": ((1, 2, 8), "float32"),
            "extrinsics": ((ncam, 4, 4), "float16"),
            "intrinsics": ((ncam, 3, 3), "float16"),
            "task_id": ((), "uint8"),
            "variation": ((), "uint8"),
        }
        for name, (shape, dtype) in self.shapes.items():
            self.root.create_dataset(name, shape=(0,) + shape, chunks=(1,) + shape, compressor=comp, dtype=dtype)

    def append(self, n, rgb_hwc, depth, prop, action, commanded, prop_j, action_j, extr, intr, task_id, variation):
        c, h, w = self.ncam, self.h, self.w
        # Rendered images are H x W x 3; 3DFA stores C x H x W (its converter's transpose(0, 1, 4, 2, 3)).
        rgb = _arr(rgb_hwc, np.uint8, (n, c, h, w, 3)).transpose(0, 1, 4, 2, 3)
        self.root["rgb"].append(np.ascontiguousarray(rgb))
        self.root["depth"].append(_arr(depth, np.float32, (n, c, h, w)).astype(np.float16))
        self.root["proprioception"].append(_arr(prop, np.float32, (n, 3, 2, 8)))
        self.root["action"].append(_arr(action, np.float32, (n, 1, 2, 8)))
        self.root["action_commanded"].append(_arr(commanded, np.float32, (n, 1, 2, 8)))
        self.root["proprioception_joints"].append(_arr(prop_j, np.float32, (n, 1, 2, 8)))
        self.root["action_joints"].append(_arr(action_j, np.float32, (n, 1, 2, 8)))
        self.root["extrinsics"].append(_arr(extr, np.float64, (n, c, 4, 4)).astype(np.float16))
        self.root["intrinsics"].append(_arr(intr, np.float64, (n, c, 3, 3)).astype(np.float16))
        self.root["task_id"].append(np.full((n,), task_id, np.uint8))
        self.root["variation"].append(np.full((n,), variation, np.uint8))
        return int(self.root["action"].shape[0])


def read_3dfa(path, start=None, stop=None):
    """Every array of a 3DFA zarr (its rows start…stop, all by default), opened as 3DFA's loader opens it
    (DirectoryStore), as (bytes, shape, dtype) per key."""
    import zarr
    from zarr.storage import DirectoryStore

    g = zarr.open_group(DirectoryStore(path), mode="r")
    out = {}
    # action_commanded: absent from datasets collected before it existed (their action was the commanded one).
    for k in ["rgb", "depth", "proprioception", "action", "action_commanded", "extrinsics", "intrinsics", "task_id", "variation"]:
        if k not in g:
            continue
        a = np.ascontiguousarray(g[k][start:stop])
        out[k] = (a.tobytes(), list(a.shape), str(a.dtype))
    return out


def _stats(x, image=False):
    x = np.asarray(x)
    if image:
        # LeRobot v2.1 image stats: per channel over pixels, in [0, 1], shaped (3, 1, 1).
        x = x.astype(np.float64) / 255.0
        axes = (0, 1, 2)
        f = lambda v: v.reshape(3, 1, 1).tolist()
    else:
        x = x.astype(np.float64)
        if x.ndim == 1:
            x = x[:, None]
        axes = 0
        f = lambda v: np.atleast_1d(v).tolist()
    return {"min": f(x.min(axis=axes)), "max": f(x.max(axis=axes)), "mean": f(x.mean(axis=axes)), "std": f(x.std(axis=axes)), "count": [int(x.shape[0])]}


class LeRobotV21:
    """LeRobot dataset format v2.1 (what openpi's pinned lerobot reads): meta/info.json, episodes.jsonl,
    tasks.jsonl, episodes_stats.jsonl, data/chunk-XXX/episode_XXXXXX.parquet, images embedded as PNG
    (`dtype: image`, HF datasets' Image struct {bytes, path})."""

    CHUNK = 1000

    def __init__(self, root, fps, cameras, height, width, vectors, robot_type):
        self.root, self.fps, self.cameras, self.h, self.w = root, fps, cameras, height, width
        self.vectors = vectors  # [(name, [component names])] of the float32 columns
        self.robot_type = robot_type
        self.episodes, self.stats, self.tasks = [], [], {}
        self.frames = 0
        os.makedirs(os.path.join(root, "meta"), exist_ok=True)

    def _features(self):
        f = {}
        for c in self.cameras:
            f[f"observation.images.{c}"] = {"dtype": "image", "shape": [self.h, self.w, 3], "names": ["height", "width", "channel"]}
        for name, names in self.vectors:
            f[name] = {"dtype": "float32", "shape": [len(names)], "names": names}
        f["keyframe"] = {"dtype": "bool", "shape": [1], "names": None}
        f["keypose_index"] = {"dtype": "int64", "shape": [1], "names": None}
        f["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
        for k in ["frame_index", "episode_index", "index", "task_index"]:
            f[k] = {"dtype": "int64", "shape": [1], "names": None}
        return f

    def _hf_features(self):
        # The schema metadata HF datasets reads back (`huggingface` key), so images decode as images.
        f = {}
        for c in self.cameras:
            f[f"observation.images.{c}"] = {"_type": "Image"}
        for name, names in self.vectors:
            f[name] = {"feature": {"dtype": "float32", "_type": "Value"}, "length": len(names), "_type": "Sequence"}
        f["keyframe"] = {"dtype": "bool", "_type": "Value"}
        f["keypose_index"] = {"dtype": "int64", "_type": "Value"}
        f["timestamp"] = {"dtype": "float32", "_type": "Value"}
        for k in ["frame_index", "episode_index", "index", "task_index"]:
            f[k] = {"dtype": "int64", "_type": "Value"}
        return f

    def add_episode(self, task, n, pngs, rgb_raw, vectors, keyframe, keypose_index):
        import pyarrow as pa
        import pyarrow.parquet as pq

        ep = len(self.episodes)
        task_index = self.tasks.setdefault(task, len(self.tasks))
        cols, stats = {}, {}
        img_type = pa.struct([("bytes", pa.binary()), ("path", pa.string())])
        for i, c in enumerate(self.cameras):
            key = f"observation.images.{c}"
            cols[key] = pa.array([{"bytes": b, "path": None} for b in pngs[i]], type=img_type)
            stats[key] = _stats(_arr(rgb_raw[i], np.uint8, (n, self.h, self.w, 3)), image=True)
        for (name, names), buf in zip(self.vectors, vectors):
            v = _arr(buf, np.float32, (n, len(names)))
            cols[name] = pa.FixedSizeListArray.from_arrays(pa.array(v.reshape(-1), pa.float32()), len(names))
            stats[name] = _stats(v)
        kf = _arr(keyframe, np.uint8, (n,)).astype(bool)
        kp = _arr(keypose_index, np.int64, (n,))
        frame_index = np.arange(n, dtype=np.int64)
        ts = (frame_index / self.fps).astype(np.float32)
        scalars = {
            "keyframe": kf,
            "keypose_index": kp,
            "timestamp": ts,
            "frame_index": frame_index,
            "episode_index": np.full(n, ep, np.int64),
            "index": np.arange(self.frames, self.frames + n, dtype=np.int64),
            "task_index": np.full(n, task_index, np.int64),
        }
        for k, v in scalars.items():
            cols[k] = pa.array(v)
            stats[k] = _stats(v)
        table = pa.table(cols)
        table = table.replace_schema_metadata({"huggingface": json.dumps({"info": {"features": self._hf_features()}})})
        d = os.path.join(self.root, "data", f"chunk-{ep // self.CHUNK:03d}")
        os.makedirs(d, exist_ok=True)
        pq.write_table(table, os.path.join(d, f"episode_{ep:06d}.parquet"))
        self.episodes.append({"episode_index": ep, "tasks": [task], "length": n})
        self.stats.append({"episode_index": ep, "stats": stats})
        self.frames += n
        self.finish()
        return ep

    def finish(self):
        meta = os.path.join(self.root, "meta")
        n = len(self.episodes)
        info = {
            "codebase_version": "v2.1",
            "robot_type": self.robot_type,
            "total_episodes": n,
            "total_frames": self.frames,
            "total_tasks": len(self.tasks),
            "total_videos": 0,
            "total_chunks": (n + self.CHUNK - 1) // self.CHUNK,
            "chunks_size": self.CHUNK,
            "fps": self.fps,
            "splits": {"train": f"0:{n}"},
            "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
            "video_path": None,
            "features": self._features(),
        }
        with open(os.path.join(meta, "info.json"), "w") as f:
            json.dump(info, f, indent=4)
        for name, rows in [("episodes.jsonl", self.episodes), ("episodes_stats.jsonl", self.stats), ("tasks.jsonl", [{"task_index": i, "task": t} for t, i in self.tasks.items()])]:
            with open(os.path.join(meta, name), "w") as f:
                for r in rows:
                    f.write(json.dumps(r) + "\n")
