#!/usr/bin/env bash
# The grid-size table of bench/RESULTS.md: `gridtrace sweep` over the course's grid
# scenes and the benchmark meshes, and three `-grid auto` renders of each,
# printed as one Markdown table.
#
#   bench/sweep-table.sh [REPEAT]      (default 3; run from anywhere)
#
# Each scene renders with the course's shading flags for it (COMMANDS.txt),
# at the course's size; the benchmark meshes at 200x200 with shadows. Times
# are build plus render in milliseconds, the best of REPEAT runs for every
# resolution; `-grid auto` is the best of three renders (whole milliseconds,
# the statistics block's total time).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
shared="${GRIDTRACE_SHARED:-$(cd "$here/.." && pwd)/shared}"
repeat="${1:-3}"
cargo build --release --quiet --manifest-path "$here/Cargo.toml"
bin="$here/target/release/gridtrace"
work=$(mktemp -d "${TMPDIR:-/tmp}/sweep-table.XXXXXX")
trap 'rm -rf "$work"' EXIT

a6="$shared/scenes/assignment6"
m="$shared/scenes/meshes"
scenes=(
    "scene6_04 bunny 200, shadows|$a6/scene6_04_bunny_mesh_200.txt|-size 200 200 -shadows"
    "scene6_05 bunny 1k|$a6/scene6_05_bunny_mesh_1k.txt|-size 200 200 -shadows"
    "scene6_06 bunny 5k|$a6/scene6_06_bunny_mesh_5k.txt|-size 200 200 -shadows"
    "scene6_07 bunny 40k|$a6/scene6_07_bunny_mesh_40k.txt|-size 200 200 -shadows"
    "scene6_11 mirrored floor, 1 bounce|$a6/scene6_11_mirrored_floor.txt|-size 200 200 -shadows -bounces 1 -weight 0.01"
    "scene6_12 faceted gem, 5 bounces|$a6/scene6_12_faceted_gem.txt|-size 200 200 -shadows -shade_back -bounces 5 -weight 0.01"
    "scene6_18 6.837 logo, 400x200, 5 bounces|$a6/scene6_18_6.837_logo.txt|-size 400 200 -shadows -shade_back -bounces 5 -weight 0.01"
    "meshes/bench_stanford-bunny (69k)|$m/bench_stanford-bunny.txt|-size 200 200 -shadows"
    "meshes/bench_dragon (100k)|$m/bench_dragon.txt|-size 200 200 -shadows"
    "meshes/bench_ogre (124k)|$m/bench_ogre.txt|-size 200 200 -shadows"
)

echo "| scene | fastest grid (build + render) | ms | isect/ray | cells/ray | fastest for tracing alone | trace ms | \`-grid auto\` | ms | auto / fastest |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for entry in "${scenes[@]}"; do
    IFS='|' read -r name input flags <<<"$entry"
    # shellcheck disable=SC2086 # flags are words
    if ! "$bin" sweep -input "$input" $flags --from 2 --to 160 --repeat "$repeat" \
        --csv "$work/s.csv" --svg "$work/s.svg" >"$work/sweep.log" 2>&1; then
        cat "$work/sweep.log" >&2
        exit 1
    fi
    : >"$work/auto.txt"
    for _ in 1 2 3; do
        # shellcheck disable=SC2086
        "$bin" -input "$input" $flags -grid auto -stats -output "$work/o.tga" >>"$work/auto.txt" 2>&1
    done
    python3 - "$name" "$work/s.csv" "$work/auto.txt" <<'PY'
import csv, re, sys
name, path, auto = sys.argv[1:]
rows = list(csv.DictReader(open(path)))
f = lambda r, k: float(r[k])
best = min(rows, key=lambda r: f(r, "total_ms"))
trace = min(rows, key=lambda r: f(r, "render_ms"))
dims = lambda r: "%s %sx%sx%s" % (r["shape"], r["nx"], r["ny"], r["nz"])
text = open(auto).read()
times = [int(h) * 3600e3 + int(mi) * 60e3 + float(s) * 1e3
         for h, mi, s in re.findall(r"total time\s+(\d+):(\d+):([\d.]+)", text)]
cells = re.search(r"num grid cells\s+\d+ \((\d+x\d+x\d+)\)", text).group(1)
auto_ms = min(times)
print("| %s | %s | %.1f | %.1f | %.1f | %s | %.1f | %s | %.0f | %.2f |" % (
    name, dims(best), f(best, "total_ms"), f(best, "intersections_per_ray"), f(best, "cells_per_ray"),
    dims(trace), f(trace, "render_ms"), cells, auto_ms, auto_ms / f(best, "total_ms")))
PY
done
