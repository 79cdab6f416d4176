#!/usr/bin/env bash
# One tile of a frame, as a task of a Slurm job array: task i of n renders
# `-tile i/n`. jobs/submit-slurm.sh submits the array and the merge that
# depends on it; submit by hand with
#
#   sbatch --array=0-3 --export=ALL,SCENE=$PWD/scene.txt,OUTPUT=$PWD/frame.png,\
#       WIDTH=800,HEIGHT=600,FLAGS="-jittered_samples 16" jobs/gridtrace-tiles.sbatch
#
#SBATCH --job-name=gridtrace-tile
#SBATCH --ntasks=1
#SBATCH --output=%x-%A_%a.log
set -euo pipefail
: "${SCENE:?set SCENE}" "${OUTPUT:?set OUTPUT}" "${WIDTH:=512}" "${HEIGHT:=512}" "${FLAGS:=}"
gridtrace=${GRIDTRACE:-gridtrace}
i=$SLURM_ARRAY_TASK_ID
n=$SLURM_ARRAY_TASK_COUNT
# shellcheck disable=SC2086
exec "$gridtrace" -input "$SCENE" -size "$WIDTH" "$HEIGHT" $FLAGS -tile "$i/$n" -output "$OUTPUT.tile$i.png" -quiet
