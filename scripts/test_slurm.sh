#!/usr/bin/env bash
# A real SLURM run of an emitted sweep, on this machine (needs root and Debian's package
# registry; not part of CI). Installs Debian's slurm-wlm and munge, writes a one-node cluster
# configuration into a temporary folder (SLURM_CONF points there; /etc/slurm is not touched),
# starts munged, slurmctld and slurmd, then:
#   1. emits a 2-cell sweep (SAC-EPR, milk, 0 obstacles, seeds 0 and 1, --sync, checkpoints
#      every 400 of 2400 steps) with `safethrow sweep emit slurm` and submits it with submit.sh;
#   2. once task 0 has written a checkpoint, requeues it (`scontrol requeue`): SLURM kills it
#      and starts it again (after the ~2 minutes SLURM holds a requeued job), and the cell must
#      continue from its checkpoint;
#   3. waits for the array and the collect job (afterany), and checks: both cells done, task 0
#      restarted once and its log says "continued from step", collect.csv has both cells' rows;
# then stops the daemons it started. Its log: results/slurm/test_slurm.log.
#
#   bash scripts/test_slurm.sh
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
mkdir -p results/slurm
exec > >(tee results/slurm/test_slurm.log) 2>&1
say() { echo "[$(date +%H:%M:%S)] $*"; }
fail() { say "FAILED: $*"; exit 1; }

if [ "$(id -u)" != 0 ]; then echo "test_slurm: needs root (it installs packages and starts daemons)" >&2; exit 1; fi
say "installing slurm-wlm and munge from Debian"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq slurm-wlm munge >/dev/null
cargo build --release --quiet
bin="$root/target/release/safethrow"

work="$(mktemp -d /tmp/safethrow-slurm.XXXXXX)"
chmod 755 "$work"
pids=()
cleanup() {
  say "stopping the daemons"
  scancel --quiet --user=root 2>/dev/null || true
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  [ -f "$work/munged.pid" ] && kill "$(cat "$work/munged.pid")" 2>/dev/null || true
  sleep 1
}
trap cleanup EXIT

# munge: a fresh key and socket in the work folder.
mkdir -p "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 700 "$work/munge" && chmod 400 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.socket" \
  --pid-file="$work/munged.pid" --log-file="$work/munged.log" --seed-file="$work/munge/munge.seed"
export MUNGE_SOCKET="$work/munge/munge.socket"

host="$(hostname -s)"
node="$(slurmd -C | head -1)"
mkdir -p "$work/state" "$work/spool"
cat > "$work/slurm.conf" <<EOF
ClusterName=safethrow-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=bf_interval=5
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
KillWait=10
MinJobAge=3600
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
$node State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm.conf"
say "$(sinfo --version), $(munged --version 2>&1 | head -1)"
slurmctld -D -i > "$work/slurmctld.out" 2>&1 & pids+=($!)
slurmd -D > "$work/slurmd.out" 2>&1 & pids+=($!)
for _ in $(seq 60); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 1; done
sinfo -h -o %T | grep -q idle || { tail -20 "$work"/slurm*.log; fail "the node did not come up idle"; }
say "cluster up: $(sinfo -h -o '%P %D %T %c CPUs')"

cat > "$work/base.json" <<'EOF'
{"train": {"sync": true, "checkpoint_every": 400, "log_every": 200, "eval_every": 0, "eval_episodes": 10}}
EOF
cat > "$work/sweep.json" <<EOF
{"name": "slurm_smoke", "out": "$work/sweep", "base_config": "$work/base.json",
 "algorithms": ["sac"], "objects": ["milk"],
 "epr": {"train_obstacles": ["0"], "steps": 2400, "seeds": [0, 1]},
 "evaluation": {"objects": ["milk", "banana"], "obstacles": [0], "episodes": 50},
 "validation_seed": 900000000, "test_seed": 700000000}
EOF
"$bin" sweep emit slurm "$work/sweep.json" --partition debug --time 00:20:00 --max-parallel 2
slurm="$work/sweep/slurm"
cat "$slurm/cells.tsv"
sed -n 1,20p "$slurm/array.sbatch"
submitted="$(bash "$slurm/submit.sh")"
say "$submitted"
array="$(echo "$submitted" | sed -E 's/^array job ([0-9]+).*/\1/')"
cell0="$(awk -F'\t' 'NR == 2 { print $2 }' "$slurm/cells.tsv")"

say "waiting for task 0 ($cell0) to write a checkpoint"
for _ in $(seq 600); do [ -f "$work/sweep/$cell0/checkpoint.safetensors" ] && break; sleep 0.5; done
[ -f "$work/sweep/$cell0/checkpoint.safetensors" ] || fail "no checkpoint from task 0"
"$bin" sweep plan "$work/sweep.json" | sed -n 2,3p
scontrol requeue "${array}_0"
say "requeued ${array}_0 mid-run"

for _ in $(seq 900); do
  left="$(squeue -h -u root | wc -l)"
  [ "$left" = 0 ] && break
  sleep 1
done
[ "$left" = 0 ] || { squeue; fail "jobs still queued after 15 minutes"; }
say "queue empty"
sacct_like="$(scontrol show job "${array}_0" 2>/dev/null | grep -oE 'Restarts=[0-9]+' || true)"
say "task 0: ${sacct_like:-Restarts unknown}"
for f in "$slurm"/logs/*.out; do echo "--- $f"; cat "$f"; done

status=0
"$bin" sweep plan "$work/sweep.json" | tee "$work/plan.txt"
[ "$(grep -c ' done ' "$work/plan.txt")" = 2 ] || { say "not every cell is done"; status=1; }
grep -q "continued from step" "$slurm"/logs/"${array}"_0.out || { say "task 0 did not continue from its checkpoint"; status=1; }
grep -q "restart 1" "$slurm"/logs/"${array}"_0.out || { say "task 0 was not restarted"; status=1; }
csv="$work/sweep/collect.csv"
[ -f "$csv" ] || { say "collect.csv is missing"; status=1; }
if [ -f "$csv" ]; then
  head -1 "$csv"
  lines="$(wc -l < "$csv")"
  rows=$((lines - 1))
  say "collect.csv: $rows rows"
  [ "$rows" = 4 ] || { say "expected 4 rows (2 cells x 2 objects)"; status=1; }
fi
if [ "$status" = 0 ]; then say "PASSED: both cells done once, the requeued task continued from its checkpoint, collect ran after the array"; else fail "see above"; fi
