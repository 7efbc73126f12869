#!/usr/bin/env bash
# CI: a one-node SLURM cluster on localhost runs scripts/census-slurm.sh as a
# job array; one task is requeued mid-run (SIGTERM, then a restart that resumes
# from its records); `basins merge` of the records must equal one
# uninterrupted `basins census` of the same spec.
#
# Needs root and Debian's munge, slurmctld, slurmd, slurm-client and jq.
# Everything (munge key and socket, slurm.conf, state, logs, records) lives in
# $CI_SLURM_DIR, wiped at the start; the daemons use their own ports and munge
# socket, so a system SLURM or munge on this machine is left alone. Daemons
# left by an earlier run that was killed are stopped through their pid files.
# The daemons stop on exit; the folder stays for inspection.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
BASE=${CI_SLURM_DIR:-/tmp/basins-ci-slurm}
BASINS=${BASINS:-$ROOT/target/release/basins}
CTLD_PORT=${CI_SLURM_PORT:-16817}     # slurmd listens on the next port
# The census: 4 shards of 24 samples, a checkpoint every 2 samples, so a task
# runs for seconds and the kill lands between checkpoints.
TASKS=4
export N=3 SIZES=bi SAMPLES=96 SEED=1 PRESET=fast BACKEND=cpu BATCH=2 SHARDS=$TASKS
PER_TASK=$((SAMPLES / TASKS))
KILLED=1                              # the array index that is requeued
TIME_LIMIT=5                          # minutes per task

