#!/usr/bin/env python3
"""Instructions per function of one selection probe on a QEMU board.

Reads a QEMU log written with `-d in_asm,exec,nochain` (every translated
block's instructions once, then one `Trace` line per executed block) and
an `llvm-nm` listing of the firmware, and prints where the instructions of
the probe's queries go: from the first entry into the search function
(SEARCH) after the N-th entry into the probe function (PROBE) to the next
entry into PROBE. With the firmware's `probes-only` feature the learned
probe runs twice, the prepared-cache probe first (N = 1).

    firmware-profile.py TRACE NM_LISTING QUERIES [PROBE SEARCH [N]]

Block instruction counts come from the `IN:` listings; a block translated
again keeps its last count. Calls per query count the entries into a
function's first address.
"""
import collections
import re
import sys


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    trace, nm, queries = sys.argv[1], sys.argv[2], int(sys.argv[3])
    probe_name = sys.argv[4] if len(sys.argv) > 4 else "demo13probe_learned"
    search_name = sys.argv[5] if len(sys.argv) > 5 else "IndexedSelector$LT$X$C$Sc$GT$6search"
    nth = int(sys.argv[6]) if len(sys.argv) > 6 else 1
    starts = {}
    probe = search = None
    for line in open(nm):
        parts = line.split()
        if len(parts) < 3 or parts[1].lower() != "t":
            continue
        addr = int(parts[0], 16) & ~1
        starts[addr] = parts[2]
        if probe_name in parts[2]:
            probe = addr
        if search_name in parts[2] and search is None:
            search = addr
    if probe is None or search is None:
        sys.exit(f"no symbol for {probe_name} or {search_name} in {nm}")
    # The search is generic: every copy whose name matches counts.
    searches = {a for a, n in starts.items() if search_name in n}
    insn = re.compile(r"^0x([0-9a-f]{8}):")
    length = {}
    cur, n = None, 0
    entered, on = 0, False
    spent, calls = collections.Counter(), collections.Counter()
    with open(trace, errors="replace") as f:
        for line in f:
            c = line[0]
            if c == "0":
                m = insn.match(line)
                if m:
                    if cur is None:
                        cur, n = int(m.group(1), 16), 0
                    n += 1
            elif c == "T":
                if cur is not None:
                    length[cur], cur = n, None
                i = line.index("[")
                pc = int(line[i + 1 : line.index("]")].split("/")[1], 16)
                if pc == probe:
                    entered += 1
                    if entered > nth:
                        break
                if entered == nth and pc in searches:
                    on = True
                if not on:
                    continue
                spent[line[line.index("]") + 2 :].strip()] += length.get(pc, 0)
                if pc in starts:
                    calls[starts[pc]] += 1
            elif c == "I" and cur is not None:
                length[cur], cur = n, None
    total = sum(spent.values())
    if total == 0:
        sys.exit("the probe's queries were not found in the trace")
    print(f"{total / queries:.0f} instructions per query ({queries} queries)")
    print(f"{'share':>6} {'per query':>10} {'calls/query':>11}  function")
    for name, v in spent.most_common(25):
        print(f"{100 * v / total:5.1f}% {v / queries:10.0f} {calls[name] / queries:11.2f}  {demangle(name)}")


def demangle(name):
    """The path of a legacy-mangled Rust name, without its hash."""
    if not name.startswith("_ZN"):
        return name
    out, i = [], 3
    while i < len(name) and name[i].isdigit():
        j = i
        while name[j].isdigit():
            j += 1
        k = int(name[i:j])
        out.append(name[j : j + k])
        i = j + k
    if out and re.fullmatch(r"h[0-9a-f]{16}", out[-1]):
        out.pop()
    s = "::".join(out)
    for a, b in (("$LT$", "<"), ("$GT$", ">"), ("$u20$", " "), ("$C$", ","), ("..", "::")):
        s = s.replace(a, b)
    return s


if __name__ == "__main__":
    main()
