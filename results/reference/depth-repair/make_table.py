#!/usr/bin/env python3
"""Table 4 of the learned depth repair: the pooled rows of the `harness depth-eval` runs in this directory
(one subdirectory per corruption, each holding depth_eval.json), side by side, in millimetres.

    python3 results/reference/depth-repair/make_table.py > results/reference/depth-repair/table4.md
"""
import json
import pathlib

HERE = pathlib.Path(__file__).resolve().parent
REGIONS = ["all", "miss", "obs", "hole", "removed"]


def pooled(report):
    """Per method: MAE (mm) of every region over all cameras, and CPU ms per view."""
    rows = {}
    for name, per_camera in zip(report["methods"], report["stats"]):
        mae = {}
        for r, region in enumerate(REGIONS):
            pixels = sum(c["regions"][r]["pixels"] for c in per_camera)
            total = sum(c["regions"][r]["sum_abs"] for c in per_camera)
            mae[region] = 1000.0 * total / pixels if pixels else float("nan")
        views = sum(c["views"] for c in per_camera)
        cpu = sum(c["cpu_seconds"] for c in per_camera)
        rows[name] = (mae, 1000.0 * cpu / views if views else float("nan"), views)
    return rows


def main():
    runs = sorted((p for p in HERE.iterdir() if (p / "depth_eval.json").exists()),
                  key=lambda p: json.loads((p / "depth_eval.json").read_text())["corruption"])
    reports = [json.loads((p / "depth_eval.json").read_text()) for p in runs]
    order = {"paper": 0}
    reports.sort(key=lambda r: (order.get(r["corruption"], 1), float(r["corruption"].split(":")[1]) if ":" in r["corruption"] else 0))
    first = reports[0]
    print("# Depth repair on all 13 tasks: MAE (mm) over all / miss / obs pixels\n")
    print(f"Expert episodes of every task ({first['episodes'] // 13} per task, seed {first['seed']}), views of "
          f"{first['image_size'][0]}×{first['image_size'][1]} px from {', '.join(first['cameras'])}, pooled over "
          "pixels; one table per corruption. Regions as in the MV-Actor paper's Table 4: `all` (every pixel with "
          "a true surface), `miss` (inside the block mask), `obs` (valid in the corrupted input); `removed` "
          "(every removed pixel) beside. CPU ms is per view on one core.\n")
    for rep in reports:
        rows = pooled(rep)
        views = next(iter(rows.values()))[2]
        print(f"## `{rep['corruption']}` = `{rep['corruption_expanded']}` ({views} views)\n")
        print("| Method | MAE all | MAE miss | MAE obs | MAE removed | CPU ms/view |")
        print("|:---|---:|---:|---:|---:|---:|")
        classical = [n for n in rows if not n.startswith("learned")]
        best = {r: min(rows[n][0][r] for n in rows) for r in ["all", "miss", "obs", "removed"]}
        for name, (mae, cpu, _) in rows.items():
            cell = lambda r: (f"**{mae[r]:.2f}**" if mae[r] == best[r] else f"{mae[r]:.2f}")
            print(f"| {name} | {cell('all')} | {cell('miss')} | {cell('obs')} | {cell('removed')} | {cpu:.1f} |")
        learned = [n for n in rows if n.startswith("learned")]
        if learned:
            l = rows[learned[0]][0]
            best_classical = {r: min(rows[n][0][r] for n in classical if n != "none") for r in ["all", "miss", "obs"]}
            print()
            print("learned against the best classical row: " + ", ".join(
                f"{r} {l[r]:.2f} vs {best_classical[r]:.2f} mm ({100.0 * (l[r] - best_classical[r]) / best_classical[r]:+.1f}%)"
                if best_classical[r] > 0 else f"{r} {l[r]:.2f} vs {best_classical[r]:.2f} mm"
                for r in ["all", "miss", "obs"]))
        print()


if __name__ == "__main__":
    main()
