#!/usr/bin/env python3
"""The per-workload table over time, from the file `scripts/compare.sh --history FILE` appends to.

Usage: scripts/bench/history.py FILE [--value ccl_lua|ccl_python|ccl_s|ccl_peak_mb]

One row per measurement (date, commit, machine), one column per workload, the chosen value
(default ccl/lua) in each cell, as a Markdown table; the last column is the largest noise of
the row (above ~10%, the machine was busy: compare with care).
"""
import argparse
import csv
import sys

WORKLOADS = ["guard_loop", "fib", "compose", "lists", "records", "pid", "parse"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--value", default="ccl_lua", choices=["ccl_lua", "ccl_python", "ccl_s", "ccl_peak_mb"])
    args = ap.parse_args()
    try:
        with open(args.file, newline="") as f:
            rows = list(csv.DictReader(f, delimiter="\t"))
    except OSError as e:
        print(f"history.py: cannot read {args.file}: {e}", file=sys.stderr)
        return 66
    # One measurement = one compare.sh run: consecutive lines with the same date, commit, machine.
    runs: list[tuple[tuple[str, str, str], dict[str, dict[str, str]]]] = []
    for r in rows:
        key = (r["date"], r["commit"], r["machine"])
        if not runs or runs[-1][0] != key or r["workload"] in runs[-1][1]:
            runs.append((key, {}))
        runs[-1][1][r["workload"]] = r
    seen = [w for w in WORKLOADS if any(w in m for _, m in runs)]
    seen += sorted({w for _, m in runs for w in m} - set(seen))
    print("| date | commit | machine | " + " | ".join(seen) + " | noise % |")
    print("|---|---|---|" + "---:|" * len(seen) + "---:|")
    for (day, commit, machine), m in runs:
        cells = [m[w][args.value] if w in m else "" for w in seen]
        noise = max((float(r["noise_pct"]) for r in m.values()), default=0.0)
        print(f"| {day} | {commit} | {machine} | " + " | ".join(cells) + f" | {noise:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
