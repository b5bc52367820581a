#!/usr/bin/env bash
# Rare-event estimates of a controller's failure probability under the default requirement
# (docs/analysis.md): for seeds 1-10, `quadmc estimate` by subset simulation and by importance
# sampling, each with its estimate, 95% interval and simulations. Not a timing: the numbers are
# the same on any machine.
#   [OUT=DIR] benches/rare_events.sh [CAMPAIGN] [CONTROLLER]
#   (default: campaigns/payload_robustness.toml, mrac; a few minutes on two cores)
set -euo pipefail
cd "$(dirname "$0")/.."
campaign=${1:-campaigns/payload_robustness.toml}
controller=${2:-mrac}
cargo build --release -q
# OUT=DIR keeps every estimate's folder there.
if [ -n "${OUT:-}" ]; then out=$OUT; mkdir -p "$out"; else out=$(mktemp -d); trap 'rm -rf "$out"' EXIT; fi
printf '%-11s %-5s %s\n' method seed result
for method in subset importance; do
  for seed in 1 2 3 4 5 6 7 8 9 10; do
    text=$("${CARGO_TARGET_DIR:-target}/release/quadmc" estimate "$campaign" --controller "$controller" \
      --method "$method" --seed "$seed" --force --out "$out/$method-$seed" 2>/dev/null)
    claim=$(head -1 <<<"$text")
    sims=$(sed -n 's/^\([0-9]*\) simulations;.*/\1/p' <<<"$text")
    printf '%-11s %-5s %s; %s simulations\n' "$method" "$seed" "$claim" "$sims"
  done
done
