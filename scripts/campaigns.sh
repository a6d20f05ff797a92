#!/usr/bin/env bash
# The fault campaigns of docs/campaigns.md, regenerated and run from the repository root.
#
#   scripts/campaigns.sh OUT [--sample N] [--jobs N] [--only NAME]
#
# Campaigns (each a directory under OUT with its RUNS file, results.jsonl, summary.json and
# report.html):
#   sweeps   every single fault of every kind (remove, restart, drop, arm) at every 250 ticks
#            on every bundled structure up to 4x2 (single, beam, column, wall, notch, default,
#            tower), under 0%, 2% and 10% frame loss, fixed action durations (--arm-motion
#            fixed: the protocol is the same, the runs are 2-4 times cheaper than with planned
#            motions)
#   plaza    a sample of the same sweeps on the 5x5 plaza (400 runs per kind of its 14,784)
#   planned  a sample of the sweeps on the default structure with planned motions (the
#            default of ccl sim; 250 runs per kind)
#   hall10   a sample of the sweeps on the 10x10 hall (25 runs per kind: its runs take minutes)
#   random   500 random combinations of 1 to 3 faults, frame loss up to 30%, over the bundled
#            structures, planned motions
#   rules    the seed's rules against ours: the same removals and restarts on the default
#            structure with --rules seed and --rules column (300 runs each)
# --sample N keeps N runs of each RUNS file (seeded), for a quick look.
set -euo pipefail
cd "$(dirname "$0")/.."

out=${1:?usage: scripts/campaigns.sh OUT [--sample N] [--jobs N] [--only NAME]}
shift
sample=""
jobs=""
only=""
while [ $# -gt 0 ]; do
    case "$1" in
        --sample) sample="--sample $2"; shift 2 ;;
        --jobs) jobs="--jobs $2"; shift 2 ;;
        --only) only="$2"; shift 2 ;;
        *) echo "scripts/campaigns.sh: unknown option $1" >&2; exit 64 ;;
    esac
done
cargo build --release -q
# A copy of the binary: rebuilding while a campaign runs must not change its runs.
ccl="$out/ccl"
mkdir -p "$out"
cp target/release/ccl "$ccl"

gen() { # FILE ARGS...
    local file=$1
    shift
    # shellcheck disable=SC2086
    "$ccl" campaign gen "$@" $sample >>"$file"
}

structure_args() { # NAME
    case "$1" in
        notch) echo "--structure programs/structures/notch.grs --map programs/structures/notch.map" ;;
        *) echo "--structure programs/structures/$1.grs" ;;
    esac
}

want() { [ -z "$only" ] || [ "$only" = "$1" ]; }

run() { # NAME
    echo "== campaign $1: $(grep -vc '^#' "$out/$1/runs") runs"
    # shellcheck disable=SC2086
    "$ccl" campaign run "$out/$1/runs" --out "$out/$1" $jobs || true
}

if want sweeps; then
    mkdir -p "$out/sweeps"
    : >"$out/sweeps/runs"
    for s in single beam column wall notch default tower; do
        for k in remove restart drop arm; do
            # shellcheck disable=SC2046
            gen "$out/sweeps/runs" "$k" $(structure_args "$s") --every 250 --loss 0,0.02,0.1 \
                --sim-args "--arm-motion fixed"
        done
    done
    run sweeps
fi
if want plaza; then
    mkdir -p "$out/plaza"
    : >"$out/plaza/runs"
    for k in remove restart drop arm; do
        "$ccl" campaign gen "$k" --structure programs/structures/plaza.grs --every 250 --loss 0,0.02,0.1 \
            --sim-args "--arm-motion fixed" --sample 400 --gen-seed 1 >>"$out/plaza/runs"
    done
    run plaza
fi
if want planned; then
    mkdir -p "$out/planned"
    : >"$out/planned/runs"
    for k in remove restart drop arm; do
        "$ccl" campaign gen "$k" --every 250 --loss 0,0.02,0.1 --sample 250 --gen-seed 1 >>"$out/planned/runs"
    done
    run planned
fi
if want hall10; then
    mkdir -p "$out/hall10"
    : >"$out/hall10/runs"
    for k in remove restart drop arm; do
        "$ccl" campaign gen "$k" --structure programs/structures/hall10.grs --every 250 --loss 0,0.1 \
            --sim-args "--arm-motion fixed" --sample 25 --gen-seed 1 >>"$out/hall10/runs"
    done
    run hall10
fi
if want random; then
    mkdir -p "$out/random"
    : >"$out/random/runs"
    i=0
    for s in single beam column wall notch default tower plaza; do
        i=$((i + 1))
        # shellcheck disable=SC2046
        gen "$out/random/runs" random $(structure_args "$s") --count 63 --gen-seed "$i"
    done
    run random
fi
if want rules; then
    mkdir -p "$out/rules"
    : >"$out/rules/runs"
    for r in column seed; do
        for k in remove restart; do
            "$ccl" campaign gen "$k" --every 500 --loss 0,0.1 --sim-args "--rules $r" --sample 300 \
                --gen-seed 1 >>"$out/rules/runs"
        done
    done
    run rules
fi
