#!/usr/bin/env bash
# The SLURM array job's layout on one big machine: N `harness run ... --shard K/N` processes at once, in the
# background, into OUT/shard-K (logs in OUT/shard-K.log), then `harness merge` into OUT/merged once all of
# them have succeeded (docs/cluster.md).
#
#   harness/cluster/local_shards.sh --shards N --out OUT [--workers W] -- RUN_ARGS...
#
#   harness/cluster/local_shards.sh --shards 4 --out results/runs/my-policy -- \
#       --task lift_ball --episodes 100 --policy ws://127.0.0.1:8765,ws://127.0.0.1:8766
#
# RUN_ARGS are `harness run`'s without --shard, --out and --workers; each shard gets --workers W (default:
# the cores divided by N, at least 1). Rerunning the same command resumes every unfinished shard. Ctrl-C
# stops the shards this script started. Environment: HARNESS (the binary; default: `harness` on PATH, else
# target/release/harness in this repository), HARNESS_CACHE_DIR.
set -euo pipefail

die() { echo "local_shards.sh: $*" >&2; exit 2; }

shards="" out="" workers=""
while [ $# -gt 0 ]; do
    case "$1" in
        --shards) shards="${2:?}"; shift 2 ;;
        --out) out="${2:?}"; shift 2 ;;
        --workers) workers="${2:?}"; shift 2 ;;
        --) shift; break ;;
        *) die "unknown option $1 (usage: local_shards.sh --shards N --out OUT [--workers W] -- RUN_ARGS...)" ;;
    esac
done
[[ "$shards" =~ ^[1-9][0-9]*$ ]] || die "--shards N must be a whole number ≥ 1 (got '${shards}')"
[ -n "$out" ] || die "--out OUT is required"
[ $# -gt 0 ] || die "give harness run's arguments after --, e.g. -- --task lift_ball --episodes 100"
for a in "$@"; do
    case "$a" in --shard | --shard=* | --out | --out=* | --workers | --workers=*) die "leave $a to the script (use its own --workers)" ;; esac
done
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
harness="${HARNESS:-$(command -v harness || echo "$repo/target/release/harness")}"
[ -x "$harness" ] || die "no harness binary at $harness (build it with cargo build --release -p harness, or set HARNESS)"
if [ -z "$workers" ]; then
    workers=$(($(nproc) / shards))
    [ "$workers" -ge 1 ] || workers=1
fi
mkdir -p "$out"

pids=()
stop() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    exit 130
}
trap stop INT TERM
for k in $(seq 1 "$shards"); do
    "$harness" run "$@" --workers "$workers" --no-progress --shard "$k/$shards" --out "$out/shard-$k" >"$out/shard-$k.log" 2>&1 &
    pids+=($!)
done
echo "started $shards shards (pids ${pids[*]}), $workers worker(s) each; logs in $out/shard-K.log"
failed=()
for k in $(seq 1 "$shards"); do
    if ! wait "${pids[$((k - 1))]}"; then failed+=("$k"); fi
done
trap - INT TERM
if [ ${#failed[@]} -gt 0 ]; then
    for k in "${failed[@]}"; do
        echo "shard $k/$shards failed; the end of $out/shard-$k.log:" >&2
        tail -n 5 "$out/shard-$k.log" >&2
    done
    die "not merging: shard(s) ${failed[*]} failed (rerun this command to resume them)"
fi
dirs=()
for k in $(seq 1 "$shards"); do dirs+=("$out/shard-$k"); done
"$harness" merge "${dirs[@]}" --out "$out/merged"
