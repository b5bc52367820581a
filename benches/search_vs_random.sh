#!/usr/bin/env bash
# Worst-case search against random sampling (docs/analysis.md): for seeds 1-10, `quadmc search`
# (CMA-ES) spends BUDGET simulations and draws as many random samples of the campaign from the
# same seed; the table gives, for each, the search's own lowest margin and the simulation of its
# first failure (margin <= 0), the same for the random samples, and counts the seeds where the
# search found a failure and where it ended at or below the random samples. Not a timing: the
# numbers are the same on any machine.
#   benches/search_vs_random.sh [CAMPAIGN] [CONTROLLER] [BUDGET]
#   (default: campaigns/payload_robustness.toml, its default requirement, mrac, 300)
set -euo pipefail
cd "$(dirname "$0")/.."
campaign=${1:-campaigns/payload_robustness.toml}
controller=${2:-mrac}
budget=${3:-300}
cargo build --release -q
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '%-5s %-14s %-20s %-14s %-20s\n' seed search_lowest search_first_fail random_lowest random_first_fail
found=0
not_worse=0
for seed in 1 2 3 4 5 6 7 8 9 10; do
  text=$("${CARGO_TARGET_DIR:-target}/release/quadmc" search "$campaign" --controller "$controller" \
    --budget "$budget" --seed "$seed" --no-plots --out "$out/$seed" 2>/dev/null)
  s_low=$(sed -n 's/^search: lowest margin \([^,]*\),.*/\1/p' <<<"$text")
  s_first=$(sed -n 's/^search: .*the first at simulation \([0-9]*\).*/\1/p' <<<"$text")
  r_low=$(sed -n 's/^random samples: lowest margin \([^,]*\),.*/\1/p' <<<"$text")
  r_first=$(sed -n 's/^random samples: .*the first at simulation \([0-9]*\).*/\1/p' <<<"$text")
  printf '%-5s %-14s %-20s %-14s %-20s\n' "$seed" "$s_low" "${s_first:-none}" "$r_low" "${r_first:-none}"
  grep -E '^(after|the lowest margin is|the search went)' <<<"$text" | sed 's/^/      /' || true
  if [ -n "$s_first" ]; then found=$((found + 1)); fi
  if awk -v a="$s_low" -v b="$r_low" 'BEGIN { exit !(a <= b) }'; then not_worse=$((not_worse + 1)); fi
done
echo "$campaign, $controller, budget $budget: the search found a failure in $found of 10 seeds and ended at or below as many random samples in $not_worse of 10"
