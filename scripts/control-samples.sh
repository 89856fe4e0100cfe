#!/usr/bin/env bash
# How the extension's control choice decides what L4KDE's node choice is
# worth: RRT and AO-RRT with one random control (`control_samples=1`) and
# with the best of ten toward the sample (`control_samples=10`, AO-RRT's
# default), with the Euclidean and the learned selector.
#
#   scripts/control-samples.sh [OUT_DIR]      (default target/control-samples)
#
# For every scene × planner × K × seed it runs both selectors one after the
# other (so the machine's load affects them alike), each to its first
# solution. Writes OUT_DIR/runs.jsonl (one plan result per line, with the
# scene, Ω and K) and OUT_DIR/table.md (medians over the seeds).
#
# Knobs (environment): CASES ("scene:Ω" pairs, Ω "-" for a scene without
# one), PLANNERS, KS, SEEDS, L4KDE.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

out=${1:-target/control-samples}
cases=${CASES:-"pendulum_obstacles:- dubins_forest:0.5 dubins_open_behind:0.5"}
planners=${PLANNERS:-"rrt ao-rrt"}
ks=${KS:-"1 10"}
seeds=${SEEDS:-$(seq 1 20)}
# shellcheck source=scripts/sweep-lib.sh
source scripts/sweep-lib.sh
sweep_init "$out"

# one SCENE OMEGA PLANNER SELECTOR K SEED: one run, appended to runs.jsonl.
one() {
  local scene=$1 omega=$2 planner=$3 selector=$4 k=$5 seed=$6
  local set=()
  if [[ $omega != "-" ]]; then
    set=(--set "turn_rate=$omega")
  fi
  "$l4kde" plan "std-shell/scenes/$scene.toml" "${set[@]}" \
    --planner "$planner" --selector "$selector" --seed "$seed" \
    --param "control_samples=$k" --first-solution --time-limit 60 \
    --json "$tmp/r.json" >/dev/null
  sweep_record "$tmp/r.json" "scene=$scene" "turn_rate=\"$omega\"" "control_samples=$k"
}

for case in $cases; do
  scene=${case%%:*}
  omega=${case#*:}
  for planner in $planners; do
    for k in $ks; do
      for seed in $seeds; do
        for selector in euclidean learned; do
          one "$scene" "$omega" "$planner" "$selector" "$k" "$seed"
        done
      done
      echo "done: $scene Ω=$omega $planner K=$k" >&2
    done
  done
done

python3 - "$runs" >"$out/table.md" <<'EOF'
import json, statistics, sys
from collections import defaultdict
groups = defaultdict(list)
for line in open(sys.argv[1]):
    r = json.loads(line)
    key = (r["scene"], r["turn_rate"], r["planner"], r["control_samples"], r["selector"])
    groups[key].append(r)
def med(rs, f):
    return statistics.median(f(r) for r in rs)
print("Median over seeds of the time to first solution (s) and of the iterations;")
print("an unsolved run counts at its time limit. Euclidean / learned.")
print()
print("| scene | Ω | planner | control_samples | solved | time, s | iterations |")
print("|---|---|---|---:|---|---|---|")
for key in sorted({k[:4] for k in groups}):
    e, l = groups[key + ("euclidean",)], groups[key + ("learned",)]
    t = lambda r: r["time_to_solution_s"] if r["solved"] else r["elapsed_s"]
    it = lambda r: r["iterations"]
    solved = f"{sum(r['solved'] for r in e)}/{len(e)} / {sum(r['solved'] for r in l)}/{len(l)}"
    print(f"| {key[0]} | {key[1]} | {key[2]} | {key[3]} | {solved} | "
          f"{med(e, t):.4f} / {med(l, t):.4f} | {med(e, it):.0f} / {med(l, it):.0f} |")
EOF
echo "wrote $out/runs.jsonl and $out/table.md" >&2
