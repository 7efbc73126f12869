#!/bin/bash
# A census split across a SLURM job array: each array task runs one shard and
# appends its samples to its own records file. When every task has finished,
# merge:
#
#   mkdir -p runs && sbatch scripts/census-slurm.sh       # 16 tasks, 8 CPUs each
#   basins merge runs/n6-*.jsonl --json n6.json --catalogue n6-catalogue.json
#
# Every sample draws its start from its own random stream (seed, index), so the
# merged report is bit-identical to one uninterrupted run of the same census.
#
# Knobs (environment; sbatch passes it to the tasks): N, SIZES, SAMPLES, SEED,
# PRESET (default: none, the default protocol, standard), BACKEND, BATCH (samples per checkpoint), BASINS (the binary),
# SHARDS (the census is cut into this many parts: keep it equal to the array's
# size, 0-15 for 16), RUNS (records folder; move the logs with sbatch --output).
# sbatch's own flags override the #SBATCH lines below, e.g.
#   SHARDS=4 N=4 sbatch --array=0-3 --cpus-per-task=2 --time=1:00:00 scripts/census-slurm.sh
#
# Preemption, a time limit or scancel: SLURM sends SIGTERM (SIGKILL after
# KillWait); basins stops, keeps every finished sample in the records and exits
# 143. --requeue lets SLURM put a preempted task back in the queue, and a
# requeued or resubmitted task (sbatch --array=K with the same environment)
# resumes from its records file; even a SIGKILL loses only the batch under way.
#SBATCH --job-name=basins-census
#SBATCH --array=0-15
#SBATCH --cpus-per-task=8
#SBATCH --time=24:00:00
#SBATCH --output=runs/%x-%a.log
#SBATCH --open-mode=append
#SBATCH --requeue

set -euo pipefail
TASK=${SLURM_ARRAY_TASK_ID:?run this under sbatch, or set SLURM_ARRAY_TASK_ID}
# Not SLURM_ARRAY_TASK_COUNT: a task resubmitted alone (--array=K) must still
# run shard K of the whole census.
SHARDS=${SHARDS:-16}
N=${N:-6}
SIZES=${SIZES:-bi}
SAMPLES=${SAMPLES:-1000000}
SEED=${SEED:-1}
PRESET=${PRESET:-}             # empty: the default protocol, as `basins census` runs
BACKEND=${BACKEND:-auto}       # a GPU node runs the GPU engine; others the CPU engine
BATCH=${BATCH:-256}
BASINS=${BASINS:-basins}
RUNS=${RUNS:-runs}

mkdir -p "$RUNS"
RECORDS="$RUNS/n$N-$TASK.jsonl"
echo "$(date -Is) ${SLURM_JOB_ID:-?} on $(hostname): shard $TASK/$SHARDS of N=$N $SIZES," \
  "$SAMPLES samples, seed $SEED, ${PRESET:-the default protocol}, restart ${SLURM_RESTART_COUNT:-0}, records $RECORDS"
# exec: basins itself receives SLURM's SIGTERM and its exit status is the task's.
exec "$BASINS" census --n "$N" --sizes "$SIZES" --samples "$SAMPLES" --seed "$SEED" \
  ${PRESET:+--preset "$PRESET"} --backend "$BACKEND" --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --batch "$BATCH" --shard "$TASK/$SHARDS" --records "$RECORDS"
