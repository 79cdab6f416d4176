#!/usr/bin/env bash
# Our tracers against Intel Embree 3 on the same machine, the same meshes and
# the very same rays, in one invocation.
#
#   [ROUNDS=2] bench/vs-embree.sh [REPEAT] [SCALE]
#
# Builds embree_bench (../shared/tools/embree-bench; installs libembree-dev if
# missing), writes the synthetic meshes with its gen_meshes.py into a
# temporary folder (SCALE multiplies their triangle counts; 1 = the reference
# 1M-triangle meshes), writes the primary and bounce ray files of the four
# reference cameras at 1024x1024 with Embree's hits, traces them with
# gridtrace's grid (--grid auto) and BVH, and prints one Markdown table.
# Per-core rates are rays per CPU-second of the tracing threads after a
# warm-up. A shared virtual machine slows a process down by up to 2x at random
# moments (other tenants), never speeds it up, so the figures are the best
# pass of REPEAT, over ROUNDS rounds of the whole suite (both tracers
# interleaved); medians are printed beside them. Embree's figure is
# rtcIntersect1 (mode 1, its default HIGH-quality build), its build figure
# MEDIUM on one thread. The "bvh pairs" rows trace two consecutive rays per
# call (`bench --pairs`, as the renderer traces eye rays); beside them,
# Embree's packets of four (rtcIntersect4) for a like-for-like figure.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
shared=${GRIDTRACE_SHARED:-$(cd "$here/.." && pwd)/shared}
rep=${1:-5}
scale=${2:-1}
work=$(mktemp -d "${TMPDIR:-/tmp}/vs-embree.XXXXXX")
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
    "$eb" --obj "$work/$name.obj" --size 1024x1024 "$@" --quality high,medium --modes 1,4 --incoherent \
        --repeat "$rep" --write-rays "$work/$name" >> "$log"
    local accels=("--grid auto" "--accel nested --grid auto" "--accel bvh" "--accel bvh --pairs")
    # The uniform grid puts the stadium's whole blob into a handful of cells
    # (hundreds of thousands of tests per ray that hits it: minutes per
    # pass). It is the case nested grids are for; skipped unless asked.
    if [ "$name" = stadium ] && [ -z "${WITH_STADIUM_GRID:-}" ]; then
        accels=("--accel nested --grid auto" "--accel bvh" "--accel bvh --pairs")
        echo "# skipped: uniform grid on stadium" >> "$log"
    fi
    for rays in primary bounce; do
        for accel in "${accels[@]}"; do
            echo "# ours scene=$name" >> "$log"
            # shellcheck disable=SC2086
            "$gt" bench --obj "$work/$name.obj" --rays "$work/$name-$rays.rays" $accel --repeat "$rep" >> "$log"
        done
    done
}
for _ in $(seq "${ROUNDS:-2}"); do
    reference_cameras run
done

python3 - "$log" <<'PY'
import sys, math
embree, embree_med, embree4, builds, scene = {}, {}, {}, {}, None
ours, order = {}, []
def kv(line):
    return dict(w.split("=", 1) for w in line.split()[1:] if "=" in w)
def keep_max(d, k, v):
    d[k] = max(d.get(k, v), v)
for line in open(sys.argv[1]):
    line = line.strip()
    if line.startswith("# scene=") or line.startswith("# ours scene="):
        scene = line.split("=", 1)[1]
    elif line.startswith("build quality="):
        d = kv(line)
        if d["quality"] == "medium" and d["threads"] == "1":
            builds[scene] = min(builds.get(scene, 1e30), float(d["wall_ms_best"]))
    elif line.startswith("trace quality="):
        d = kv(line)
        if d["query"] == "closest" and d["threads"] == "1" and d["mode"] == "1":
            keep_max(embree, (scene, d["rays"]), float(d["mrays_per_core_cpu_best"]))
            keep_max(embree_med, (scene, d["rays"]), float(d["mrays_per_core_cpu_median"]))
        if d["query"] == "closest" and d["threads"] == "1" and d["mode"] == "4":
            keep_max(embree4, (scene, d["rays"]), float(d["mrays_per_core_cpu_best"]))
    elif line.startswith("build accel="):
        cur_build = kv(line)
    elif line.startswith("trace accel="):
        d = kv(line)
        accel = d["accel"] + (" pairs" if d.get("pairs") == "yes" else "")
        key = (scene, d["rays"], accel)
        if key not in ours:
            order.append(key)
            ours[key] = {"build_ms": 1e30, "best": 0.0, "median": 0.0, "wall2": 0.0, "wall1": 0.0}
        e = ours[key]
        e["build_ms"] = min(e["build_ms"], float(cur_build["wall_ms_best"]))
        e["bytes"] = cur_build["bytes_per_triangle"]
        if d["threads"] == "1":
            e["best"] = max(e["best"], float(d["mrays_per_core_cpu_best"]))
            e["median"] = max(e["median"], float(d["mrays_per_core_cpu_median"]))
            e["wall1"] = max(e["wall1"], float(d["mrays_wall_median"]))
            e["mismatches"] = d["mismatches"]
        else:
            e["wall2"] = max(e["wall2"], float(d["mrays_wall_median"]))
print("| mesh | rays | accel | ours Mrays/s/core | Embree rtcIntersect1 Mrays/s/core | ratio | ratio of medians | 2 threads / 1 (wall) | build ms ours | Embree MEDIUM 1T ms | bytes/tri | mismatches | Embree rtcIntersect4 | ratio to 4 |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
ratios = {}
for key in order:
    scene, rays, accel = key
    e = ours[key]
    emb = embree.get((scene, rays), float("nan"))
    ratio = e["best"] / emb
    ratio_med = e["median"] / embree_med.get((scene, rays), float("nan"))
    ratios.setdefault((accel, rays), []).append((scene, ratio))
    speed2 = e["wall2"] / e["wall1"] if e["wall1"] else float("nan")
    # Two rays per call against Embree's packets of four (rtcIntersect4).
    if accel.endswith(" pairs") and (scene, rays) in embree4:
        e4, r4 = f"{embree4[(scene, rays)]:.2f}", f"{e['best'] / embree4[(scene, rays)]:.2f}"
    else:
        e4, r4 = "", ""
    print(f"| {scene} | {rays} | {accel} | {e['best']:.2f} | {emb:.2f} | {ratio:.2f} | {ratio_med:.2f} | {speed2:.2f} | {e['build_ms']:.1f} | {builds.get(scene, float('nan')):.1f} | {float(e['bytes']):.1f} | {e['mismatches']} | {e4} | {r4} |")
print()
for (accel, rays), lst in sorted(ratios.items()):
    gm3 = [r for s, r in lst if s in ("bunny", "sphere", "terrain")]
    g = math.exp(sum(map(math.log, gm3)) / len(gm3)) if gm3 else float("nan")
    print(f"- {accel} {rays}: geometric mean ratio over bunny, sphere, terrain = {g:.2f}; " + ", ".join(f"{s} {r:.2f}" for s, r in lst))
PY
