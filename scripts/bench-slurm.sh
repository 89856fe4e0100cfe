#!/usr/bin/env bash
#SBATCH --job-name=l4kde-bench
#SBATCH --cpus-per-task=1
#SBATCH --time=1-00:00:00
#
# Runs an l4kde bench as a Slurm job array of N shards, then merges them.
#
# Submit, on the login node, from the folder the paths are relative to:
#
#   scripts/bench-slurm.sh N OUT BENCH.toml [bench options...]
#   scripts/bench-slurm.sh 20 out/table1 std-shell/bench/table1.toml --time-limit 30
#
# It submits (sbatch) an array of N tasks, task K running
# `l4kde bench BENCH.toml ... --shard K/N --out OUT/shard-K --resume
# --jobs $SLURM_CPUS_PER_TASK`, and a merge job that starts once every task
# has succeeded (afterok) and writes runs.jsonl, the tables, figures and
# OMPL logs of the whole bench into OUT. Slurm's logs go to
# OUT/slurm-JOB_TASK.out and OUT/slurm-merge-JOB.out. The bench options go
# to every task and to the merge, which checks the records against them.
#
# A failed or timed-out task K leaves its records; submit it again with the
# merge behind it (it resumes where it stopped):
#
#   SHARDS=K scripts/bench-slurm.sh N OUT BENCH.toml [the same options]
#
# (SHARDS takes any --array list, e.g. 3,7-9.) Only the merge by itself:
# `l4kde bench BENCH.toml [options] --report-only --out OUT --merge OUT/shard-*`.
#
# Environment:
#   L4KDE        the l4kde binary (default: `l4kde` on PATH; the jobs get
#                the submitting shell's environment)
#   SBATCH_ARGS  more sbatch options for the tasks and the merge, e.g.
#                "--partition=short --time=4:00:00 --cpus-per-task=4"
#                (or sbatch's own SBATCH_* variables)
#   SHARDS       which tasks to submit (default 1-N)
set -euo pipefail

usage() {
  sed -n '6,35p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}
[[ $# -ge 3 ]] || usage
n=$1
out=$2
shift 2
[[ $n =~ ^[1-9][0-9]*$ ]] || { echo "bench-slurm.sh: N must be a whole number >= 1 (got '$n')" >&2; exit 2; }
l4kde=${L4KDE:-l4kde}

if [[ -n ${SLURM_ARRAY_TASK_ID:-} && -z ${L4KDE_SLURM_MERGE:-} ]]; then
  # A task of the array: one shard.
  k=$SLURM_ARRAY_TASK_ID
  exec "$l4kde" bench "$@" --shard "$k/$n" --out "$out/shard-$k" --resume \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --no-progress
fi

if [[ -n ${L4KDE_SLURM_MERGE:-} ]]; then
  # The merge job.
  shards=()
  for k in $(seq "$n"); do shards+=("$out/shard-$k"); done
  exec "$l4kde" bench "$@" --report-only --out "$out" --merge "${shards[@]}"
fi

# On the login node: submit the array, then the merge behind it.
command -v sbatch >/dev/null || { echo "bench-slurm.sh: sbatch not found (is this a Slurm login node?)" >&2; exit 1; }
mkdir -p "$out"
# shellcheck disable=SC2086 # SBATCH_ARGS holds several options
array=$(sbatch --parsable ${SBATCH_ARGS:-} --array="${SHARDS:-1-$n}" \
  --output="$out/slurm-%A_%a.out" "$0" "$n" "$out" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_ARGS:-} --dependency="afterok:$array" \
  --export=ALL,L4KDE_SLURM_MERGE=1 --output="$out/slurm-merge-%j.out" \
  "$0" "$n" "$out" "$@")
merge=${merge%%;*}
echo "submitted the shards as job array $array (tasks ${SHARDS:-1-$n}) and the merge as job $merge"
echo "shard records: $out/shard-K/runs.jsonl; Slurm logs: $out/slurm-*.out; tables: $out/report.md"
