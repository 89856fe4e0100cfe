#!/usr/bin/env python3
"""Networks of one system against the Euclidean baseline, on one scene.

    scripts/compare-weights.py SCENE WEIGHTS[,WEIGHTS...] [SEEDS] [PLAN ARGS...]

For RRT, AO-RRT, Anytime-RRT, SST and SST*, and seeds 1..SEEDS (default
20), runs `l4kde plan SCENE --first-solution` back to back: the Euclidean
selector, the learned selector with the compiled-in network and the
learned selector with `--weights W` for each W of the comma-separated
list (several networks compared in the same processes); PLAN ARGS (for
example `--set torque1_max=7`) go to every run. Prints a Markdown table: per
planner and selector the runs solved, the median time to first solution,
iterations and µs per iteration, the nodes scored per query, and the
Euclidean median time over this one (> 1: faster). The runs of a seed
follow each other, so load on the machine affects them alike.
SELECTORS adds selectors that take no network, comma separated (for
example SELECTORS=bound), run after the networks; EXCESS_WEIGHTS adds
the compiled-in network at each of these excess weights, comma separated
(`--excess-weight W`, for example EXCESS_WEIGHTS=1,0.1), run before them.
WEIGHTS may be empty ('') to compare the compiled-in network only.
L4KDE names the binary (default target/release/l4kde); FIRST_SEED, the
first seed (default 1: seeds FIRST_SEED..FIRST_SEED + SEEDS - 1), so that
a network can be chosen on one set of seeds and reported on another.
"""
import json
import os
import statistics as st
import subprocess
import sys
import tempfile

if len(sys.argv) < 3:
    sys.exit(__doc__)
binary = os.environ.get("L4KDE", "target/release/l4kde")
first_seed = int(os.environ.get("FIRST_SEED", "1"))
scene, weights = sys.argv[1], sys.argv[2]
rest = sys.argv[3:]
seeds = 20
if rest and rest[0].isdigit():
    seeds, rest = int(rest[0]), rest[1:]
planners = ["rrt", "ao-rrt", "anytime-rrt", "sst", "sst-star"]
selectors = [
    ("euclidean", ["--selector", "euclidean"]),
    ("compiled-in", ["--selector", "learned"]),
] + [
    (os.path.basename(w), ["--selector", "learned", "--weights", w])
    for w in weights.split(",") if w
] + [
    (f"compiled-in, excess {w}", ["--selector", "learned", "--excess-weight", w])
    for w in os.environ.get("EXCESS_WEIGHTS", "").split(",") if w
] + [
    (name, ["--selector", name])
    for name in os.environ.get("SELECTORS", "").split(",") if name
]
record = os.path.join(tempfile.mkdtemp(), "run.json")


def run(planner, seed, args):
    cmd = [binary, "plan", scene, "--planner", planner, "--seed", str(seed),
           "--first-solution", "--time-limit", "20", "--json", record]
    subprocess.run(cmd + args + rest, check=True, stdout=subprocess.DEVNULL)
    with open(record) as f:
        return json.load(f)


def time_to_solution(r):
    return r["time_to_solution_s"] if r["solved"] else float("inf")


print(f"`{' '.join(['compare-weights.py', scene, weights, str(seeds)] + rest)}` (seeds {first_seed}..{first_seed + seeds - 1})")
print()
print("| planner | selector | solved | median time (s) | median iterations "
      "| median µs/iteration | scored/query | Euclidean / this time |")
print("|---|---|---|---:|---:|---:|---:|---:|")
for planner in planners:
    runs = {name: [] for name, _ in selectors}
    for seed in range(first_seed, first_seed + seeds):
        for name, args in selectors:
            runs[name].append(run(planner, seed, args))
    base = st.median(time_to_solution(r) for r in runs["euclidean"])
    for name, _ in selectors:
        rs = runs[name]
        t = st.median(time_to_solution(r) for r in rs)
        its = st.median(r["iterations"] for r in rs)
        us = st.median(r["elapsed_s"] / max(r["iterations"], 1) * 1e6 for r in rs)
        queries = sum(r["selection"]["queries"] for r in rs)
        scored = sum(r["selection"]["scored"] for r in rs)
        solved = sum(r["solved"] for r in rs)
        print(f"| {planner} | {name} | {solved}/{len(rs)} | {t:.4f} | {its:.0f} | {us:.1f} "
              f"| {scored / max(queries, 1):.1f} | {base / t:.2f}× |")
