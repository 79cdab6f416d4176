#!/usr/bin/env bash
# The reference terrain at ten times its size (about 10 million triangles,
# embree-bench's gen_meshes.py at scale 10): the BVH's build on one and on
# two threads, its bytes per triangle, the peak memory of the whole run,
# and its primary and bounce ray rates (the reference terrain camera of
# bench/vs-embree.sh), beside Embree's MEDIUM and HIGH
# builds of the same mesh and its rtcIntersect1 rates on the same rays.
#
# usage: bench/terrain10m.sh [REPEAT]   (the mesh and its rays are made once
#                                        in $GRIDTRACE_BIG_DIR, default
#                                        /tmp/gridtrace-big)
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=${1:-2}
shared=${GRIDTRACE_SHARED:-$(cd .. && pwd)/shared}
tool="$shared/tools/embree-bench"
dir=${GRIDTRACE_BIG_DIR:-/tmp/gridtrace-big}
mkdir -p "$dir"
if ! [ -e /usr/include/embree3/rtcore.h ]; then
    apt-get update -qq && apt-get install -y -qq libembree-dev >/dev/null
fi
[ -x "$dir/eb/embree_bench" ] || EMBREE_BENCH_DIR="$dir/eb" "$tool/build.sh" >&2
if [ ! -s "$dir/terrain.obj" ]; then
    python3 "$tool/gen_meshes.py" "$dir/gen" --scale 10 >&2
    mv "$dir/gen/terrain.obj" "$dir/terrain.obj"
    rm -rf "$dir/gen"
fi
cargo build --release --quiet
echo "## Embree"
/usr/bin/time -f "peak_rss_kb=%M" "$dir/eb/embree_bench" --obj "$dir/terrain.obj" --size 1024x1024 --pos 0,1.3,1.3 --dir 0,-0.9,-1 --fov 50 \
    --quality medium,high --modes 1 --incoherent --repeat "$repeat" --write-rays "$dir/terrain" 2>&1 |
    grep -E 'build|trace|peak_rss' || true
echo "## gridtrace"
for rays in primary bounce; do
    /usr/bin/time -f "peak_rss_kb=%M" target/release/gridtrace bench --obj "$dir/terrain.obj" \
        --rays "$dir/terrain-$rays.rays" --accel bvh --repeat "$repeat" 2>&1
done
