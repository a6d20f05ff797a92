#!/usr/bin/env bash
# Side-by-side comparison of ccl with Lua 5.4 and CPython 3 on the workloads of
# scripts/bench/ (see docs/performance.md). One command: builds ccl (release), generates the
# large parse file, checks that the three versions of every workload print the same output,
# times them (hyperfine if installed, else scripts/bench/timeit.py), and prints the ratio table,
# the parse+check throughput and the peak memory of a 1000-instance compose.
#
# Usage: scripts/compare.sh [--runs N] [--warmup N] [--lines N] [--only w1,w2] [--no-build]
#                           [--metric cpu|wall] [--markdown FILE] [--baseline CCL] [--history FILE]
# --baseline CCL also runs another ccl binary (the engine before a change): every workload must
# print the same with both (a differential check; exit 1 if not), and the table gets its time and
# the ratio to it. --history FILE appends this run's table to FILE (tab-separated, one line per
# workload; scripts/bench/history.py FILE prints the per-workload table over time).
# --metric cpu (the default) times each run by its user+system CPU time, which other load on a
# shared machine disturbs far less than wall time; --metric wall uses hyperfine's median.
# Environment: CCL (a ccl binary; implies --no-build), CARGO_TARGET_DIR, LUA, LUAC, PYTHON,
# HYPERFINE (empty: use scripts/bench/timeit.py, which also interleaves the commands).
# Exit status: 0 ok, 1 some version's output disagrees, 2 a required tool is missing.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BENCH=$ROOT/scripts/bench
WORKLOADS=(guard_loop fib compose lists records pid parse)
RUNS=5
WARMUP=1
LINES=100000
METRIC=cpu
BUILD=1
MARKDOWN=
ONLY=
BASELINE=
HISTORY=

while [ $# -gt 0 ]; do
  case $1 in
    --runs) RUNS=$2; shift 2 ;;
    --warmup) WARMUP=$2; shift 2 ;;
    --lines) LINES=$2; shift 2 ;;
    --metric) METRIC=$2; shift 2 ;;
    --only) ONLY=$2; shift 2 ;;
    --no-build) BUILD=0; shift ;;
    --markdown) MARKDOWN=$2; shift 2 ;;
    --baseline) BASELINE=$2; shift 2 ;;
    --history) HISTORY=$2; shift 2 ;;
    -h | --help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "compare.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
if [ -n "$ONLY" ]; then IFS=, read -r -a WORKLOADS <<<"$ONLY"; fi
case $METRIC in cpu | wall) ;; *) echo "compare.sh: --metric is cpu or wall" >&2; exit 2 ;; esac

# --- Tools: report everything that is missing, install nothing. -------------------------------
missing=0
need() { # need NAME HOW: NAME is a command that must exist.
  if ! command -v "$1" >/dev/null 2>&1; then
    echo "missing: $1 ($2)" >&2
    missing=1
  fi
}
LUA=${LUA:-$(command -v lua5.4 || true)}
LUAC=${LUAC:-$(command -v luac5.4 || true)}
command -v "${LUA:-lua5.4}" >/dev/null || { echo "missing: lua5.4 (apt-get install -y lua5.4)" >&2; missing=1; }
command -v "${LUAC:-luac5.4}" >/dev/null || { echo "missing: luac5.4 (apt-get install -y lua5.4)" >&2; missing=1; }
need python3 "apt-get install -y python3"
if [ -n "${CCL:-}" ]; then BUILD=0; else need cargo "https://rustup.rs"; fi
[ $missing = 0 ] || exit 2
# A pyenv shim is a shell script that costs tens of ms per start: time the real interpreter.
PYTHON=${PYTHON:-$(python3 -c 'import sys; print(sys.executable)')}
# HYPERFINE= (set and empty) forces the fallback timing loop.
HYPERFINE=${HYPERFINE-$(command -v hyperfine || true)}
[ -n "$HYPERFINE" ] || echo "note: hyperfine not found (apt-get install -y hyperfine); using scripts/bench/timeit.py" >&2
GNU_TIME=
[ -x /usr/bin/time ] && GNU_TIME=/usr/bin/time
[ -n "$GNU_TIME" ] || echo "note: /usr/bin/time not found (apt-get install -y time); peak memory by polling /proc" >&2

