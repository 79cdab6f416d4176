#!/usr/bin/env bash
# The octree against the other structures on the four reference meshes:
# build time, bytes per triangle, tests and cells per ray and per-core
# rate, on the primary and bounce rays of the reference cameras.
#
#   bench/octree.sh [REPEAT] [SCALE]
#
# Writes the meshes and rays with embree_bench as vs-embree.sh does, then
# runs `gridtrace bench --threads 1` for the auto grid, the nested grid,
# the octree and the BVH, and prints one Markdown table (rates: the best
# of REPEAT passes, per CPU-second of the tracing thread).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
shared=${GRIDTRACE_SHARED:-$(cd "$here/.." && pwd)/shared}
rep=${1:-3}
scale=${2:-1}
work=$(mktemp -d "${TMPDIR:-/tmp}/octree.XXXXXX")
trap 'rm -rf "$work"' EXIT

# shellcheck source=bench/reference.sh
source "$here/bench/reference.sh"
cargo build --release --quiet --manifest-path "$here/Cargo.toml"
gt="$here/target/release/gridtrace"

rays() { # name, camera args...
    local name=$1; shift
    "$eb" --obj "$work/$name.obj" --size 1024x1024 "$@" --quality high --modes 1 --incoherent \
        --repeat 1 --threads 1 --write-rays "$work/$name" >/dev/null
}
reference_cameras rays

field() { tr ' ' '\n' | sed -n "s/^$1=//p" | head -1; }
echo "| mesh | rays | structure | build ms | bytes/tri | tests/ray | cells/ray | Mrays/s/core |"
echo "|---|---|---|---|---|---|---|---|"
for name in bunny sphere terrain stadium; do
    for set in primary bounce; do
        for accel in "--grid auto" "--accel nested --grid auto" "--accel octree" "--accel bvh"; do
            # The uniform grid is no structure for the stadium's blob.
            [ "$name" = stadium ] && [ "$accel" = "--grid auto" ] && continue
            # shellcheck disable=SC2086
            out=$("$gt" bench --obj "$work/$name.obj" --rays "$work/$name-$set.rays" $accel \
                --threads 1 --repeat "$rep")
            build=$(grep '^build accel' <<<"$out")
            trace=$(grep '^trace' <<<"$out" | head -1)
            printf '| %s | %s | %s | %s | %s | %s | %s | %s |\n' "$name" "$set" \
                "$(field accel <<<"$build")" "$(field wall_ms_best <<<"$build")" \
                "$(field bytes_per_triangle <<<"$build")" "$(field isect_per_ray <<<"$trace")" \
                "$(field cells_per_ray <<<"$trace")" "$(field mrays_per_core_cpu_best <<<"$trace")"
        done
    done
done
