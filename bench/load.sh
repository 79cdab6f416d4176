#!/usr/bin/env bash
# How long a user waits before the first pixel of a big mesh: the
# reference terrain (embree-bench's gen_meshes.py) at 1M and 4M triangles,
# as OBJ and as binary PLY (written by `gridtrace convert`), each rendered
# 512x512 through the BVH. From each render's -stats_json: the time to
# read the mesh (on one and on two threads), its rate in MB/s, and the
# time from the start to the first pixel (read, flatten, build) on two
# threads; from /usr/bin/time, the render's peak resident memory. Each
# time is the median of REPEAT runs (default 5). Prints a Markdown table.
#
# usage: bench/load.sh [REPEAT]    (meshes are made once in $GRIDTRACE_LOAD_DIR,
#                                   default /tmp/gridtrace-load)
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=${1:-5}
shared=${GRIDTRACE_SHARED:-$(cd .. && pwd)/shared}
dir=${GRIDTRACE_LOAD_DIR:-/tmp/gridtrace-load}
cargo build --release >/dev/null 2>&1
bin=$PWD/target/release/gridtrace
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

for scale in 1 4; do
    if [ ! -s "$dir/$scale/terrain.obj" ]; then
        mkdir -p "$dir/$scale"
        python3 "$shared/tools/embree-bench/gen_meshes.py" "$dir/$scale" --scale "$scale" >/dev/null
    fi
    [ -s "$dir/$scale/terrain.ply" ] || "$bin" convert "$dir/$scale/terrain.obj" "$dir/$scale/terrain.ply"
done

median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }
field() { python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

echo "| mesh | triangles | file | MB | read, 1 thread (s) | MB/s | read, 2 threads (s) | MB/s | first pixel, 2 threads (s) | peak memory (MB) |"
echo "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|"
for scale in 1 4; do
    for ext in obj ply; do
        mesh=$dir/$scale/terrain.$ext
        scene=$out/scene.txt
        cat > "$scene" <<SCENE
PerspectiveCamera { center 0 1.3 1.3 direction 0 -0.9 -1 up 0 1 0 angle 50 }
Lights { numLights 1 DirectionalLight { direction -0.5 -1 -0.3 color 1 1 1 } }
Background { color 0.2 0.2 0.2 ambientLight 0.2 0.2 0.2 }
Materials { numMaterials 1 PhongMaterial { diffuseColor 0.7 0.7 0.7 } }
Group { numObjects 1 MaterialIndex 0 TriangleMesh { ${ext}_file $mesh } }
SCENE
        declare -A read first
        read=() first=()
        peak=0
        for threads in 1 2; do
            times=() firsts=()
            for _ in $(seq "$repeat"); do
                /usr/bin/time -f %M -o "$out/rss" "$bin" -input "$scene" -size 512 512 -accel bvh -quiet \
                    -threads "$threads" -output "$out/t.png" -stats_json "$out/s.json"
                times+=("$(field "$out/s.json" 'r["seconds"]["parse"]')")
                firsts+=("$(field "$out/s.json" 'r["seconds"]["first_pixel"]')")
                [ "$threads" = 2 ] && peak=$(( $(cat "$out/rss") > peak ? $(cat "$out/rss") : peak ))
            done
            read[$threads]=$(printf '%s\n' "${times[@]}" | median)
            first[$threads]=$(printf '%s\n' "${firsts[@]}" | median)
        done
        tris=$(grep -m1 -o 'triangles [0-9]*' "$dir/$scale/terrain.obj" | cut -d' ' -f2)
        bytes=$(stat -c %s "$mesh")
        awk -v m="terrain x$scale" -v t="$tris" -v e="$ext" -v b="$bytes" -v r1="${read[1]}" -v r2="${read[2]}" \
            -v f="${first[2]}" -v p="$peak" 'BEGIN {
            fmt = (e == "obj") ? "OBJ" : "binary PLY"
            printf "| %s | %\047d | %s | %.0f | %.3f | %.0f | %.3f | %.0f | %.2f | %.0f |\n",
                m, t, fmt, b / 1e6, r1, b / 1e6 / r1, r2, b / 1e6 / r2, f, p / 1024
        }'
    done
done
cpu() { grep -m1 "^$1" /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'; }
echo
echo "CPU: $(cpu 'model name'), family $(cpu 'cpu family') model $(cpu 'model'), $(nproc) cores; median of $repeat runs."
