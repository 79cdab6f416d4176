#!/usr/bin/env bash
# Samples per second of whole renders with distribution effects: the
# bundled demo (area light, glossy sphere, thin lens; 512x384, 16 Sobol'
# samples per pixel) and the course's 40k bunny on a floor under one
# QuadLight (512x512, 16 samples per pixel, direct light only), on one and
# on two threads. Prints a Markdown table; each figure is the median of
# REPEAT runs (default 5) of the render's own "total time" (build + trace).
#
# usage: bench/samples.sh [REPEAT]    (from the repository; reads ../shared)
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=${1:-5}
shared=${GRIDTRACE_SHARED:-$(cd .. && pwd)/shared}
cargo build --release >/dev/null 2>&1
bin=$PWD/target/release/gridtrace
scene=$PWD/bench/scenes/bunny_quad_light.txt
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

seconds() { # the stats block's total time, in seconds
    awk '/total time/ { split($3, t, ":"); print t[1] * 3600 + t[2] * 60 + t[3] }'
}
median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }

run() { # name threads pixels spp command...
    local name=$1 threads=$2 pixels=$3 spp=$4
    shift 4
    local times=()
    for _ in $(seq "$repeat"); do
        times+=("$("$@" -threads "$threads" 2>/dev/null | seconds)")
    done
    local t
    t=$(printf '%s\n' "${times[@]}" | median)
    awk -v n="$name" -v th="$threads" -v p="$pixels" -v s="$spp" -v t="$t" 'BEGIN {
        rate = p * s / t / 1e6
        printf "| %s | %d | %.2f | %.2f | %.2f |\n", n, th, t, rate, rate / th
    }'
}

cpu() { grep -m1 "^$1" /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'; }
echo "CPU: $(cpu 'model name'), family $(cpu 'cpu family') model $(cpu 'model'), $(nproc) cores"
echo
echo "| render | threads | seconds | Msamples/s | Msamples/s per core |"
echo "|---|---|---|---|---|"
for threads in 1 2; do
    run "demo, 512x384, 16 spp" "$threads" $((512 * 384)) 16 \
        "$bin" demo -output "$out/demo.png"
    run "bunny 40k under a QuadLight, 512x512, 16 spp" "$threads" $((512 * 512)) 16 \
        bash -c 'cd "$0/scenes/assignment6" && "$1" -input "$2" -size 512 512 -output "$3/bunny.png" \
            -sobol_samples 16 -accel bvh "${@:4}"' "$shared" "$bin" "$scene" "$out"
done
