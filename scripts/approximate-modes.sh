#!/usr/bin/env bash
# The learned selector's approximate modes against its exact search and the
# Euclidean baseline, on the hard Dubins scenes.
#
#   scripts/approximate-modes.sh [OUT_DIR]      (default target/approximate)
#
# For every scene × planner × seed it runs, one after the other in this
# process order (so the machine's load affects all alike):
#   * the Euclidean baseline and the exact learned selector;
#   * the learned selector in each approximate mode (`--approximate`), for
#     its time to first solution;
#   * the exact learned run again with each mode as a shadow (`--shadow`),
#     for how often the mode picks the exact search's node on that run's
#     own queries and how much worse (exact Dubins time) its pick is.
# Every run stops at its first solution. Writes OUT_DIR/runs.jsonl (one plan
# result per line, with a `mode` and a `role` field) and OUT_DIR/table.md.
#
# Knobs (environment): SCENES, PLANNERS, TURN_RATES, SEEDS, MODES, L4KDE.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

out=${1:-target/approximate}
scenes=${SCENES:-"dubins_open_behind dubins_pocket dubins_maze dubins_forest"}
planners=${PLANNERS:-"rrt ao-rrt sst"}
turn_rates=${TURN_RATES:-"0.5"}
seeds=${SEEDS:-"1 2 3 4 5"}
modes=${MODES:-"bounds:8 bounds:16 nearest:16"}
# shellcheck source=scripts/sweep-lib.sh
source scripts/sweep-lib.sh
sweep_init "$out"

# one ROLE MODE SCENE PLANNER OMEGA SEED ARGS...: one run, appended to runs.jsonl.
one() {
  local role=$1 mode=$2 scene=$3 planner=$4 omega=$5 seed=$6
  shift 6
  "$l4kde" plan "std-shell/scenes/$scene.toml" --set "turn_rate=$omega" \
    --planner "$planner" --seed "$seed" --first-solution \
    --max-iterations 300000 --time-limit 60 --json "$tmp/r.json" "$@" >/dev/null
  sweep_record "$tmp/r.json" "role=$role" "mode=$mode" "turn_rate=$omega"
}

total=0
for _ in $scenes; do for _ in $planners; do for _ in $turn_rates; do for _ in $seeds; do
  total=$((total + 1))
done; done; done; done
done_runs=0
for scene in $scenes; do
  for planner in $planners; do
    for omega in $turn_rates; do
      for seed in $seeds; do
        one plan euclidean "$scene" "$planner" "$omega" "$seed" --selector euclidean
        one plan exact "$scene" "$planner" "$omega" "$seed" --selector learned
        for mode in $modes; do
          one plan "$mode" "$scene" "$planner" "$omega" "$seed" --selector learned --approximate "$mode"
          one shadow "$mode" "$scene" "$planner" "$omega" "$seed" --selector learned --shadow "$mode"
        done
        done_runs=$((done_runs + 1))
        printf '\r%d/%d scene-planner-seed cells' "$done_runs" "$total" >&2
      done
    done
  done
done
echo >&2

python3 - "$runs" >"$out/table.md" <<'EOF'
import collections, json, statistics as st, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
plans = collections.defaultdict(list)
shadows = collections.defaultdict(list)
for r in rows:
    key = (r["scene"].split("/")[-1].removesuffix(".toml"), r["planner"], r["turn_rate"])
    (plans if r["role"] == "plan" else shadows)[key + (r["mode"],)].append(r)
modes = []
for k in plans:
    if k[3] not in modes:
        modes.append(k[3])
def tts(r):
    return r["time_to_solution_s"] if r["solved"] else float("inf")
print("Median time to first solution (s) and, in brackets, Euclidean / this (>1: faster);")
print("µs per iteration; for the approximate modes, the shadow's agreement with the exact")
print("learned search on the exact run's queries and the mean exact-cost ratio of its pick.")
print()
print("| scene | planner | Ω | mode | solved | time to solution | µs/iteration | agreement | mean cost ratio |")
print("|---|---|---|---|---|---|---|---|---|")
for key in sorted({k[:3] for k in plans}):
    base = st.median(tts(r) for r in plans[key + ("euclidean",)])
    for mode in modes:
        rs = plans.get(key + (mode,), [])
        if not rs:
            continue
        t = st.median(tts(r) for r in rs)
        us = st.median(r["elapsed_s"] / max(r["iterations"], 1) * 1e6 for r in rs)
        ratio = base / t if t > 0 else float("inf")
        sh = shadows.get(key + (mode,), [])
        if sh:
            q = sum(r["selection"]["agreement"]["queries"] for r in sh)
            same = sum(r["selection"]["agreement"]["same_node"] for r in sh)
            agree = f"{same / q:.3f}" if q else "–"
            ratios = [r["selection"]["agreement"]["mean_value_ratio"] for r in sh]
            ratios = [x for x in ratios if x is not None]
            cost = f"{st.mean(ratios):.3f}" if ratios else "–"
        else:
            agree = cost = "–"
        solved = sum(r["solved"] for r in rs)
        print(f"| {key[0]} | {key[1]} | {key[2]} | {mode} | {solved}/{len(rs)} | {t:.4f} ({ratio:.2f}×) | {us:.1f} | {agree} | {cost} |")
EOF
cat "$out/table.md"
