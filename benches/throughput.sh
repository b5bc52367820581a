#!/usr/bin/env bash
# Whole-process throughput, for each kernel this CPU runs: `quadmc run` of motor_faults with 500
# samples on one thread and of the default campaign on every core, timed by the kernel's own
# clock for the simulation phase and by /usr/bin/time (user + sys) for the whole process; then
# `quadmc report` of the same folder alone. Prints simulations per CPU-second of the whole
# process, simulations per second of the simulation phase, and the report's CPU-seconds.
#   benches/throughput.sh            (a few minutes on two cores; QUADMC_BIN to time another binary)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${QUADMC_BIN:-}" ]; then
  cargo build --release -q
  QUADMC_BIN="${CARGO_TARGET_DIR:-target}/release/quadmc"
fi
[ -x /usr/bin/time ] || { echo "needs /usr/bin/time (GNU time)" >&2; exit 2; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
kernels=(scalar)
grep -qw avx2 /proc/cpuinfo && kernels+=(avx2)
grep -qw avx512f /proc/cpuinfo && kernels+=(avx512)
model=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -1)
echo "machine: $model, $(nproc) cores; binary: $QUADMC_BIN"
# sims_per_cpu_s: the whole `quadmc run` (simulations, outputs, figures, report) per CPU-second;
# sim_per_s: the simulation phase alone; report_cpu_s: `quadmc report` of the same folder.
printf '%-30s %-7s %6s %8s %8s %15s %10s %13s\n' campaign kernel sims wall_s cpu_s sims_per_cpu_s sim_per_s report_cpu_s
for spec in "motor_faults --set campaign.samples=500 --threads 1" "payload_robustness"; do
  read -r name args <<<"$spec"
  for k in "${kernels[@]}"; do
    dir="$out/$name-$k"
    # shellcheck disable=SC2086
    /usr/bin/time -f '%e %U %S' -o "$out/time" "$QUADMC_BIN" run "campaigns/$name.toml" $args \
      --kernel "$k" --out "$dir" >"$out/stdout" 2>/dev/null
    read -r wall user sys <"$out/time"
    line=$(grep -E '^[0-9]+ samples x [0-9]+ controllers: ' "$out/stdout")
    sims=$(sed -E 's/.*: ([0-9]+) simulations in .*/\1/' <<<"$line")
    sim_rate=$(sed -E 's/.* s, ([0-9]+) simulations\/s .*/\1/' <<<"$line")
    /usr/bin/time -f '%U %S' -o "$out/rtime" "$QUADMC_BIN" report "$dir" >/dev/null 2>&1
    read -r ruser rsys <"$out/rtime"
    awk -v n="$name${args:+ (500, 1 thread)}" -v k="$k" -v s="$sims" -v w="$wall" -v u="$user" -v y="$sys" \
      -v r="$sim_rate" -v ru="$ruser" -v rs="$rsys" 'BEGIN {
        cpu = u + y
        printf "%-30s %-7s %6d %8.2f %8.2f %15.1f %10d %13.2f\n", n, k, s, w, cpu, s / cpu, r, ru + rs
      }'
  done
done
