#!/bin/bash
# A quadmc campaign as a Slurm job array: one shard per array task, then one merge job.
#
#   sbatch --array=0-7 deploy/slurm/campaign.sbatch campaigns/payload_robustness.toml
#   # when the array has finished (or chain it with --dependency=afterok:<array job id>):
#   quadmc merge reports/shards/payload_robustness/shard-* --out reports/payload_robustness
#
# Use at most as many tasks as the campaign has chunks (samples / chunk_size, rounded up: 2000 / 250
# = 8 here); a shard without chunks is refused with exit code 2 rather than run empty.
# Every shard runs a disjoint, contiguous range of chunks; the per-sample random streams depend only
# on (master seed, sample index), so the merged samples.parquet is the same, row for row, as a
# single-machine run. A task that is preempted or fails can be resubmitted with the same index and
# --resume: it keeps the chunks it had already finished.
#
#SBATCH --job-name=quadmc
#SBATCH --cpus-per-task=8
#SBATCH --mem=2G
#SBATCH --time=02:00:00
#SBATCH --output=quadmc-%A_%a.log
set -euo pipefail

CAMPAIGN=${1:?usage: sbatch --array=0-(N-1) campaign.sbatch <campaign.toml>}
NAME=$(basename "$CAMPAIGN" .toml)
K=${SLURM_ARRAY_TASK_ID:?run as a job array}
N=${SLURM_ARRAY_TASK_COUNT:?run as a job array}
OUT=reports/shards/$NAME/shard-$K
QUADMC=${QUADMC:-quadmc}   # a release build: cargo build --release, then target/release/quadmc

"$QUADMC" run "$CAMPAIGN" --shard "$K/$N" --threads "${SLURM_CPUS_PER_TASK:-1}" --out "$OUT" --resume
