#!/usr/bin/env python3
"""How much a 20-seed median moves: a bench's ratios over blocks of seeds.

    scripts/seed-blocks.py RUNS.jsonl [BLOCK]

Reads the run records of `l4kde bench` (`runs.jsonl`) and, per group
(scene, turn rate and other swept parameters) and planner, splits the
seeds into consecutive blocks of BLOCK (default 20) and prints, per block
and for all seeds, the median iterations to a first solution of each
selector and the ratios of the Euclidean median over the other
selectors' (iterations and time; > 1: the selector needs fewer). Only
seeds that every selector of the group ran count; refused combinations
(status "n/a") are left out. An unsolved run counts
at its iteration and time when it stopped, as in the bench's report.
"""
import json
import statistics as st
import sys


def key_of(run):
    params = ",".join(f"{k}={v}" for k, v in sorted(run["group_params"].items()))
    return (run["scene"], params, run["planner"])


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    block = int(sys.argv[2]) if len(sys.argv) == 3 else 20
    if block < 1:
        sys.exit("BLOCK must be at least 1")
    groups = {}
    with open(sys.argv[1]) as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                run = json.loads(line)
                if run.get("status") == "n/a":
                    continue  # a combination the bench refused (AO-EST with L4KDE)
                groups.setdefault(key_of(run), {}).setdefault(run["selector"], {})[run["seed"]] = run
            except (ValueError, KeyError) as e:
                sys.exit(f"{sys.argv[1]}:{n}: not a run record ({e})")
    for (scene, params, planner), by in sorted(groups.items()):
        if "euclidean" not in by:
            continue
        others = [s for s in sorted(by) if s != "euclidean"]
        if not others:
            continue
        seeds = sorted(set.intersection(*(set(v) for v in by.values())))
        print(f"\n{scene} {params} {planner}: {len(seeds)} seeds")
        print("median iterations per selector, then per other selector the ratios")
        print("(Euclidean over it) of iterations and of time")
        head = "seeds       " + " ".join(f"{s[:9]:>9}" for s in ["euclidean"] + others)
        head += "  " + " ".join(f"{s[:9] + ' it':>12} {'time':>9}" for s in others)
        print(head)
        blocks = [seeds[i:i + block] for i in range(0, len(seeds), block)]
        if len(blocks) > 1:
            blocks.append(seeds)
        for b in blocks:
            def med(sel, field):
                return st.median(
                    by[sel][s][field] if by[sel][s][field] is not None else by[sel][s]["iterations"]
                    for s in b
                )

            def med_time(sel):
                return st.median(
                    by[sel][s]["time_to_solution_s"]
                    if by[sel][s]["time_to_solution_s"] is not None
                    else by[sel][s]["wall_s"]
                    for s in b
                )

            its = {s: med(s, "first_solution_iteration") for s in ["euclidean"] + others}
            times = {s: med_time(s) for s in ["euclidean"] + others}
            label = f"{b[0]}-{b[-1]}" if b is not seeds else "all"
            row = f"{label:<11} " + " ".join(f"{its[s]:9.0f}" for s in ["euclidean"] + others)
            row += "  " + " ".join(
                f"{its['euclidean'] / max(its[s], 1):11.2f}× {times['euclidean'] / max(times[s], 1e-9):8.2f}×"
                for s in others
            )
            print(row)


if __name__ == "__main__":
    main()
