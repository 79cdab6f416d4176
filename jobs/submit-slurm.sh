#!/usr/bin/env bash
# Renders a frame on Slurm: an array of TILES tile tasks
# (jobs/gridtrace-tiles.sbatch) and a merge job that runs once all of them
# succeed. Prints the merge job's id; `--wait` returns when it is done.
#
# usage: jobs/submit-slurm.sh SCENE OUTPUT TILES WIDTH HEIGHT [FLAGS] [--wait]
#        (GRIDTRACE names the program if it is not on PATH)
set -euo pipefail
cd "$(dirname "$0")"
scene=$1 output=$2 tiles=$3 width=$4 height=$5 flags=${6:-}
wait=()
[ "${7:-}" = --wait ] && wait=(--wait)
gridtrace=${GRIDTRACE:-gridtrace}
export SCENE=$scene OUTPUT=$output WIDTH=$width HEIGHT=$height FLAGS=$flags GRIDTRACE=$gridtrace
array=$(sbatch --parsable --array=0-$((tiles - 1)) --export=ALL gridtrace-tiles.sbatch)
list=$(for ((i = 0; i < tiles; i++)); do printf '%q ' "$output.tile$i.png"; done)
sbatch --parsable "${wait[@]}" --dependency=afterok:"${array%%;*}" --job-name=gridtrace-merge \
    --output="gridtrace-merge-%j.log" --wrap "$(printf '%q' "$gridtrace") merge -output $(printf '%q' "$output") $list"
