#!/bin/sh
# A one-node Slurm cluster on this machine for test_batch_slurm, entirely inside DIR:
# munged on its own socket and key, slurmctld and slurmd on localhost from a slurm.conf
# written here. Nothing in /etc is touched.
#   slurm_cluster.sh start DIR   (exit 0 when sinfo sees the node idle; else the reason on stderr)
#   slurm_cluster.sh stop DIR
# Clients then use SLURM_CONF=DIR/slurm.conf. PORT (default 6917) and PORT+1 are
# slurmctld's and slurmd's ports.
set -eu
cmd=$1 dir=$2
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)

# Each daemon stopped and waited for (slurmctld saves its state as it exits).
stop() {
  for p in slurmd slurmctld munged; do
    [ -f "$dir/$p.pid" ] || continue
    pid=$(cat "$dir/$p.pid")
    kill "$pid" 2>/dev/null || continue
    i=0
    while [ -f "/proc/$pid/status" ] && ! grep -q '^State:.*Z' "/proc/$pid/status" && [ $i -lt 100 ]; do
      sleep 0.1
      i=$((i + 1))
    done
  done
}
if [ "$cmd" = stop ]; then stop; exit 0; fi

for tool in munged mungekey slurmctld slurmd sbatch sinfo; do
  command -v "$tool" >/dev/null 2>&1 || { echo "slurm_cluster: $tool is not installed (Debian: munge, slurmctld, slurmd, slurm-client)" >&2; exit 1; }
done
host=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/MemTotal/ { print int($2 / 1024 / 2) }' /proc/meminfo)  # half: room for the rest
user=$(id -un)
port=${PORT:-6917}
mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
chmod 700 "$dir/munge"
[ -f "$dir/munge/munge.key" ] || mungekey --create --keyfile="$dir/munge/munge.key"
munged --force --socket="$dir/munge/socket" --key-file="$dir/munge/munge.key" --log-file="$dir/munge/log" \
  --pid-file="$dir/munged.pid" --seed-file="$dir/munge/seed" || { echo "slurm_cluster: munged did not start: $(tail -3 "$dir/munge/log")" >&2; exit 1; }
cat > "$dir/slurm.conf" <<CONF
ClusterName=feritest
SlurmctldHost=$host
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$dir/munge/socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldPort=$port
SlurmdPort=$((port + 1))
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
ReturnToService=2
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$dir/slurm.conf"
slurmctld -f "$SLURM_CONF" || { echo "slurm_cluster: slurmctld did not start: $(tail -3 "$dir/slurmctld.log" 2>/dev/null)" >&2; stop; exit 1; }
slurmd -f "$SLURM_CONF" || { echo "slurm_cluster: slurmd did not start: $(tail -3 "$dir/slurmd.log" 2>/dev/null)" >&2; stop; exit 1; }
i=0
until sinfo -h -N -o %t 2>/dev/null | grep -q idle; do
  i=$((i + 1))
  if [ $i -gt 60 ]; then
    echo "slurm_cluster: the node did not come up idle in 30 s: $(sinfo -h -N -o '%t %E' 2>&1; tail -3 "$dir/slurmd.log" 2>/dev/null)" >&2
    stop
    exit 1
  fi
  sleep 0.5
done
