#!/usr/bin/env bash
# Starts a one-node Slurm on localhost (Debian's slurm-wlm and munge,
# configured in a temporary folder, run as the current user), renders a
# frame through jobs/submit-slurm.sh as TILES tiles, waits for the merge,
# checks it against a whole render byte for byte, and stops the cluster.
#
# usage: jobs/slurm-local.sh SCENE TILES WIDTH HEIGHT [FLAGS]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
scene=$(realpath "$1") tiles=$2 width=$3 height=$4 flags=${5:-}
gridtrace=${GRIDTRACE:-$root/target/release/gridtrace}
tmp=$(mktemp -d)
host=$(hostname -s)
cleanup() {
    [ -f "$tmp/slurmd.pid" ] && kill "$(cat "$tmp/slurmd.pid")" 2>/dev/null || true
    [ -f "$tmp/slurmctld.pid" ] && kill "$(cat "$tmp/slurmctld.pid")" 2>/dev/null || true
    [ -f "$tmp/munged.pid" ] && kill "$(cat "$tmp/munged.pid")" 2>/dev/null || true
    sleep 1
    rm -rf "$tmp"
}
trap cleanup EXIT

dd if=/dev/urandom of="$tmp/munge.key" bs=1024 count=1 status=none
chmod 600 "$tmp/munge.key"
munged --key-file="$tmp/munge.key" --socket="$tmp/munge.socket" --pid-file="$tmp/munged.pid" \
    --log-file="$tmp/munged.log" --seed-file="$tmp/munged.seed" --force
mkdir -p "$tmp/state" "$tmp/spool"
cpus=$(nproc)
memory=$(( $(awk '/MemTotal/ { print $2 }' /proc/meminfo) / 1024 / 2 ))
cat > "$tmp/slurm.conf" <<CONF
ClusterName=gridtrace
SlurmctldHost=$host
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
AuthType=auth/munge
AuthInfo=socket=$tmp/munge.socket
CredType=cred/munge
SlurmctldPort=$((20000 + RANDOM % 20000))
SlurmdPort=$((40000 + RANDOM % 20000))
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
NodeName=$host CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -c
slurmd
for _ in $(seq 60); do
    sinfo -h -o %t 2>/dev/null | grep -q idle && break
    sleep 1
done
sinfo

out=$tmp/out
mkdir -p "$out"
# shellcheck disable=SC2086
"$gridtrace" -input "$scene" -size "$width" "$height" $flags -output "$out/whole.png" -quiet
start=$(date +%s.%N)
(cd "$out" && GRIDTRACE=$gridtrace "$root/jobs/submit-slurm.sh" "$scene" "$out/frame.png" "$tiles" "$width" "$height" "$flags" --wait)
end=$(date +%s.%N)
awk -v a="$start" -v b="$end" -v n="$tiles" 'BEGIN { printf "slurm: %d tiles and the merge in %.1f s\n", n, b - a }'
cmp "$out/whole.png" "$out/frame.png"
echo "the merged frame is the whole render, byte for byte"
