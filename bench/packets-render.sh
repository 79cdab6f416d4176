#!/usr/bin/env bash
# Whole renders with eye rays (and shadow rays toward point and directional
# lights) in packets, against the same renders with -no_packets, from the
# start of the process to the written image: the course's scene6_07
# command as the course gives it (a 40x40x33 grid) and with the BVH at
# 200x200 and 1024x1024, the bunny at 512x512 with 16 jittered samples and
# shadows, the bunny under a rectangle light (bench/scenes, 16 random
# samples) and the bundled demo (thin lens, area light, bounces). Each
# figure is the median over REPEAT runs (default 5) of the process's CPU
# seconds (user + system, both threads), the two forms interleaved; the
# pictures of each pair are compared byte for byte. Prints a Markdown table.
#
# usage: bench/packets-render.sh [REPEAT]   (reads ../shared)
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=${1:-5}
shared=${GRIDTRACE_SHARED:-$(cd .. && pwd)/shared}
cargo build --release >/dev/null 2>&1
bin=$PWD/target/release/gridtrace
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
a6="$shared/scenes/assignment6"
bunny="$a6/scene6_07_bunny_mesh_40k.txt"
quad="$PWD/bench/scenes/bunny_quad_light.txt"

median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
cpu() { # command... -> CPU seconds of the process
    /usr/bin/time -f "%U %S" "$@" 2>&1 >/dev/null | tail -1 | awk '{ print $1 + $2 }'
}

echo "| render | packets (CPU s) | one ray at a time (CPU s) | speed-up | same bytes |"
echo "|---|---:|---:|---:|---|"
row() { # label, command... (without -output)
    local label=$1
    shift
    local on=() off=()
    for _ in $(seq "$repeat"); do
        on+=("$(cd "$a6" && cpu "$@" -output "$out/on.tga")")
        off+=("$(cd "$a6" && cpu "$@" -output "$out/off.tga" -no_packets)")
    done
    local a b same=no
    a=$(printf '%s\n' "${on[@]}" | median)
    b=$(printf '%s\n' "${off[@]}" | median)
    cmp -s "$out/on.tga" "$out/off.tga" && same=yes
    echo "| $label | $a | $b | $(python3 -c "print(f'{$b / $a:.2f}')") | $same |"
}
row "scene6_07, the course's command (-grid 40 40 33, 200x200, -shadows)" \
    "$bin" -input "$bunny" -size 200 200 -grid 40 40 33 -shadows
row "scene6_07 with -accel bvh, 200x200, -shadows" "$bin" -input "$bunny" -size 200 200 -accel bvh -shadows
row "scene6_07 with -accel bvh, 1024x1024, -shadows" "$bin" -input "$bunny" -size 1024 1024 -accel bvh -shadows
row "scene6_07 with -accel bvh, 512x512, 16 jittered samples, -shadows" \
    "$bin" -input "$bunny" -size 512 512 -accel bvh -shadows -jittered_samples 16
row "bunny under a QuadLight, 512x512, 16 random samples" \
    "$bin" -input "$quad" -size 512 512 -random_samples 16 -accel bvh
row "the demo (512x384, 16 Sobol' samples, thin lens)" "$bin" demo
