#!/usr/bin/env bash
# Coherent rays in packets against Embree's packets, on the same meshes and
# the very same rays, in one invocation.
#
#   [ROUNDS=3] bench/packets.sh [REPEAT] [SCALE]
#
# The reference primary rays of bench/vs-embree.sh (1024x1024, written by
# embree_bench in 8x8 tiles of 4x4 pixel blocks, so runs of 4, 8 and 16
# rays are 2x2, 4x2 and 4x4 pixel packets) traced on one thread by
# embree_bench's rtcIntersect1/4/8/16 with the coherent flag, and by
# `gridtrace bench --accel bvh` one ray at a time and with `--packet 4`,
# `8` and `16`. The rates are rays per CPU-second of the tracing thread;
# a shared virtual machine slows a process down at random, never speeds it
# up, so each figure is the best pass of REPEAT over ROUNDS rounds, both
# tracers interleaved. Prints one Markdown table.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
shared=${GRIDTRACE_SHARED:-$(cd "$here/.." && pwd)/shared}
rep=${1:-5}
scale=${2:-1}
work=$(mktemp -d "${TMPDIR:-/tmp}/packets.XXXXXX")
trap 'rm -rf "$work"' EXIT

# shellcheck source=bench/reference.sh
source "$here/bench/reference.sh"
cargo build --release --quiet --manifest-path "$here/Cargo.toml"
gt="$here/target/release/gridtrace"

log="$work/log"
: > "$log"
run() { # name, camera args...
    local name=$1; shift
    echo "# scene=$name" >> "$log"
    local rays=()
    [ -e "$work/$name-primary.rays" ] || rays=(--write-rays "$work/$name")
    "$eb" --obj "$work/$name.obj" --size 1024x1024 "$@" --quality high --modes 1,4,8,16 --coherent-flag \
        --threads 1 --repeat "$rep" "${rays[@]}" >> "$log"
    for packet in 1 4 8 16; do
        local flag=()
        [ "$packet" = 1 ] || flag=(--packet "$packet")
        "$gt" bench --obj "$work/$name.obj" --rays "$work/$name-primary.rays" --accel bvh --threads 1 \
            --repeat "$rep" "${flag[@]}" >> "$log"
    done
}
for _ in $(seq "${ROUNDS:-3}"); do
    reference_cameras run
done

python3 - "$log" <<'PY'
import sys
embree, ours, mism, scene = {}, {}, {}, None
def kv(line):
    return dict(w.split("=", 1) for w in line.split()[1:] if "=" in w)
for line in open(sys.argv[1]):
    line = line.strip()
    if line.startswith("# scene="):
        scene = line.split("=", 1)[1]
    elif line.startswith("trace quality="):
        d = kv(line)
        # `mode=16c`: rtcIntersect16 with the coherent flag.
        if d["query"] == "closest" and d["rays"] == "primary" and d["mode"] in ("1c", "4c", "8c", "16c"):
            k = (scene, int(d["mode"][:-1]))
            embree[k] = max(embree.get(k, 0.0), float(d["mrays_per_core_cpu_best"]))
    elif line.startswith("trace accel="):
        d = kv(line)
        k = (scene, int(d.get("packet", "1")))
        ours[k] = max(ours.get(k, 0.0), float(d["mrays_per_core_cpu_best"]))
        mism[k] = d["mismatches"]
print("| mesh | rays per packet | gridtrace Mrays/s/core | Embree Mrays/s/core (rtcIntersect1/4/8/16) | ratio | gridtrace over its single rays | ratio to Embree's 16 | mismatches |")
print("|---|---:|---:|---:|---:|---:|---:|---:|")
for s in ("bunny", "sphere", "terrain", "stadium"):
    for p in (1, 4, 8, 16):
        o, e = ours.get((s, p), float("nan")), embree.get((s, p), float("nan"))
        one, e16 = ours.get((s, 1), float("nan")), embree.get((s, 16), float("nan"))
        print(f"| {s} | {p} | {o:.2f} | {e:.2f} | {o / e:.2f} | {o / one:.2f} | {o / e16:.2f} | {mism.get((s, p), '')} |")
PY
