#!/bin/bash
# Submits a quadmc campaign to Slurm: a job array with one shard per task (campaign.sbatch) and a
# merge job (merge.sbatch) that starts when every task has succeeded. Prints both job ids.
#
#   deploy/slurm/submit.sh <campaign.toml> [shards [indices]] [-- sbatch options for the shards]
#
#   deploy/slurm/submit.sh campaigns/payload_robustness.toml            # one shard per chunk
#   deploy/slurm/submit.sh campaigns/payload_robustness.toml 4 -- --cpus-per-task=16 --partition=long
#   deploy/slurm/submit.sh campaigns/payload_robustness.toml 4 2,3      # shards 2 and 3 again, then merge
#
# shards defaults to the campaign's chunk count (`quadmc plan`); indices (sbatch --array syntax)
# default to all of 0..shards-1. Resubmitting indices resumes exactly those shards (--resume keeps
# their finished chunks) and queues a new merge. When a shard fails, the pending merge job is
# cancelled (--kill-on-invalid-dep) rather than left waiting forever.
#
# QUADMC (the binary, on a path every node sees) and QUADMC_REPORTS (default: reports) reach the
# jobs through the environment; outputs are relative to the directory this is run from.
set -euo pipefail

usage="usage: $0 <campaign.toml> [shards [indices]] [-- sbatch options for the shards]"
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
CAMPAIGN=${1:?$usage}
shift
SHARDS=
INDICES=
if [ $# -gt 0 ] && [ "$1" != -- ]; then SHARDS=$1; shift; fi
if [ $# -gt 0 ] && [ "$1" != -- ]; then INDICES=$1; shift; fi
if [ $# -gt 0 ]; then
  [ "$1" = -- ] || { echo "$usage" >&2; exit 2; }
  shift
fi
QUADMC=${QUADMC:-quadmc}
REPORTS=${QUADMC_REPORTS:-reports}

plan=$("$QUADMC" plan "$CAMPAIGN" ${SHARDS:+--shards "$SHARDS"})
name=$(sed -n 's/^name=//p' <<<"$plan")
shards=$(sed -n 's/^shards=//p' <<<"$plan")
INDICES=${INDICES:-$(sed -n 's/^array=//p' <<<"$plan")}

# --parsable prints "id" or "id;cluster".
array_job=$(sbatch --parsable --array="$INDICES" "$@" "$here/campaign.sbatch" "$CAMPAIGN" "$shards")
array_job=${array_job%%;*}
merge_job=$(sbatch --parsable --dependency="afterok:$array_job" --kill-on-invalid-dep=yes \
  "$here/merge.sbatch" "$CAMPAIGN" "$shards")
merge_job=${merge_job%%;*}

echo "array job $array_job: shards $INDICES (of $shards) of campaign $name -> $REPORTS/shards/$name/shard-K"
echo "merge job $merge_job: after every task of $array_job succeeds -> $REPORTS/$name"
