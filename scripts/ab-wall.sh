#!/usr/bin/env bash
# Same-process wall-time comparison of two builds of `l4kde`: both
# binaries plan the same scene, planner, selector and seed one after the
# other, seed after seed, repeat after repeat, so the machine's drift
# falls on both alike; prints the summed wall time of each and B / A, and
# whether every seed grew the same tree with both (the plan digests).
#
#   scripts/ab-wall.sh BIN_A BIN_B SCENE PLANNER SELECTOR [SEEDS [REPEATS [PLAN ARGS...]]]
#
# SCENE is a name in std-shell/scenes (without `.toml`); SEEDS (default 8)
# and REPEATS (default 3) count runs; further arguments go to
# `l4kde plan` (default `--first-solution`), e.g.
#
#   git worktree add /tmp/base COMMIT && (cd /tmp/base && cargo build --release -p l4kde)
#   scripts/ab-wall.sh /tmp/base/target/release/l4kde target/release/l4kde \
#       dubins_maze rrt learned 8 3 --first-solution --set turn_rate=0.5
#
# Run nothing else meanwhile; differences of a few per cent need several
# repeats (a run of 20 seeds of the benches does not resolve them).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

if [ $# -lt 5 ]; then
    sed -n '2,19p' "$0" >&2
    exit 2
fi
a=$1 b=$2 scene=$3 planner=$4 selector=$5
seeds=${6:-8}
repeats=${7:-3}
shift $(($# < 7 ? $# : 7))
extra=("$@")
[ ${#extra[@]} -eq 0 ] && extra=(--first-solution)

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for r in $(seq "$repeats"); do
    for s in $(seq "$seeds"); do
        for which in A B; do
            bin=$a
            [ "$which" = B ] && bin=$b
            "$bin" plan "std-shell/scenes/$scene.toml" --planner "$planner" \
                --selector "$selector" --seed "$s" --json "$tmp/run.json" \
                "${extra[@]}" > /dev/null
            python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(sys.argv[2], sys.argv[3], d["elapsed_s"], d["digest"])' \
                "$tmp/run.json" "$which" "$s" >> "$tmp/times"
        done
    done
done
python3 - "$tmp/times" <<'EOF'
import collections, sys
total = collections.defaultdict(float)
digests = collections.defaultdict(set)
for line in open(sys.argv[1]):
    which, seed, elapsed, digest = line.split()
    total[which] += float(elapsed)
    digests[seed].add(digest)
same = all(len(d) == 1 for d in digests.values())
print(f"A {total['A']:.3f} s, B {total['B']:.3f} s, B / A {total['B'] / total['A']:.3f}; "
      + ("the same trees" if same else "the trees differ"))
EOF
