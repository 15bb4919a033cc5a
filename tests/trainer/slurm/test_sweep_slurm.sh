#!/usr/bin/env bash
# formation sweep and train as real Slurm jobs (Debian's slurm-wlm and munge): the test starts its own
# munged, slurmctld and slurmd on loopback, on free ports, with every file in a temporary
# directory (SLURM_CONF points there; nothing in /etc is touched), submits
# tools/slurm-sweep.sbatch with 2 tasks (srun --mpi=pmix) and checks that the job's sweep.json
# is the one of a single process, byte for byte; then cancels a longer sweep job with SIGTERM
# mid-run (what Slurm does at a job's time limit) and submits it again: the second job finishes
# it with the files of an uninterrupted sweep; finally a 2-task training job
# (tools/slurm-train.sbatch) writes the actor.bin of one process. An EXIT trap stops everything
# it started.
# Exit 77 (ctest: skipped, the reason printed) when Slurm is not installed or not run as root.
set -euo pipefail
: "${FORMATION_BIN:?set by ctest}" "${SOURCE_DIR:?set by ctest}"
for tool in slurmctld slurmd sbatch sinfo munged mungekey; do
  if ! command -v "$tool" >/dev/null && [ ! -x "/usr/sbin/$tool" ]; then
    echo "SKIP: $tool not found (tools/setup.sh installs slurm-wlm and munge)"; exit 77
  fi
done
if [ "$(id -u)" != 0 ]; then echo "SKIP: slurmd needs root to launch tasks"; exit 77; fi
export PATH="/usr/sbin:$PATH"

