"""Test policy: writes what it receives at step 0 (depth, RGB, point cloud, masks, camera parameters) to the
directory `out` as raw little-endian arrays plus meta.json, then ends the episode by raising (the test
needs only that first view). Used by harness/tests/depth_repair.rs."""
import json
import os

import numpy as np


class DumpDepth:
    def __init__(self, out):
        self.out = out

    def reset(self, task, instruction):
        pass

    def act(self, obs):
        if int(obs["step"]) == 0:
            os.makedirs(self.out, exist_ok=True)

            def dump(name, array, dtype):
                np.ascontiguousarray(array, dtype=dtype).tofile(os.path.join(self.out, name))

            dump("depth.f32", obs["depth"], "<f4")
            dump("rgb.u8", obs["rgb"], np.uint8)
            dump("pcd.f32", obs["pcd"], "<f4")
            masks = sorted(k for k in obs if k.startswith("mask_"))
            for k in masks:
                dump(k + ".u8", obs[k], np.uint8)
            meta = {
                "shape": list(obs["depth"].shape),
                "cameras": list(obs["camera_names"]),
                "intrinsics": np.asarray(obs["intrinsics"]).tolist(),
                "extrinsics": np.asarray(obs["extrinsics"]).tolist(),
                "masks": masks,
            }
            with open(os.path.join(self.out, "meta.json"), "w") as f:
                json.dump(meta, f)
        raise RuntimeError("dump_depth: step 0 written")
