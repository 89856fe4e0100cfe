#!/usr/bin/env python3
"""The README's ratio tables from a bench's `ratios.md`.

    scripts/ratio-table.py RATIOS.md [SELECTOR]      (default SELECTOR: L4KDE)

Prints one Markdown table, planners down and groups across, each cell
*time ratio / iteration ratio / cost per iteration* of SELECTOR against the
standard selector, in bold where the time ratio exceeds 1.
"""
import sys

PLANNERS = ["RRT", "AO-RRT", "Anytime-RRT", "SST", "SST*"]


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    selector = sys.argv[2] if len(sys.argv) == 3 else "L4KDE"
    cells, groups = {}, []
    with open(sys.argv[1], encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            if not line.startswith("| ") or line.startswith("| group"):
                continue
            c = [x.strip() for x in line.strip().strip("|").split("|")]
            if len(c) < 9:
                sys.exit(f"{sys.argv[1]}:{n}: expected at least 9 columns, got {len(c)}")
            group, planner, sel = c[0], c[1], c[2]
            if sel != selector:
                continue
            if group not in groups:
                groups.append(group)
            text = f"{c[5]} / {c[6]} / {c[8]}"
            try:
                faster = float(c[5].rstrip("×")) > 1.0
            except ValueError:
                faster = False
            cells[(planner, group)] = f"**{text}**" if faster else text
    if not groups:
        sys.exit(f"{sys.argv[1]}: no rows for selector `{selector}`")
    print("| planner | " + " | ".join(groups) + " |")
    print("|---|" + "---|" * len(groups))
    for p in PLANNERS:
        row = [cells.get((p, g), "–") for g in groups]
        if all(x == "–" for x in row):
            continue
        name = p.replace("*", "\\*")
        print(f"| {name} | " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
