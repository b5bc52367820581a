"""The tables of docs/model.md §7.5 from a finished wind_and_sensing run:

    quadmc run campaigns/wind_and_sensing.toml
    python3 docs/scripts/wind_table.py reports/wind_and_sensing/samples.parquet

Per controller and turbulence level (w20: light 7.72, moderate 15.43, severe 23.15 m/s): the
vehicles flown, how many diverged, how many met the campaign's requirement (margin > 0, the
run's robustness margin of docs/analysis.md; a diverged run never meets it), with a 95%
Clopper-Pearson interval, and the median RMSE of z and phi over every vehicle of the level (a
diverged run counts as worse than any completed one: the median is "inf" when half diverged)."""

import math
import sys

import pyarrow.parquet as pq
from scipy.stats import beta

t = pq.read_table(sys.argv[1]).to_pandas()
levels = {7.72: "light", 15.43: "moderate", 23.15: "severe"}


def clopper_pearson(k, n, alpha=0.05):
    lo = 0.0 if k == 0 else beta.ppf(alpha / 2, k, n - k + 1)
    hi = 1.0 if k == n else beta.ppf(1 - alpha / 2, k + 1, n - k)
    return lo, hi


def median_worst(frame, column):
    v = frame[column].where(frame.outcome == "completed", math.inf).sort_values().to_list()
    n = len(v)
    m = v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])
    return "inf" if m == math.inf else f"{m:.4g}"


print("| controller | turbulence | n | diverged | met the requirement (95% CI) | median RMSE z m | median RMSE φ deg |")
print("|---|---|---|---|---|---|---|")
for controller in dict.fromkeys(t.controller):
    for w20, name in levels.items():
        f = t[(t.controller == controller) & ((t.turbulence_w20_m_s - w20).abs() < 1e-9)]
        n = len(f)
        diverged = int((f.outcome == "diverged").sum())
        met = int((f.margin > 0).sum())
        lo, hi = clopper_pearson(met, n)
        print(
            f"| {controller} | {name} | {n} | {diverged} | {met} ({100 * met / n:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]) "
            f"| {median_worst(f, 'rmse_z_m')} | {median_worst(f, 'rmse_phi_deg')} |"
        )
