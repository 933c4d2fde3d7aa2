"""Loads a harness recording with the Python rerun-sdk (the viewer's own chunk decoder, `rerun.experimental
.RrdReader`) and prints, as JSON, what every entity holds: its component columns, its temporal and static
rows and its timelines. With --expect CAMERA,... it also checks that every entity a recording must hold
(docs/recordings.md) is there and exits 1 naming what is missing.

    PYTHONPATH=DIR python3 check_rrd.py FILE.rrd [--expect front,wrist_left,wrist_right] [--corrupted] [--repaired]

DIR is a `pip install --target DIR rerun-sdk==0.36.3` (setup_rerun_env.sh); the wheel installs through a
.pth file, so DIR is added with site.addsitedir.
"""

import argparse
import json
import os
import site
import sys

for d in os.environ.get("PYTHONPATH", "").split(os.pathsep):
    if d:
        site.addsitedir(d)

import rerun as rr  # noqa: E402
from rerun.experimental import RrdReader  # noqa: E402


def summarize(path):
    reader = RrdReader(path)
    recordings = reader.recordings()
    store = reader.stream().collect()
    entities = {}
    for chunk in store.stream().to_chunks():
        e = entities.setdefault(chunk.entity_path.lstrip("/"), {"components": set(), "rows": 0, "static_rows": 0, "timelines": set()})
        if chunk.is_static:
            e["static_rows"] += chunk.num_rows
        else:
            e["rows"] += chunk.num_rows
        e["timelines"].update(chunk.timeline_names)
        batch = chunk.to_record_batch()
        for field in batch.schema:
            md = {k.decode(): v.decode() for k, v in (field.metadata or {}).items()}
            kind = md.get("rerun:kind") or md.get("rerun.kind")
            if kind in ("index", "control", "row_id"):
                continue
            comp = md.get("rerun:component") or md.get("rerun.component") or field.name
            if comp.startswith("rerun.controls") or field.name in ("rerun.controls.RowId", "row_id"):
                continue
            e["components"].add(comp)
    out = {
        "rerun_sdk": rr.__version__,
        "recordings": len(recordings),
        "application_id": recordings[0].application_id if recordings and hasattr(recordings[0], "application_id") else None,
        "entities": {k: {**v, "components": sorted(v["components"]), "timelines": sorted(v["timelines"])} for k, v in sorted(entities.items())},
    }
    return out


def required(cameras, corrupted, repaired):
    need = {}
    for cam in cameras:
        base = f"world/cameras/{cam}"
        need[base] = ["Pinhole:image_from_camera", "Transform3D:translation", "Transform3D:mat3x3"]
        need[f"{base}/rgb"] = ["Image:buffer"]
        need[f"{base}/depth"] = ["DepthImage:buffer"]
        if corrupted:
            need[f"{base}/depth_clean"] = ["DepthImage:buffer"]
        if repaired:
            need[f"{base}/depth_corrupted"] = ["DepthImage:buffer"]
            need[f"{base}/masks/repaired"] = ["SegmentationImage:buffer"]
    need["world/points"] = ["Points3D:positions", "Points3D:colors"]
    for arm in ("left", "right"):
        base = f"world/robot/{arm}"
        need[f"{base}/tool"] = ["Transform3D:translation", "Transform3D:mat3x3"]
        need[f"{base}/target"] = ["Transform3D:translation"]
        need[f"{base}/reached"] = ["Transform3D:translation"]
        need[f"{base}/target_error"] = ["LineStrips3D:strips"]
        need[f"plot/{arm}/gripper_opening"] = ["Scalars:scalars"]
        need[f"plot/{arm}/gripper_open_command"] = ["Scalars:scalars"]
        need[f"plot/{arm}/position_error"] = ["Scalars:scalars"]
    need["plot/success"] = ["Scalars:scalars"]
    need["plot/stage"] = ["Scalars:scalars"]
    need["log"] = ["TextLog:text"]
    need["instruction"] = ["TextDocument:text"]
    return need


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("path")
    ap.add_argument("--expect", default=None, help="the run's cameras, comma-separated: check every entity")
    ap.add_argument("--corrupted", action="store_true", help="the run corrupted depth (depth_clean, masks)")
    ap.add_argument("--repaired", action="store_true", help="the run repaired depth (depth_corrupted, masks/repaired)")
    a = ap.parse_args()
    s = summarize(a.path)
    missing = []
    if a.expect is not None:
        for path, comps in required([c for c in a.expect.split(",") if c], a.corrupted, a.repaired).items():
            e = s["entities"].get(path)
            if e is None:
                missing.append(path)
                continue
            missing += [f"{path} {c}" for c in comps if c not in e["components"]]
        for arm in ("left", "right"):
            links = [k for k in s["entities"] if k.startswith(f"world/robot/{arm}/links/")]
            if len(links) < 8:
                missing.append(f"world/robot/{arm}/links/* ({len(links)} links)")
        if a.corrupted:
            for cam in a.expect.split(","):
                if not any(k.startswith(f"world/cameras/{cam}/masks/") for k in s["entities"]):
                    missing.append(f"world/cameras/{cam}/masks/*")
    s["missing"] = missing
    json.dump(s, sys.stdout, indent=1)
    print()
    sys.exit(1 if missing else 0)


if __name__ == "__main__":
    main()
