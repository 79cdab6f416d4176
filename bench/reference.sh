# Sourced by the scripts that trace the reference meshes (vs-embree.sh,
# packets.sh, octree.sh, compare.sh), with `shared`, `work` and `scale`
# set: installs libembree-dev if it is missing, builds embree_bench into
# $work/eb (as `$eb`), writes the synthetic meshes of gen_meshes.py at
# SCALE beside the Stanford bunny into $work, and defines
# `reference_cameras FN`, which calls `FN NAME CAMERA-FLAGS...` for each
# mesh with its reference camera.
tool="$shared/tools/embree-bench"
if ! [ -e /usr/include/embree3/rtcore.h ]; then
    apt-get update -qq && apt-get install -y -qq libembree-dev >/dev/null
fi
EMBREE_BENCH_DIR="$work/eb" "$tool/build.sh" >&2
eb="$work/eb/embree_bench"
python3 "$tool/gen_meshes.py" "$work" --scale "$scale" >&2
ln -s "$shared/scenes/meshes/stanford-bunny.obj" "$work/bunny.obj"

reference_cameras() { # FN
    "$1" bunny   --pos -0.0168,0.11,0.25 --dir 0,0,-1    --fov 45
    "$1" sphere  --pos 0,0,3             --dir 0,0,-1    --fov 45
    "$1" terrain --pos 0,1.3,1.3         --dir 0,-0.9,-1 --fov 50
    "$1" stadium --pos 0,0.5,5           --dir 0,-0.1,-1 --fov 45
}
