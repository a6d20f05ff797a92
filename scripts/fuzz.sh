#!/usr/bin/env bash
# Runs one cargo-fuzz target for a given time (docs/reliability.md):
#   scripts/fuzz.sh TARGET SECONDS [libFuzzer options...]
#   scripts/fuzz.sh all SECONDS      every target in turn, SECONDS each
# Builds on the stable toolchain (`--sanitizer none`). The corpus of each target is
# fuzz/corpus/TARGET, seeded from the repository's .ccl, .grs, map and trace files on first use;
# crashes land in fuzz/artifacts/TARGET. Needs `cargo install cargo-fuzz`.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:?usage: scripts/fuzz.sh TARGET|all SECONDS [libFuzzer options]}
seconds=${2:?usage: scripts/fuzz.sh TARGET|all SECONDS [libFuzzer options]}
shift 2
targets=(parse check run fmt grs map specs candump cannelloni_datagram cannelloni_tcp lsp_frame)
if [ "$target" = all ]; then
    for t in "${targets[@]}"; do "$0" "$t" "$seconds" "$@"; done
    exit 0
fi

seed() {
    local dir=fuzz/corpus/$1
    [ -d "$dir" ] && [ -n "$(ls -A "$dir")" ] && return 0
    mkdir -p "$dir"
    local n=0
    case $1 in
        parse|check|run|fmt)
            while IFS= read -r f; do cp "$f" "$dir/seed-$((n++))"; done \
                < <(git ls-files '*.ccl') ;;
        grs) while IFS= read -r f; do cp "$f" "$dir/seed-$((n++))"; done < <(git ls-files '*.grs') ;;
        map) while IFS= read -r f; do cp "$f" "$dir/seed-$((n++))"; done < <(git ls-files '*.map')
             printf '3x3' > "$dir/seed-dims" ;;
        specs) printf 'remove:3000:0,1:3\ndrop:10:1,1:A\narm:10:0,0:B:50\nframe-loss:0.02\nrestart:5:1,1\n1,1:arm=socketcan://can0,inputs=phidget:123\n' > "$dir/seed-0" ;;
        candump) git ls-files 'fuzz/seeds/*.log' | while IFS= read -r f; do cp "$f" "$dir/"; done
                 printf '(0.000100) backbone 123#DEADBEEF\n(1.5) can0 12345678#R4\n7FF#R\n' > "$dir/seed-0" ;;
        cannelloni_datagram) printf '\x02\x00\x07\x00\x01\x00\x00\x01\x23\x02\xde\xad' > "$dir/seed-0" ;;
        cannelloni_tcp) printf '\x03CANNELLONIv1\x80\x1a\xbc\xde\x02\x01\x02\x40\x00\x07\xff\x04' > "$dir/seed-0" ;;
        lsp_frame) printf 'Content-Length: 52\r\n\r\n{"jsonrpc":"2.0","method":"initialized","params":{}}' > "$dir/seed-0" ;;
    esac
}

seed "$target"
mkdir -p "fuzz/artifacts/$target"
# -max_len 64 KiB: big enough for the repository's programs, small enough to stay fast.
exec nice -n 19 cargo fuzz run --sanitizer none --fuzz-dir fuzz "$target" "fuzz/corpus/$target" -- \
    -max_total_time="$seconds" -max_len=65536 -timeout=10 -rss_limit_mb=4096 \
    -artifact_prefix="fuzz/artifacts/$target/" -print_final_stats=1 "$@"