START=$SECONDS
log() { echo "[ci-slurm +$((SECONDS - START))s] $*"; }
show_logs() {
  for f in "$BASE"/munge/munged.log "$BASE"/slurmctld.log "$BASE"/slurmd.log "$BASE"/runs/*.log; do
    [[ -f $f ]] && { echo "--- tail of $f"; tail -n 25 "$f"; }
  done
  return 0
}
die() {
  echo "[ci-slurm] FAILED: $*" >&2
  show_logs >&2
  exit 1
}
# wait_for SECONDS WHAT COMMAND...: poll COMMAND every 0.2 s, fail after SECONDS.
wait_for() {
  local limit=$1 what=$2 t0=$SECONDS
  shift 2
  until "$@"; do
    ((SECONDS - t0 < limit)) || die "timed out after ${limit}s waiting for $what"
    sleep 0.2
  done
}

# running NAME: the daemon whose pid file is $BASE/NAME.pid runs (and is that
# daemon: a pid can be reused).
running() {
  local pid
  pid=$(cat "$BASE/$1.pid" 2>/dev/null) && [[ $pid =~ ^[0-9]+$ ]] &&
    [[ $(cat "/proc/$pid/comm" 2>/dev/null) == "$1" ]]
}
# up NAME COMMAND...: COMMAND succeeds; fails the script at once if NAME died.
up() {
  local name=$1
  shift
  # The pid file appears once the daemon has forked: give it a moment.
  if ! running "$name" && ((SECONDS - ${UP_SINCE:-0} > 3)); then
    die "$name is not running (it wrote a fatal error to its log)"
  fi
  "$@"
}

# stop NAME: end that daemon, if it still runs.
stop() {
  local pidfile=$BASE/$1.pid pid i
  if running "$1"; then
    pid=$(cat "$pidfile")
    kill -TERM "$pid" 2>/dev/null || true
    for i in $(seq 50); do [[ -d /proc/$pid ]] || break; sleep 0.2; done
    [[ -d /proc/$pid ]] && kill -KILL "$pid" 2>/dev/null
    log "stopped $1 (pid $pid)"
  fi
  rm -f "$pidfile"
}
stop_cluster() {
  # Jobs first: slurmd leaves its jobs' slurmstepd running when it stops.
  if running slurmctld && [[ -f $BASE/slurm.conf ]] &&
    SLURM_CONF=$BASE/slurm.conf timeout 10 scontrol ping >/dev/null 2>&1; then
    SLURM_CONF=$BASE/slurm.conf timeout 10 scancel --full --quiet --user=root || true
    for _ in $(seq 50); do
      [[ -z $(SLURM_CONF=$BASE/slurm.conf timeout 10 squeue -h -o %i 2>/dev/null) ]] && break
      sleep 0.2
    done
  fi
  stop slurmd
  stop slurmctld
  stop munged
}

[[ $EUID -eq 0 ]] || die "needs root (the daemons run as root)"
for cmd in munged mungekey munge unmunge slurmctld slurmd sbatch squeue scontrol scancel sinfo jq; do
  command -v "$cmd" >/dev/null || die "$cmd is missing: apt-get install munge slurmctld slurmd slurm-client jq"
done
if [[ ! -x $BASINS ]]; then
  log "building $BASINS"
  cargo build --release
fi

log "stopping what an earlier run left, wiping $BASE"
stop_cluster
trap 'stop_cluster' EXIT
rm -rf "$BASE"
mkdir -p -m 0700 "$BASE" "$BASE/munge" "$BASE/ctld" "$BASE/d"
RUNS=$BASE/runs
mkdir -p "$RUNS"

log "munge: key and daemon on $BASE/munge/munge.socket"
SOCKET=$BASE/munge/munge.socket
mungekey --create --keyfile="$BASE/munge/munge.key"
munged --force --key-file="$BASE/munge/munge.key" --socket="$SOCKET" \
  --pid-file="$BASE/munged.pid" --log-file="$BASE/munge/munged.log" \
  --seed-file="$BASE/munge/munged.seed" || die "munged did not start"
UP_SINCE=$SECONDS
wait_for 10 "munge to answer" up munged bash -c "munge -n -S '$SOCKET' | unmunge -S '$SOCKET' >/dev/null 2>&1"

HOST=$(hostname -s)
export SLURM_CONF=$BASE/slurm.conf
log "slurm.conf for node $HOST (2 CPUs, ports $CTLD_PORT and $((CTLD_PORT + 1)))"
cat >"$SLURM_CONF" <<EOF
ClusterName=basins-ci
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$((CTLD_PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# cred_expire: a requeued job waits this long before it runs again (default 120 s).
AuthInfo=socket=$SOCKET,cred_expire=5
StateSaveLocation=$BASE/ctld
SlurmdSpoolDir=$BASE/d
SlurmctldPidFile=$BASE/slurmctld.pid
SlurmdPidFile=$BASE/slurmd.pid
SlurmctldLogFile=$BASE/slurmctld.log
SlurmdLogFile=$BASE/slurmd.log
# No cgroups and no systemd in a CI container.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
ReturnToService=2
KillWait=10
MinJobAge=600
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=ci Nodes=$HOST Default=YES MaxTime=30 State=UP
EOF

log "starting slurmctld and slurmd"
slurmctld -f "$SLURM_CONF" -c || die "slurmctld did not start"
UP_SINCE=$SECONDS
wait_for 30 "slurmctld to answer" up slurmctld bash -c "scontrol ping 2>/dev/null | grep -q UP"
slurmd -f "$SLURM_CONF" -c || die "slurmd did not start"
UP_SINCE=$SECONDS
node_idle() { [[ $(sinfo -h -n "$HOST" -o %t 2>/dev/null) == idle ]]; }
wait_for 60 "node $HOST to be idle" up slurmd node_idle
sinfo

log "sbatch: array 0-$((TASKS - 1)) of scripts/census-slurm.sh (N=$N $SIZES, $SAMPLES samples, $PRESET)"
JOB=$(RUNS=$RUNS BASINS=$BASINS sbatch --parsable --array=0-$((TASKS - 1)) --cpus-per-task=1 \
  --time=$TIME_LIMIT --chdir="$RUNS" --output="$RUNS/%x-%a.log" scripts/census-slurm.sh) ||
  die "sbatch refused the job"
log "job $JOB"

# Mid-run: running, at least one checkpoint written (header + 1 line), not all of its samples.
records_lines() { [[ -f $RUNS/n$N-$KILLED.jsonl ]] && wc -l <"$RUNS/n$N-$KILLED.jsonl" || echo 0; }
task_state() { squeue -h -j "${JOB}_$1" -o %T 2>/dev/null || true; }
mid_run() { [[ $(task_state $KILLED) == RUNNING ]] && (($(records_lines) >= 2)); }
wait_for 120 "task $KILLED to write its first checkpoint" mid_run
LINES=$(records_lines)
((LINES < PER_TASK + 1)) || die "task $KILLED finished before the kill; make its shard longer"
log "requeue task $KILLED with $((LINES - 1))/$PER_TASK samples on record (SIGTERM, then pending again)"
scontrol requeue "${JOB}_$KILLED" || die "scontrol requeue failed"

all_done() { [[ -z $(squeue -h -j "$JOB" -o %i 2>/dev/null) ]]; }
wait_for 300 "the job array to finish" all_done
log "job array finished"

# Every task COMPLETED with exit 0; the requeued one restarted once, and its
# log shows that SIGTERM left whole records and that the restart resumed.
for ((k = 0; k < TASKS; k++)); do
  info=$(scontrol -o show job "${JOB}_$k") || die "no record of task $k"
  [[ $info =~ JobState=COMPLETED ]] && [[ $info =~ ExitCode=0:0 ]] ||
    die "task $k did not complete: $(grep -o 'JobState=[^ ]*\|ExitCode=[^ ]*' <<<"$info" | xargs)"
  restarts=$(grep -o 'Restarts=[0-9]*' <<<"$info" | cut -d= -f2)
  expected=$([[ $k == "$KILLED" ]] && echo 1 || echo 0)
  [[ $restarts == "$expected" ]] || die "task $k restarted $restarts times, expected $expected"
done
KLOG=$RUNS/basins-census-$KILLED.log
grep -q "interrupted: finished samples are in" "$KLOG" ||
  die "task $KILLED's log does not show basins stopping on SIGTERM"
resumed=$(grep -o 'resuming after [0-9]* finished samples' "$KLOG" | grep -o '[0-9]*' | head -1)
[[ -n $resumed ]] && ((resumed > 0 && resumed < PER_TASK)) ||
  die "task $KILLED did not resume mid-shard (resumed after '${resumed}' of $PER_TASK)"
log "task $KILLED resumed after $resumed of its $PER_TASK samples"
cat "$KLOG"

log "merge the records; one uninterrupted census of the same spec"
"$BASINS" merge "$RUNS"/n$N-*.jsonl --json "$BASE/merged.json" >/dev/null ||
  die "basins merge refused the records"
"$BASINS" census --n $N --sizes $SIZES --samples $SAMPLES --seed $SEED --preset $PRESET \
  --backend $BACKEND --threads 2 --json "$BASE/whole.json" >/dev/null ||
  die "the uninterrupted census failed"
# Ignored: elapsed_s and backend (the merge says "merged from 4 records files")
# differ by nature. The records carry no engine precision, so a merge leaves
# precision and expected_error empty: each must be empty or equal.
jq -en --slurpfile m "$BASE/merged.json" --slurpfile w "$BASE/whole.json" \
  '["precision", "expected_error"] | all(. as $k | $m[0][$k] == "" or $m[0][$k] == $w[0][$k])' >/dev/null ||
  die "merged report's precision or expected_error differs from the uninterrupted census"
strip='del(.elapsed_s, .backend, .precision, .expected_error)'
if ! diff <(jq -S "$strip" "$BASE/merged.json") <(jq -S "$strip" "$BASE/whole.json"); then
  die "merged report differs from the uninterrupted census (diff above: merged < > whole)"
fi
log "merged report of $TASKS tasks equals the uninterrupted census" \
  "($(jq '.samples' "$BASE/whole.json") samples, $(jq '.distinct_packings | length' "$BASE/whole.json") packings)"
log "OK in $((SECONDS - START)) s"
