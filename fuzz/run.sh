#!/usr/bin/env bash
# Fuzzes gridtrace with libFuzzer (through libfuzzer-sys, no cargo-fuzz
# needed) on the stable toolchain: RUSTC_BOOTSTRAP=1 lets it take the
# coverage and AddressSanitizer flags cargo-fuzz would pass.
#
# usage: fuzz/run.sh TARGET SECONDS [JOBS]     TARGET: scene, mesh or render
#
# Seeds come from the course scenes and meshes in ../shared (copied into
# fuzz/seeds/, not committed); what the fuzzer finds goes to
# fuzz/found/TARGET, and the run ends by merging both into the committed,
# minimised corpus fuzz/corpus/TARGET. A crash is written to
# fuzz/artifacts/TARGET/ and stops the run.
set -euo pipefail
cd "$(dirname "$0")"
target=$1
seconds=$2
jobs=${3:-1}
shared=${GRIDTRACE_SHARED:-$(cd ../.. && pwd)/shared}
triple=$(rustc -vV | sed -n 's/^host: //p')

export RUSTC_BOOTSTRAP=1
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Zsanitizer=address -Cdebug-assertions"
cargo build --release --target "$triple" --bin "$target" >&2
bin=target/$triple/release/$target

seeds=seeds/$target
mkdir -p "$seeds" "found/$target" "corpus/$target" "artifacts/$target"
case $target in
    scene | render)
        find "$shared/scenes" -name '*.txt' -size -8k ! -name COMMANDS.txt -exec cp {} "$seeds/" \;
        ;;
    mesh)
        find "$shared/scenes" -name '*.obj' -size -64k -exec cp {} "$seeds/" \;
        ;;
esac

parallel=()
if [ "$jobs" -gt 1 ]; then parallel=(-fork="$jobs"); fi
"$bin" -max_total_time="$seconds" -max_len=65536 -timeout=10 -rss_limit_mb=2048 "${parallel[@]}" \
    -artifact_prefix="artifacts/$target/" \
    -print_final_stats=1 "found/$target" "corpus/$target" "$seeds" 2>&1 | tee "fuzz-$target.log" | tail -20
# Keep only what adds coverage, and none of the course's own files: the
# minimised merge replaces the corpus.
rm -rf "merged/$target"
mkdir -p "merged/$target"
"$bin" -merge=1 "merged/$target" "corpus/$target" "found/$target" "$seeds" 2>/dev/null >/dev/null
rm -rf "corpus/$target"
mkdir -p "corpus/$target"
for f in "merged/$target"/*; do
    if ! cmp -s "$f" <(cat /dev/null) && ! find "$seeds" -type f -exec cmp -s "$f" {} \; -print -quit | grep -q .; then
        cp "$f" "corpus/$target/"
    fi
done
rm -rf "merged/$target"
echo "corpus/$target: $(ls "corpus/$target" | wc -l) inputs" >&2
