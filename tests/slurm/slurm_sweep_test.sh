#!/usr/bin/env bash
# A real single-node Slurm on this machine: munged, slurmctld and slurmd on localhost with a
# generated slurm.conf, all under a temporary folder and stopped at the end. A small sweep (6 jobs
# of 2 s drives) submitted with `zenea sweep --slurm --wait` must give the same sweep report,
# byte for byte, as the same sweep run by the local pool.
#   tests/slurm/slurm_sweep_test.sh ZENEA SOURCE_DIR        (exit 77: skipped, with the reason)
set -euo pipefail
zenea=$1
source_dir=$2

skip() {
  echo "SKIPPED: $*"
  exit 77
}
for daemon in munged slurmctld slurmd sbatch sinfo; do
  command -v "$daemon" >/dev/null || skip "$daemon not installed (tools/install-deps.sh installs slurm-wlm and munge)"
done
[ "$(id -u)" -eq 0 ] || skip "slurmd must run as root (CI does)"

work=$(mktemp -d /tmp/zenea-slurm.XXXXXX)
chmod 700 "$work"
daemon_pids=()
cleanup() {
  local status=$?
  for pid in "${daemon_pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${daemon_pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  if [ $status -ne 0 ] && [ $status -ne 77 ]; then
    for log in "$work"/*.log "$work"/slurm-sweep/slurm/*.log; do
      [ -f "$log" ] && { echo "== $log"; tail -n 30 "$log"; }
    done
  fi
  rm -rf "$work"
  exit $status
}
trap cleanup EXIT

# Two free TCP ports on localhost (nothing answers on them), away from the usual services.
free_port() {
  local port
  while :; do
    port=$((20000 + RANDOM % 40000))
    (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null || { echo "$port"; return; }
  done
}
ctld_port=$(free_port)
slurmd_port=$(free_port)
[ "$ctld_port" != "$slurmd_port" ] || slurmd_port=$((ctld_port + 1))

# munge: a fresh key, its own socket.
mkdir -m 700 "$work/munge"
head -c 1024 /dev/urandom >"$work/munge/munge.key"
chmod 400 "$work/munge/munge.key"
munged --force --foreground --key-file="$work/munge/munge.key" --socket="$work/munge/socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munged.log" \
  --seed-file="$work/munge/seed" >>"$work/munged.log" 2>&1 &
daemon_pids+=($!)

mkdir -p "$work/state" "$work/spool"
export SLURM_CONF=$work/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=zenea-test
SlurmctldHost=localhost
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 RealMemory=2000 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

# Wait until munge answers, then start Slurm's daemons and wait for the node to be idle.
for _ in $(seq 100); do [ -S "$work/munge/socket" ] && break; sleep 0.1; done
[ -S "$work/munge/socket" ] || { echo "munged did not start"; exit 1; }
# In the foreground (-D) so that their pids are ours to stop; their logs are in $work.
slurmctld -D -c -f "$SLURM_CONF" >>"$work/slurmctld.log" 2>&1 &
daemon_pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" >>"$work/slurmd.log" 2>&1 &
daemon_pids+=($!)
state=""
for _ in $(seq 120); do
  state=$(sinfo -h -n localhost -o %t 2>/dev/null || true)
  [ "$state" = "idle" ] && break
  sleep 0.5
done
[ "$state" = "idle" ] || { echo "the Slurm node is not idle after 60 s (state '$state')"; exit 1; }
echo "single-node Slurm up (slurmctld :$ctld_port, slurmd :$slurmd_port)"

cat >"$work/sweep.yaml" <<EOF
name: slurm_test
scenario: $source_dir/scenarios/plaza_loop.yaml
set:
  run.duration_s: 2
  scene.plaza.length_m: 50
  scene.plaza.width_m: 40
axes:
  noise.sigma_m: [0.01, 0.03]
  seed: [1..3]
methods: [paper, refined]
resources:
  cpus: 1
  memory_mb: 500
  time_limit_min: 10
slurm:
  max_running: 2
EOF

"$zenea" sweep "$work/sweep.yaml" -o "$work/local-sweep" --jobs 2
timeout 900 "$zenea" sweep "$work/sweep.yaml" -o "$work/slurm-sweep" --slurm --wait
ls "$work/slurm-sweep/slurm/"*.log >/dev/null || { echo "no Slurm task logs: not run by Slurm?"; exit 1; }
diff -r "$work/local-sweep/report" "$work/slurm-sweep/report"
echo "the Slurm array's sweep report equals the local pool's, byte for byte ($(find "$work/slurm-sweep/report" -type f | wc -l) files)"
