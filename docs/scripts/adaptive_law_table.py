"""The table of docs/model.md §7.4 from a finished adaptive_law_study run:

    quadmc run campaigns/adaptive_law_study.toml
    python3 docs/scripts/adaptive_law_table.py reports/adaptive_law_study/summary.parquet

Per controller: divergence rate with its 95% interval, the paired median RMSE difference against
the LQR per channel with its 95% interval (a diverged run counts as worse than any completed one),
and the medians of the saturation fraction and the motor-command variation. "beats LQR" means the
interval of the median difference lies below 0 on all four channels, the divergence rate is not
significantly higher (McNemar p >= 0.05 or fewer divergences), and the median paired saturation
difference is <= 0."""

import sys

import pyarrow.parquet as pq

t = pq.read_table(sys.argv[1]).to_pandas()
worst = t[t.scope == "diverged_as_worst"]
channels = ["rmse_z_m", "rmse_phi_deg", "rmse_theta_deg", "rmse_psi_deg"]


def row(kind, controller, metric, frame=t):
    r = frame[(frame.kind == kind) & (frame.controller == controller) & (frame.metric == metric)]
    return r.iloc[0] if len(r) else None


def fmt(x):
    return "+inf" if x == float("inf") else ("-inf" if x == float("-inf") else f"{x:+.3g}")


controllers = list(dict.fromkeys(t.controller))
lqr = "lqr"
lqr_div = row("rate", lqr, "divergence_rate")
lqr_sat = row("distribution", lqr, "saturation_fraction", worst)
lqr_var = row("distribution", lqr, "thrust_cmd_variation_n_per_s", worst)
print("| controller | diverged (95% CI) | Δ RMSE z m | Δ φ deg | Δ θ deg | Δ ψ deg | saturated (median) | command variation N/s (median) | beats LQR |")
print("|---|---|---|---|---|---|---|---|---|")
print(
    f"| lqr | {lqr_div.diverged}/{lqr_div.n} ({100 * lqr_div.estimate:.1f}% [{100 * lqr_div.ci_low:.1f}, {100 * lqr_div.ci_high:.1f}]) "
    f"| | | | | {100 * lqr_sat.p50:.1f}% | {lqr_var.p50:.0f} | |"
)
for c in controllers:
    if c == lqr:
        continue
    d = row("rate", c, "divergence_rate")
    cells, better = [], True
    for m in channels:
        p = row("paired", c, m, worst)
        cells.append(f"{fmt(p.p50)} [{fmt(p.p50_ci_low)}, {fmt(p.p50_ci_high)}]")
        better &= p.p50_ci_high < 0
    mc = row("paired", c, "divergence_rate")
    more_div = d.diverged > lqr_div.diverged and mc.p_value < 0.05
    sat = row("distribution", c, "saturation_fraction", worst)
    sat_pair = row("paired", c, "saturation_fraction", worst)
    var = row("distribution", c, "thrust_cmd_variation_n_per_s", worst)
    beats = better and not more_div and sat_pair.p50 <= 0
    print(
        f"| {c} | {d.diverged}/{d.n} ({100 * d.estimate:.1f}% [{100 * d.ci_low:.1f}, {100 * d.ci_high:.1f}]) | "
        + " | ".join(cells)
        + f" | {100 * sat.p50:.1f}% | {var.p50:.0f} | {'yes' if beats else ''} |"
    )
