#!/usr/bin/env bash
# Renders the README's gallery into this folder with the release binary.
set -euo pipefail
cd "$(dirname "$0")"
root=$(cd ../.. && pwd)
cargo build --release --manifest-path "$root/Cargo.toml" >/dev/null
gridtrace() { "$root/target/release/gridtrace" "$@"; }
gridtrace -input soft_shadows.txt -size 320 240 -output soft_shadows.png -sobol_samples 16 -light_samples 4 -quiet
gridtrace -input glossy.txt -size 320 240 -output glossy.png -sobol_samples 64 -bounces 2 -quiet
gridtrace -input depth_of_field.txt -size 320 240 -output depth_of_field.png -sobol_samples 64 -quiet
gridtrace demo -output demo.png -quiet
gridtrace converge -input soft_shadows.txt -size 160 120 --spp 1,4,16,64,256 --reference-spp 4096 \
    --csv converge.csv --svg converge.svg
bunny=${GRIDTRACE_SHARED:-$root/../shared}/scenes/assignment6/scene6_07_bunny_mesh_40k.txt
gridtrace -input "$bunny" -size 300 300 -grid 20 20 20 -cost_image cost_grid.png -quiet
gridtrace -input "$bunny" -size 300 300 -accel bvh -cost_image cost_bvh.png -quiet
