#!/usr/bin/env python3
"""compare.sh's timer when hyperfine is not installed; writes hyperfine-style JSON.

Usage: timeit.py --warmup N --runs N --export-json FILE CMD...  (each CMD one string, split
on spaces). The commands run round-robin (one run of each in turn), so a load that drifts
during the measurement affects all of them alike. Per command it records wall times and the
CPU time of the child (user and system, from wait4), and writes mean/stddev/median/min/max of
the wall times and the mean user and system times, under the names hyperfine uses.
"""

import argparse
import json
import os
import statistics
import subprocess
import time


def run_once(cmd):
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd.split(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    return time.perf_counter() - t0, ru.ru_utime, ru.ru_stime


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--export-json", required=True)
    ap.add_argument("cmds", nargs="+")
    a = ap.parse_args()
    for _ in range(a.warmup):
        for c in a.cmds:
            run_once(c)
    samples = {c: [] for c in a.cmds}
    for _ in range(a.runs):
        for c in a.cmds:
            samples[c].append(run_once(c))
    results = []
    for c in a.cmds:
        wall = [s[0] for s in samples[c]]
        results.append({
            "command": c,
            "mean": statistics.mean(wall),
            "stddev": statistics.stdev(wall) if len(wall) > 1 else None,
            "median": statistics.median(wall),
            "min": min(wall),
            "max": max(wall),
            "user": statistics.mean(s[1] for s in samples[c]),
            "system": statistics.mean(s[2] for s in samples[c]),
            "times": wall,
        })
    with open(a.export_json, "w") as f:
        json.dump({"results": results}, f, indent=1)


main()
