#!/usr/bin/env bash
# Whole renders against Mitsuba 3: the course's 40k bunny on a floor under
# one rectangle light, direct lighting only (one eye ray and one light
# sample with its shadow ray per sample: Mitsuba's `direct` integrator with
# emitter_samples 1 and bsdf_samples 0; gridtrace's QuadLight with one
# light sample and no reflection), at 512x512 and 16 and 64 samples per
# pixel, on one and two threads, both renderers in one invocation.
#
#   bench/vs-mitsuba.sh [REPEAT]     (default 3; the best run is kept)
#
# Installs the Python package `mitsuba` (with numpy) into a virtual
# environment under target/ if it is missing, and runs its scalar_rgb
# variant (and llvm_ad_rgb where Debian's llvm-19 is installed: it needs
# DRJIT_LIBLLVM_PATH). Each figure is the wall time from the scene file to
# the finished image: parsing, the mesh, the build and the render (for
# Mitsuba, load_file plus render; its JIT variant compiles its kernels in
# the first render, so it is timed after one warm-up render).
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=${1:-3}
shared=${GRIDTRACE_SHARED:-$(cd .. && pwd)/shared}
venv=$PWD/target/mitsuba-venv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet mitsuba numpy
fi
cargo build --release --quiet
bin=$PWD/target/release/gridtrace
scene=$PWD/bench/scenes/bunny_quad_light.txt
xml=$PWD/bench/scenes/bunny_quad_light.xml
mesh=$shared/scenes/assignment6/bunny_40k.obj
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
variants=(scalar_rgb)
if [ -e /usr/lib/llvm-19/lib/libLLVM.so ]; then
    export DRJIT_LIBLLVM_PATH=/usr/lib/llvm-19/lib/libLLVM.so
    variants+=(llvm_ad_rgb)
fi

cat > "$out/mitsuba_time.py" <<'PY'
import sys, time
import drjit as dr
import mitsuba as mi
variant, xml, mesh, spp, threads, repeat = sys.argv[1:7]
mi.set_variant(variant)
dr.set_thread_count(int(threads))
def once():
    t = time.perf_counter()
    scene = mi.load_file(xml, mesh=mesh, spp=int(spp), size=512)
    image = mi.render(scene)
    # The JIT variant launches kernels asynchronously: wait for the pixels.
    dr.eval(image)
    dr.sync_thread()
    image.numpy()
    return time.perf_counter() - t
if variant.startswith("llvm"):
    once()  # compiles the kernels
print(min(once() for _ in range(int(repeat))))
PY

ours() { # spp threads
    local best=
    for _ in $(seq "$repeat"); do
        local t0 t1
        t0=$(date +%s.%N)
        (cd "$shared/scenes/assignment6" && "$bin" -input "$scene" -size 512 512 -output "$out/ours.png" \
            -random_samples "$1" -light_samples 1 -bounces 0 -accel bvh -threads "$2" -quiet)
        t1=$(date +%s.%N)
        best=$(awk -v a="$t0" -v b="$t1" -v c="${best:-1e30}" 'BEGIN { t = b - a; print (t < c ? t : c) }')
    done
    echo "$best"
}

cpu() { grep -m1 "^$1" /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'; }
echo "CPU: $(cpu 'model name'), family $(cpu 'cpu family') model $(cpu 'model'), $(nproc) cores"
echo
echo "| renderer | spp | threads | seconds | Msamples/s | gridtrace faster by |"
echo "|---|---|---|---|---|---|"
for spp in 16 64; do
    for threads in 1 2; do
        ours_t=$(ours "$spp" "$threads")
        rate() { awk -v t="$1" -v s="$spp" 'BEGIN { printf "%.2f", 512 * 512 * s / t / 1e6 }'; }
        echo "| gridtrace | $spp | $threads | $(printf '%.2f' "$ours_t") | $(rate "$ours_t") | |"
        for v in "${variants[@]}"; do
            t=$("$venv/bin/python" "$out/mitsuba_time.py" "$v" "$xml" "$mesh" "$spp" "$threads" "$repeat")
            ratio=$(awk -v a="$t" -v b="$ours_t" 'BEGIN { printf "%.2fx", a / b }')
            echo "| Mitsuba 3 $v | $spp | $threads | $(printf '%.2f' "$t") | $(rate "$t") | $ratio |"
        done
    done
done
