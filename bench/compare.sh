#!/usr/bin/env bash
# Two gridtrace binaries on the very same rays, interleaved, in one
# invocation: what a change did to the speed of the structures.
#
#   [ROUNDS=3] bench/compare.sh OLD_BINARY NEW_BINARY [REPEAT] [SCALE]
#
# Writes the reference meshes (SCALE as in vs-embree.sh) and the primary and
# bounce rays of the four reference cameras with embree_bench, then for each
# mesh, ray set and structure (the auto grid, the BVH) runs OLD and NEW one
# after the other, ROUNDS times, each `bench --threads 1 --repeat REPEAT`.
# Prints, per row, the best per-core Mrays/s of each over the rounds, the
# ratio NEW / OLD, and whether both found the same hits and sum of t.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
shared=${GRIDTRACE_SHARED:-$(cd "$here/.." && pwd)/shared}
old=$(realpath "$1")
new=$(realpath "$2")
rep=${3:-3}
scale=${4:-1}
work=$(mktemp -d "${TMPDIR:-/tmp}/compare.XXXXXX")
trap 'rm -rf "$work"' EXIT

# shellcheck source=bench/reference.sh
source "$here/bench/reference.sh"

rays() { # name, camera args...
    local name=$1; shift
    "$eb" --obj "$work/$name.obj" --size 1024x1024 "$@" --quality high --modes 1 --incoherent \
        --repeat 1 --threads 1 --write-rays "$work/$name" >/dev/null
}
reference_cameras rays

log="$work/log"
: > "$log"
for _ in $(seq "${ROUNDS:-3}"); do
    for name in bunny sphere terrain stadium; do
        for set in primary bounce; do
            for accel in "--grid auto" "--accel bvh"; do
                # The uniform grid is no structure for the stadium's blob.
                [ "$name" = stadium ] && [ "$accel" = "--grid auto" ] && continue
                for which in old new; do
                    bin=$old; [ $which = new ] && bin=$new
                    echo "# $which $name $set" >> "$log"
                    # shellcheck disable=SC2086
                    "$bin" bench --obj "$work/$name.obj" --rays "$work/$name-$set.rays" $accel \
                        --threads 1 --repeat "$rep" | grep '^trace' >> "$log"
                done
            done
        done
    done
done

python3 - "$log" <<'PY'
import sys
best, answers, order, key = {}, {}, [], None
for line in open(sys.argv[1]):
    if line.startswith("# "):
        which, name, rays = line.split()[1:]
        continue
    d = dict(w.split("=", 1) for w in line.split()[1:] if "=" in w)
    key = (name, rays, d["accel"])
    if key not in order:
        order.append(key)
    k = (key, which)
    best[k] = max(best.get(k, 0.0), float(d["mrays_per_core_cpu_best"]))
    answers.setdefault(key, set()).add((d["hits"], d["sum_t"]))
print("| mesh | rays | accel | old Mrays/s/core | new Mrays/s/core | new / old | same hits and sum of t |")
print("|---|---|---|---|---|---|---|")
for key in order:
    o, n = best[(key, "old")], best[(key, "new")]
    same = "yes" if len(answers[key]) == 1 else "NO"
    print(f"| {key[0]} | {key[1]} | {key[2]} | {o:.2f} | {n:.2f} | {n / o:.3f} | {same} |")
PY
