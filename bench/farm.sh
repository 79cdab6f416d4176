#!/usr/bin/env bash
# One large render whole against the same frame as 4 tiles run by
# openjd-cli through jobs/gridtrace-tiles.yaml (tasks one after another on
# one machine, each on every core), and the merge's own time and
# peak memory: the 40k bunny on a floor under a QuadLight, 2048x2048,
# 16 jittered samples per pixel with a Gaussian filter, BVH.
#
# usage: bench/farm.sh [SIZE] [SPP]    (needs openjd: pip install openjd-cli,
#                                       or GRIDTRACE_OPENJD=path)
set -euo pipefail
cd "$(dirname "$0")/.."
size=${1:-2048}
spp=${2:-16}
shared=${GRIDTRACE_SHARED:-$(cd .. && pwd)/shared}
openjd=${GRIDTRACE_OPENJD:-openjd}
cargo build --release >/dev/null 2>&1
bin=$PWD/target/release/gridtrace
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cp bench/scenes/bunny_quad_light.txt "$shared/scenes/assignment6/bunny_40k.obj" "$out/"
flags="-jittered_samples $spp -gaussian_filter 0.5 -accel bvh"
now() { date +%s.%N; }
t0=$(now)
# shellcheck disable=SC2086
"$bin" -input "$out/bunny_quad_light.txt" -size "$size" "$size" $flags -output "$out/whole.png" -quiet
t1=$(now)
"$openjd" run jobs/gridtrace-tiles.yaml --step Tiles -p Scene="$out/bunny_quad_light.txt" \
    -p Output="$out/frame.png" -p Tiles=4 -p Width="$size" -p Height="$size" -p Flags="$flags" \
    -p Gridtrace="$bin" >/dev/null
t2=$(now)
/usr/bin/time -f "%e %M" -o "$out/merge.time" "$bin" merge -output "$out/frame.png" -quiet \
    "$out"/frame.png.tile{0,1,2,3}.png
cmp -s "$out/whole.png" "$out/frame.png" && same=yes || same=NO
read -r merge_s merge_kb < "$out/merge.time"
cpu() { grep -m1 "^$1" /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'; }
echo "| render | seconds |"
echo "|---|---:|"
awk -v a="$t0" -v b="$t1" -v c="$t2" -v s="$size" -v n="$spp" 'BEGIN {
    printf "| whole, %dx%d, %d spp | %.1f |\n", s, s, n, b - a
    printf "| 4 tiles through openjd run (one after another) | %.1f |\n", c - b
}'
echo "| merge | $merge_s (peak $((merge_kb / 1024)) MB) |"
echo
echo "Merged frame byte-identical to the whole render: $same."
echo "CPU: $(cpu 'model name'), family $(cpu 'cpu family') model $(cpu 'model'), $(nproc) cores."
