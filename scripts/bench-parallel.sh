#!/usr/bin/env bash
# Runs an l4kde bench in N shards with GNU parallel, then merges them.
#
#   scripts/bench-parallel.sh N OUT BENCH.toml [bench options...]
#   scripts/bench-parallel.sh 3 out/quick --quick --max-iterations 3000 --time-limit inf
#
# Shard K of N runs `l4kde bench ... --shard K/N --out OUT/shard-K --resume`
# (its records: OUT/shard-K/runs.jsonl; its output is printed with K in
# front of every line, and OUT/parallel.log is GNU parallel's job log);
# when every shard has succeeded, the merge writes runs.jsonl, the tables,
# figures and OMPL logs of the whole bench into OUT. The bench options (the
# bench file or --quick, --planners, --seeds, --max-iterations, ...) go to
# every shard and to the merge, which checks the records against them.
#
# If a shard fails (or the machine goes down), run the same command again:
# every shard resumes from its records, finished shards skip all their runs.
#
# Environment:
#   L4KDE           the l4kde binary (default: `l4kde` on PATH)
#   SHARD_JOBS      --jobs of each shard (default 1)
#   PARALLEL        options for GNU parallel itself, e.g. `-j 8` (shards at a
#                   time; default one per core) or `-S host1,host2 --wd .` to
#                   run them over ssh on machines that share OUT
#
# The whole of it is this one line (N = 3 here):
#   parallel l4kde bench BENCH.toml --shard {}/3 --out OUT/shard-{} --resume ::: 1 2 3 &&
#     l4kde bench BENCH.toml --report-only --out OUT --merge OUT/shard-{1,2,3}
set -euo pipefail

if [[ $# -lt 3 ]]; then
  sed -n '2,27p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
n=$1
out=$2
shift 2
[[ $n =~ ^[1-9][0-9]*$ ]] || { echo "bench-parallel.sh: N must be a whole number >= 1 (got '$n')" >&2; exit 2; }
l4kde=${L4KDE:-l4kde}
mkdir -p "$out"

# -q: the bench options reach l4kde as they are (spaces and all); --tag:
# each line of a shard's output starts with its K.
if ! parallel --will-cite -q --tag --joblog "$out/parallel.log" \
  "$l4kde" bench "$@" --shard "{}/$n" --out "$out/shard-{}" --resume \
  --jobs "${SHARD_JOBS:-1}" --no-progress \
  ::: $(seq "$n"); then
  echo "bench-parallel.sh: some shards failed (see $out/parallel.log);" \
    "run the same command again to resume them" >&2
  exit 1
fi
shards=()
for k in $(seq "$n"); do shards+=("$out/shard-$k"); done
"$l4kde" bench "$@" --report-only --out "$out" --merge "${shards[@]}"
