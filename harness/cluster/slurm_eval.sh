#!/usr/bin/env bash
# Evaluate a policy as a SLURM array job: array task K of N runs `harness run ... --shard K/N` into
# OUT/shard-K, and a merge job, submitted with --dependency=afterok on the array, joins the N shard
# directories into OUT/merged once every shard has succeeded (docs/cluster.md).
#
#   harness/cluster/slurm_eval.sh --shards N --out OUT [--only K,K...] [--sbatch "ARGS"] -- RUN_ARGS...
#
#   harness/cluster/slurm_eval.sh --shards 10 --out /scratch/runs/my-policy -- \
#       --task all --episodes 100 --policy ws://gpu01:8765,ws://gpu02:8765
#
# RUN_ARGS are `harness run`'s, without --shard and --out (the script sets them; --workers defaults to the
# task's $SLURM_CPUS_PER_TASK). --only K,K... resubmits just those shards (a failed or cancelled one: it
# resumes where it stopped) with a new merge job. --sbatch passes extra sbatch options (partition, account)
# to both jobs. The #SBATCH lines below are defaults; options given to sbatch override them.
#
# Environment: HARNESS, the harness binary (default: `harness` on PATH, else target/release/harness in this
# repository); HARNESS_CACHE_DIR, where its pinned Python packages are provisioned (a shared filesystem, or a
# copy of ~/.cache/bimanual-harness on each node; sbatch passes the environment on to the jobs).
#
#SBATCH --job-name=harness-eval
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=24:00:00
set -euo pipefail

die() { echo "slurm_eval.sh: $*" >&2; exit 2; }

# Inside a job (sbatch runs a spooled copy of this script with these internal first arguments).
if [ "${1:-}" = "__shard" ]; then
    shift
    harness="$1" out="$2" shards="$3"
    shift 3
    k="${SLURM_ARRAY_TASK_ID:?not inside a SLURM array task}"
    # Shard K of N is array task K of an array of N; a resubmission of some shards (--only), whose array is
    # smaller, passes N itself.
    n="${shards:-${SLURM_ARRAY_TASK_COUNT:?not inside a SLURM array task}}"
    [ "$k" -ge 1 ] && [ "$k" -le "$n" ] || die "array task id $k is not a shard of 1..$n (submit with --array=1-$n)"
    workers=()
    case " $* " in *" --workers "* | *" --workers="*) ;; *) workers=(--workers "${SLURM_CPUS_PER_TASK:-1}") ;; esac
    exec srun "$harness" run "$@" "${workers[@]}" --no-progress --shard "$k/$n" --out "$out/shard-$k"
fi
if [ "${1:-}" = "__merge" ]; then
    harness="$2" out="$3" shards="$4"
    dirs=()
    for k in $(seq 1 "$shards"); do dirs+=("$out/shard-$k"); done
    exec "$harness" merge "${dirs[@]}" --out "$out/merged"
fi

# Submission.
shards="" out="" only="" extra=""
while [ $# -gt 0 ]; do
    case "$1" in
        --shards) shards="${2:?}"; shift 2 ;;
        --out) out="${2:?}"; shift 2 ;;
        --only) only="${2:?}"; shift 2 ;;
        --sbatch) extra="${2:?}"; shift 2 ;;
        --) shift; break ;;
        *) die "unknown option $1 (usage: slurm_eval.sh --shards N --out OUT [--only K,K...] [--sbatch \"ARGS\"] -- RUN_ARGS...)" ;;
    esac
done
[[ "$shards" =~ ^[1-9][0-9]*$ ]] || die "--shards N must be a whole number ≥ 1 (got '${shards}')"
[ -n "$out" ] || die "--out OUT is required (a directory on a filesystem every node sees)"
[ $# -gt 0 ] || die "give harness run's arguments after --, e.g. -- --task all --episodes 100 --policy ws://HOST:PORT"
for a in "$@"; do
    case "$a" in --shard | --shard=* | --out | --out=*) die "leave $a to the script: it gives each array task its --shard K/N and --out OUT/shard-K" ;; esac
done
self="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/$(basename "${BASH_SOURCE[0]}")"
repo="$(cd "$(dirname "$self")/../.." && pwd)"
harness="${HARNESS:-$(command -v harness || echo "$repo/target/release/harness")}"
[ -x "$harness" ] || die "no harness binary at $harness (build it with cargo build --release -p harness, or set HARNESS)"
harness="$(cd "$(dirname "$harness")" && pwd)/$(basename "$harness")"
array="1-$shards"
if [ -n "$only" ]; then
    [[ "$only" =~ ^[0-9]+(,[0-9]+)*$ ]] || die "--only takes shard numbers K,K... (got '$only')"
    for k in ${only//,/ }; do [ "$k" -ge 1 ] && [ "$k" -le "$shards" ] || die "--only $k is not a shard of 1..$shards"; done
    array="$only"
fi
mkdir -p "$out"
read -r -a extra_args <<<"$extra"
# --parsable prints "JOBID" or "JOBID;CLUSTER".
array_job="$(sbatch --parsable "${extra_args[@]}" --array="$array" --job-name=harness-eval "$self" __shard "$harness" "$out" "${only:+$shards}" "$@")"
array_job="${array_job%%;*}"
[ -n "$array_job" ] || die "sbatch printed no job id"
merge_job="$(sbatch --parsable "${extra_args[@]}" --dependency=afterok:"$array_job" --job-name=harness-merge --cpus-per-task=1 --mem=4G --time=1:00:00 "$self" __merge "$harness" "$out" "$shards")"
merge_job="${merge_job%%;*}"
echo "submitted array job $array_job (shards $array of $shards into $out/shard-K) and merge job $merge_job (afterok:$array_job, into $out/merged)"
