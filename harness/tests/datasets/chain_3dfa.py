"""The chain property of 3DFA's PerAct2 data (nickgkan/3d_flowmatch_actor data_processing/peract2_to_zarr.py
stores as a row's action the eef state at the next keyframe): within an episode, action[i] equals
proprioception[i+1][-1]. Reads the zarr as 3DFA's loader opens it (zarr 2.18, DirectoryStore) and counts the
within-episode rows where every component agrees within 2 cm (positions), 0.02 (quaternion, compared with q
and -q) and exactly (gripper).

usage: chain_3dfa.py DATASET [MIN_SHARE]   (prints the share; fails below MIN_SHARE, default 0.95)
"""
import json
import sys

import numpy as np
import zarr
from zarr.storage import DirectoryStore

root = sys.argv[1]
min_share = float(sys.argv[2]) if len(sys.argv) > 2 else 0.95
collect = json.load(open(f"{root}/collect.json"))
demos = [json.loads(l) for l in open(f"{root}/demos.jsonl")]
g = zarr.open_group(DirectoryStore(f"{root}/{collect.get('split', 'train')}.zarr"), mode="r")
action, prop = g["action"][:][:, 0], g["proprioception"][:]
ok = total = 0
for d in demos:
    for i in range(d["first_row"], d["first_row"] + d["rows"] - 1):
        a, p = action[i], prop[i + 1, -1]
        pos = np.abs(a[:, :3] - p[:, :3]).max()
        quat = max(min(np.abs(a[h, 3:7] - p[h, 3:7]).max(), np.abs(a[h, 3:7] + p[h, 3:7]).max()) for h in range(2))
        grip = np.array_equal(a[:, 7], p[:, 7])
        ok += bool(pos <= 0.02 and quat <= 0.02 and grip)
        total += 1
share = ok / max(total, 1)
print(f"chain: action[i] == proprioception[i+1][-1] on {ok}/{total} within-episode rows ({100 * share:.1f}%)")
assert total > 0 and share >= min_share, share
