#!/usr/bin/env python3
"""Summarises a callgrind profile by function: self and inclusive cost, top N of each.

Usage: cg_summary.py CALLGRIND_OUT [N]. callgrind_annotate splits a function's cost by the
source file of inlined code (file:function pairs); this sums those parts per function and
shortens the long Rust paths, so the table reads as "where does the time go".
"""

import re
import subprocess
import sys
from collections import defaultdict

LINE = re.compile(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.*?):(.*?)(?: \[.*\])?$")


def costs(path, inclusive):
    out = subprocess.run(
        ["callgrind_annotate", f"--inclusive={'yes' if inclusive else 'no'}", "--threshold=100", "--auto=no", path],
        capture_output=True, text=True, check=True).stdout
    total, per = 0, defaultdict(int)
    for line in out.splitlines():
        if "PROGRAM TOTALS" in line:
            total = int(line.split()[0].replace(",", ""))
            continue
        m = LINE.match(line)
        if m:
            n, fn = int(m.group(1).replace(",", "")), short(m.group(3))
            # Inclusive cost of a function is the max over its file parts, not the sum
            # (each part already counts the callees); self cost is the sum of the parts.
            per[fn] = max(per[fn], n) if inclusive else per[fn] + n
    return total, per


def short(fn):
    fn = re.sub(r"<impl ([\w:]+::)?(\w+)(<[^>]*>)?>", r"\2", fn)
    fn = fn.replace("ccl_runtime::", "").replace("core::ptr::drop_in_place", "drop_in_place")
    return re.sub(r"\b(\w+::)+(?=\w+::\w)", "", fn) if len(fn) > 90 else fn


def main():
    path, n = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 20
    for inclusive in (False, True):
        total, per = costs(path, inclusive)
        print(f"\n{'inclusive' if inclusive else 'self'} cost, total {total:,} Ir")
        for fn, c in sorted(per.items(), key=lambda kv: -kv[1])[:n]:
            print(f"{100 * c / total:6.2f}%  {c:>14,}  {fn}")


main()
