#!/usr/bin/env bash
# Maximum resident set of flying half of a 1 s campaign (three controllers, --shard 0/2, so no
# summary or report) at 1 000 and 100 000 samples, with each kernel: memory must not grow with the
# sample count. Needs a release build (`cargo build --release`) and GNU time.
#   benches/memory.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin="${QUADMC:-$here/../target/release/quadmc}"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for kernel in batched scalar; do
  for n in 1000 100000; do
    /usr/bin/time -v "$bin" -q run "$here/memory_1s.toml" --kernel "$kernel" \
      --set campaign.samples=$n --shard 0/2 --out "$out/$kernel-$n" 2> "$out/time.txt"
    rss=$(grep "Maximum resident" "$out/time.txt" | awk '{print $NF}')
    wall=$(grep "Elapsed" "$out/time.txt" | awk '{print $NF}')
    echo "$kernel $n samples: max RSS ${rss} kB, wall $wall"
  done
done