S=$(mktemp -d /tmp/formation_slurm.XXXXXX)
cleanup() {
  for f in "$S/slurmd.pid" "$S/slurmctld.pid" "$S/munged.pid"; do
    [ -s "$f" ] && kill "$(cat "$f")" 2>/dev/null || true
  done
  sleep 1
  for f in "$S/slurmd.pid" "$S/slurmctld.pid" "$S/munged.pid"; do
    [ -s "$f" ] && kill -9 "$(cat "$f")" 2>/dev/null || true
  done
  rm -rf "$S"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for log in "$S"/log/*.log "$S"/job.out; do [ -f "$log" ] && { echo "== $log"; tail -n 30 "$log"; } >&2; done
  exit 1
}
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

# ---- munge on our own socket and key
mkdir -p "$S"/{state,spool,log}
mungekey --create --keyfile="$S/munge.key" 2>/dev/null
chmod 0400 "$S/munge.key"
munged --force --socket="$S/munge.sock" --key-file="$S/munge.key" --pid-file="$S/munged.pid" \
  --log-file="$S/log/munged.log" --seed-file="$S/munge.seed" || fail "munged did not start"

# ---- a one-node cluster (cluster-notes.md §5, reference/slurm-setup.sh), 2 CPUs advertised
host=$(hostname -s)
cat > "$S/slurm.conf" <<CONF
ClusterName=formationtest
MailProg=/bin/true
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$S/munge.sock
StateSaveLocation=$S/state
SlurmdSpoolDir=$S/spool
SlurmctldPidFile=$S/slurmctld.pid
SlurmdPidFile=$S/slurmd.pid
SlurmctldLogFile=$S/log/slurmctld.log
SlurmdLogFile=$S/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=pmix
ReturnToService=2
InactiveLimit=0
KillWait=5
SlurmdParameters=config_overrides
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=10 State=UP
CONF
export SLURM_CONF=$S/slurm.conf
slurmctld -i > "$S/log/slurmctld.out" 2>&1 || fail "slurmctld did not start"
slurmd > "$S/log/slurmd.out" 2>&1 || fail "slurmd did not start"
up=0
for _ in $(seq 1 120); do
  if sinfo -h -o '%t' 2>/dev/null | grep -qE '^(idle|mix)'; then up=1; break; fi
  sleep 0.25
done
[ "$up" = 1 ] || fail "the node did not become idle: $(sinfo 2>&1)"
echo "ok: slurm up ($(sinfo -h -o '%N %t %c'))"

# ---- the same tiny sweep: one process, then a 2-task Slurm job
tiny=(--seeds 1-3 --iterations 30 --formations 8 --batch-size 64 --block-size 32
      --replay-capacity 4000 --warmup-iterations 4 --log-every 10 --checkpoint-every 10
      --actor-hidden 16,16 --critic-hidden 16,16 --approx-hidden 16,16 --plot false
      --eval-episodes 20)
"$FORMATION_BIN" sweep --out "$S/alone" "${tiny[@]}" > "$S/alone.out" 2>&1 || fail "single process"
# submit OUTPUT SBATCH_FLAGS... -- SWEEP_ARGS...: tools/slurm-sweep.sbatch as a 2-task job.
submit() {
  local output=$1; shift
  local flags=()
  while [ "$1" != -- ]; do flags+=("$1"); shift; done
  shift
  sbatch "${flags[@]}" --ntasks=2 --cpus-per-task=1 --output="$output" \
    --export=ALL,FORMATION="$FORMATION_BIN" "$SOURCE_DIR/tools/${script:-slurm-sweep.sbatch}" "$@"
}
# submit_and_wait OUTPUT SWEEP_ARGS...: the job, to its end; fails unless it exits 0.
submit_and_wait() {
  local output=$1 rc=0; shift
  submit "$output" --wait --time=4 -- "$@" > "$S/sbatch.out" 2>&1 || rc=$?  # Slurm ends it at 4 min
  [ "$rc" = 0 ] || fail "sbatch --wait exited $rc: $(cat "$S/sbatch.out")"
}
submit_and_wait "$S/job.out" --out "$S/slurm" "${tiny[@]}"
grep -q "rank 1 of 2" "$S/job.out" || fail "no rank 1 of 2 in the job's output"
cmp -s "$S/alone/sweep.json" "$S/slurm/sweep.json" || fail "sweep.json differs from one process"
for seed in 1 2 3; do
  cmp -s "$S/alone/seed-$seed/actor.bin" "$S/slurm/seed-$seed/actor.bin" || fail "seed $seed differs"
done
echo "ok: the 2-task Slurm job wrote the sweep.json and actor.bin files of one process"

# ---- a job stopped by SIGTERM, then submitted again
long=("${tiny[@]}")
long[3]=400  # --iterations
"$FORMATION_BIN" sweep --out "$S/whole" "${long[@]}" > "$S/whole.out" 2>&1 || fail "whole sweep"
job=$(submit "$S/cut.out" --parsable -- --out "$S/cut" "${long[@]}")
for _ in $(seq 1 2400); do
  ls "$S/cut/seed-1/checkpoints/"ckpt-*.bin >/dev/null 2>&1 && break
  sleep 0.05
done
scancel --signal=TERM "$job"
for _ in $(seq 1 600); do
  [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break
  sleep 0.1
done
[ -z "$(squeue -h -j "$job" 2>/dev/null)" ] || fail "job $job still running after SIGTERM"
[ ! -e "$S/cut/sweep.json" ] || fail "the stopped job wrote sweep.json"
grep -q "the same command continues the sweep" "$S/cut.out" || fail "no stop report in the job's output"
submit_and_wait "$S/again.out" --out "$S/cut" "${long[@]}"
grep -q "resuming" "$S/again.out" || fail "the second job resumed nothing"
cmp -s "$S/whole/sweep.json" "$S/cut/sweep.json" || fail "stopped + resubmitted differs from whole"
echo "ok: a job stopped by SIGTERM and submitted again wrote the files of an uninterrupted sweep"

# ---- one training run as a 2-task job (tools/slurm-train.sbatch): each update's 4 gradient
# blocks over the 2 ranks, the actor.bin of one process
train=(--iterations 40 --formations 8 --batch-size 64 --block-size 16 --replay-capacity 4000
       --warmup-iterations 4 --log-every 10 --checkpoint-every 10 --actor-hidden 16,16
       --critic-hidden 16,16 --approx-hidden 16,16 --plot false --eval-episodes 0)
"$FORMATION_BIN" train --out "$S/train_alone" "${train[@]}" --threads 1 > "$S/train_alone.out" 2>&1 ||
  fail "single-process training"
script=slurm-train.sbatch submit_and_wait "$S/train.out" --out "$S/train_slurm" "${train[@]}"
grep -q "each update over 2 ranks" "$S/train.out" || fail "the training job did not spread its updates"
cmp -s "$S/train_alone/actor.bin" "$S/train_slurm/actor.bin" || fail "the training job's actor.bin differs"
echo "ok: the 2-task Slurm training job wrote the actor.bin of one process"