# --- Build and generate. ------------------------------------------------------------------------
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
if [ $BUILD = 1 ]; then
  echo "building ccl (release, target dir $TARGET)..." >&2
  (cd "$ROOT" && CARGO_TARGET_DIR=$TARGET cargo build --release --quiet --bin ccl)
fi
CCL=${CCL:-$TARGET/release/ccl}
[ -x "$CCL" ] || { echo "compare.sh: no ccl binary at $CCL" >&2; exit 2; }
if [ -n "$BASELINE" ]; then
  BASELINE=$(realpath "$BASELINE" 2>/dev/null || echo "$BASELINE")
  [ -x "$BASELINE" ] || { echo "compare.sh: no baseline ccl binary at $BASELINE" >&2; exit 2; }
fi

WORK=$(mktemp -d "${TMPDIR:-/tmp}/ccl-compare.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
"$PYTHON" "$BENCH/parse/gen.py" "$WORK" "$LINES"

# The commands of a workload, one per line: ccl, lua, python (and the baseline ccl).
commands() {
  local w=$1 d=$BENCH/$1
  if [ "$w" = parse ]; then
    echo "$CCL check $WORK/big.ccl"
    echo "$LUAC -p $WORK/big.lua"
    echo "$PYTHON $BENCH/parse/compile.py $WORK/big.py"
    [ -z "$BASELINE" ] || echo "$BASELINE check $WORK/big.ccl"
  else
    echo "$CCL run $d/$w.ccl"
    echo "$LUA $d/$w.lua"
    echo "$PYTHON $d/$w.py"
    [ -z "$BASELINE" ] || echo "$BASELINE run $d/$w.ccl"
  fi
}

# calc EXPR: floating-point arithmetic (awk, so that bc is not needed).
calc() { awk "BEGIN { printf \"%.6f\", $1 }"; }

# peak_kb FILE CMD...: runs CMD with stdout to FILE (the exit status is appended as a last line
# "status N") and stderr to FILE.err, and prints its peak RSS in KB.
peak_kb() {
  local out=$1; shift
  local st=0
  if [ -n "$GNU_TIME" ]; then
    "$GNU_TIME" -f %M -o "$WORK/rss" "$@" >"$out" 2>"$out.err" || st=$?
    echo "status $st" >>"$out"
    tail -n 1 "$WORK/rss"
  else
    # getrusage would count the Python that forked the child, so poll the child's own
    # high-water mark (VmHWM only grows; the last 2 ms of a run can be missed).
    "$PYTHON" - "$out" "$@" <<'EOF'
import subprocess, sys, time
hwm = 0
with open(sys.argv[1], "w") as f, open(sys.argv[1] + ".err", "w") as err:
    p = subprocess.Popen(sys.argv[2:], stdout=f, stderr=err)
    while p.poll() is None:
        try:
            with open(f"/proc/{p.pid}/status") as s:
                hwm = max([hwm] + [int(l.split()[1]) for l in s if l.startswith("VmHWM:")])
        except (OSError, ValueError):
            pass
        time.sleep(0.002)
    f.write(f"status {p.returncode}\n")
print(hwm)
EOF
  fi
}

# seconds W: times the workload's commands; prints "ccl lua python [baseline] noise": each one's
# median wall time (--metric wall) or mean user+system CPU time (--metric cpu), and the largest
# relative spread of the wall times (stddev/mean, in %).
seconds() {
  local w=$1
  mapfile -t cmds < <(commands "$w")
  if [ -n "$HYPERFINE" ]; then
    "$HYPERFINE" --style none --shell=none --warmup "$WARMUP" --runs "$RUNS" \
      --export-json "$WORK/$w.json" "${cmds[@]}" >"$WORK/$w.timing"
  else
    "$PYTHON" "$BENCH/timeit.py" --warmup "$WARMUP" --runs "$RUNS" \
      --export-json "$WORK/$w.json" "${cmds[@]}" >"$WORK/$w.timing"
  fi
  "$PYTHON" -c 'import json, sys
rs = json.load(open(sys.argv[1]))["results"]
noise = max(100 * (r["stddev"] or 0) / r["mean"] for r in rs)
t = [r["median"] if sys.argv[2] == "wall" else r["user"] + r["system"] for r in rs]
print(" ".join("%.4f" % x for x in t), "%.1f" % noise)' "$WORK/$w.json" "$METRIC"
}

# --- Verify, then time. -------------------------------------------------------------------------
disagree=0
declare -A RESULT RSS
for w in "${WORKLOADS[@]}"; do
  mapfile -t cmds < <(commands "$w")
  # A command is a string split on spaces, as hyperfine --shell=none splits it (so the paths
  # involved must not contain spaces).
  # shellcheck disable=SC2086
  RSS[$w]=$(peak_kb "$WORK/$w.ccl.out" ${cmds[0]})
  # shellcheck disable=SC2086
  peak_kb "$WORK/$w.lua.out" ${cmds[1]} >/dev/null
  # shellcheck disable=SC2086
  peak_kb "$WORK/$w.py.out" ${cmds[2]} >/dev/null
  for l in lua py; do
    if ! cmp -s "$WORK/$w.ccl.out" "$WORK/$w.$l.out"; then
      echo "DISAGREE: $w: ccl and $l print different output:" >&2
      diff "$WORK/$w.ccl.out" "$WORK/$w.$l.out" | head -n 10 >&2 || true
      disagree=1
    fi
  done
  if [ -n "$BASELINE" ]; then
    # shellcheck disable=SC2086
    peak_kb "$WORK/$w.base.out" ${cmds[3]} >/dev/null
    if ! cmp -s "$WORK/$w.ccl.out" "$WORK/$w.base.out"; then
      echo "DISAGREE: $w: ccl and the baseline ($BASELINE) print different output:" >&2
      diff "$WORK/$w.ccl.out" "$WORK/$w.base.out" | head -n 10 >&2 || true
      disagree=1
    fi
  fi
  if ! grep -qx "status 0" "$WORK/$w.ccl.out"; then
    echo "FAILED: $w: ccl did not exit 0" >&2
    head -n 5 "$WORK/$w.ccl.out.err" >&2 || true
    disagree=1
  fi
done
[ $disagree = 0 ] || { echo "compare.sh: outputs disagree; not timing" >&2; exit 1; }
echo "outputs agree on: ${WORKLOADS[*]}" >&2

LOAD0=$(cut -d' ' -f1-3 /proc/loadavg)
for w in "${WORKLOADS[@]}"; do
  echo "timing $w..." >&2
  RESULT[$w]=$(seconds "$w")
done

# --- Report. ------------------------------------------------------------------------------------
# result W: sets c, l, p (ccl, lua and python seconds), b (the baseline's, if any) and noise
# from what `seconds W` printed.
result() {
  if [ -n "$BASELINE" ]; then
    read -r c l p b noise <<<"${RESULT[$1]}"
  else
    read -r c l p noise <<<"${RESULT[$1]}"
  fi
}

report() {
  local md=$1 sep fmt extra_h="" extra_s="" extra_f=""
  if [ -n "$BASELINE" ]; then extra_h=" | base s | ccl/base"; extra_s="|---:|---:"; fi
  if [ "$md" = 1 ]; then
    echo "| workload | ccl s | lua s | python s | ccl/lua | ccl/python | ccl peak MB | noise %${extra_h} |"
    echo "|---|---:|---:|---:|---:|---:|---:|---:${extra_s}|"
    [ -z "$BASELINE" ] || extra_f=" %.3f | %.2f |"
    fmt="| %s | %.3f | %.3f | %.3f | %.2f | %.2f | %.1f | %.1f |${extra_f}\n"
  else
    if [ -n "$BASELINE" ]; then
      printf "%-11s %8s %8s %9s %8s %11s %12s %8s %8s %9s\n" workload "ccl s" "lua s" "python s" ccl/lua ccl/python "ccl peak MB" "noise %" "base s" ccl/base
      extra_f=" %8.3f %9.2f"
    else
      printf "%-11s %8s %8s %9s %8s %11s %12s %8s\n" workload "ccl s" "lua s" "python s" ccl/lua ccl/python "ccl peak MB" "noise %"
    fi
    fmt="%-11s %8.3f %8.3f %9.3f %8.2f %11.2f %12.1f %8.1f${extra_f}\n"
  fi
  for w in "${WORKLOADS[@]}"; do
    result "$w"
    local extra=()
    [ -z "$BASELINE" ] || extra=("$b" "$(calc "$c / $b")")
    # shellcheck disable=SC2059
    printf "$fmt" "$w" "$c" "$l" "$p" "$(calc "$c / $l")" "$(calc "$c / $p")" "$(calc "${RSS[$w]} / 1024")" "$noise" "${extra[@]}"
  done
  sep=$([ "$md" = 1 ] && echo "- " || echo "")
  for w in "${WORKLOADS[@]}"; do
    if [ "$w" = parse ]; then
      read -r c _ <<<"${RESULT[$w]}"
      local bytes
      bytes=$(wc -c <"$WORK/big.ccl")
      printf "%sparse+check: %d lines, %.2f MB in %.3f s = %.2f MB/s\n" "$sep" \
        "$(wc -l <"$WORK/big.ccl")" "$(calc "$bytes / 1000000")" "$c" "$(calc "$bytes / 1000000 / $c")"
    fi
  done
  printf "%speak memory of a 1000-instance compose (1000 steps): %.1f MB\n" "$sep" "$(calc "$MEM1000 / 1024")"
}

# history FILE: appends this run to FILE, one tab-separated line per workload (with a header
# when FILE is new); scripts/bench/history.py FILE turns it into a table over time.
history() {
  local f=$1 commit day cpu
  [ -s "$f" ] || printf "date\tcommit\tmachine\tmetric\truns\tworkload\tccl_s\tlua_s\tpython_s\tccl_lua\tccl_python\tccl_peak_mb\tnoise_pct\n" >"$f"
  commit=$(cd "$ROOT" && git rev-parse --short HEAD 2>/dev/null || echo unknown)
  # (The tree's commit: a CCL binary built from another tree is the caller's to label.)
  [ -z "$(cd "$ROOT" && git status --porcelain --untracked-files=no 2>/dev/null)" ] || commit="$commit+changes"
  day=$(date -u +%Y-%m-%d)
  cpu="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //') x$(nproc)"
  for w in "${WORKLOADS[@]}"; do
    result "$w"
    printf "%s\t%s\t%s\t%s\t%s\t%s\t%.3f\t%.3f\t%.3f\t%.2f\t%.2f\t%.1f\t%.1f\n" "$day" "$commit" "$cpu" "$METRIC" "$RUNS" \
      "$w" "$c" "$l" "$p" "$(calc "$c / $l")" "$(calc "$c / $p")" "$(calc "${RSS[$w]} / 1024")" "$noise" >>"$f"
  done
}
MEM1000=$(peak_kb "$WORK/compose1000.out" "$CCL" run "$BENCH/compose1000/compose1000.ccl")
if ! grep -qx "status 0" "$WORK/compose1000.out"; then
  echo "FAILED: compose1000 did not exit 0" >&2
  head -n 5 "$WORK/compose1000.out.err" >&2 || true
  exit 1
fi

header() {
  echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores;" \
    "$("$LUA" -v 2>&1 | cut -d' ' -f1-2); Python $("$PYTHON" -c 'import platform; print(platform.python_version())');" \
    "$("$CCL" --version); commit $(cd "$ROOT" && git rev-parse --short HEAD 2>/dev/null || echo unknown)"
  if [ "$METRIC" = wall ]; then what="median wall time"; else what="mean user+system CPU time"; fi
  echo "seconds: $what of $RUNS runs after $WARMUP warmup ($([ -n "$HYPERFINE" ] && echo hyperfine || echo timeit.py));" \
    "ccl/lua < 1 means ccl is faster; noise: largest wall-time spread (stddev/mean) of the commands timed"
  [ -z "$BASELINE" ] || echo "baseline: $BASELINE ($("$BASELINE" --version)); ccl/base < 1 means the new engine is faster"
  echo "load average before timing: $LOAD0"
}
echo
header
report 0
if [ -n "$MARKDOWN" ]; then
  { header | sed 's/^/- /'; echo; report 1; } >"$MARKDOWN"
fi
if [ -n "$HISTORY" ]; then
  history "$HISTORY"
  echo "appended to $HISTORY" >&2
fi
