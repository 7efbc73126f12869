#!/bin/bash
# A census split across a SLURM job array: each array task runs one shard and
# appends its samples to its own records file (resumable: resubmitting a failed
# task continues where it stopped). When every task has finished, merge:
#
#   sbatch scripts/census-slurm.sh                       # 16 tasks
#   basins merge runs/n6-*.jsonl --json n6.json --catalogue n6-catalogue.json
#
# Every sample draws its start from its own random stream (seed, index), so the
# merged report is bit-identical to one uninterrupted run of the same census.
#SBATCH --job-name=basins-census
#SBATCH --array=0-15
#SBATCH --cpus-per-task=8
#SBATCH --time=24:00:00
#SBATCH --output=runs/%x-%a.log
#SBATCH --requeue

set -euo pipefail
SHARDS=${SLURM_ARRAY_TASK_COUNT:-16}
TASK=${SLURM_ARRAY_TASK_ID:?run this under sbatch, or set SLURM_ARRAY_TASK_ID}
N=${N:-6}
SIZES=${SIZES:-bi}
SAMPLES=${SAMPLES:-1000000}
SEED=${SEED:-1}
PRESET=${PRESET:-reference}
BACKEND=${BACKEND:-auto}       # a GPU node runs the GPU engine; others the CPU engine
BASINS=${BASINS:-basins}

mkdir -p runs
exec "$BASINS" census --n "$N" --sizes "$SIZES" --samples "$SAMPLES" --seed "$SEED" \
  --preset "$PRESET" --backend "$BACKEND" --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "$TASK/$SHARDS" --records "runs/n$N-$TASK.jsonl"
