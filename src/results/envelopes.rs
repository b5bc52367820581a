//! Envelopes as Parquet tables: a sparse long table of nonzero histogram counts per controller,
//! channel, time point and bin (one per chunk, summed into `envelopes.parquet`).

use polars::prelude::*;

use crate::model::scenario::Scenario;
use crate::simulation::envelope::{BINS, CHANNELS, Envelope, TIME_POINTS, bin_edges, grid_steps};

/// The envelopes of every controller as a sparse long table: controller, channel, time point,
/// time (s), bin with its error range `[error_low, error_high)` and unit, count (nonzero counts
/// only).
pub fn to_frame(controllers: &[String], envelopes: &[Envelope], scenario: &Scenario) -> PolarsResult<DataFrame> {
    let steps = grid_steps(scenario);
    let (mut ctrl, mut chan, mut tp, mut ts, mut bin, mut count) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut low, mut high, mut unit) = (Vec::new(), Vec::new(), Vec::new());
    for (name, env) in controllers.iter().zip(envelopes) {
        for (c, (cname, _, cunit)) in CHANNELS.iter().enumerate() {
            for (t, &step) in steps.iter().enumerate() {
                for b in 0..BINS + 2 {
                    let k = env.count(c, t, b);
                    if k > 0 {
                        ctrl.push(name.as_str());
                        chan.push(*cname);
                        tp.push(t as u32);
                        ts.push(step as f64 * scenario.dt_s);
                        bin.push(b as u32);
                        let (lo, hi) = bin_edges(c, b);
                        low.push(lo);
                        high.push(hi);
                        unit.push(*cunit);
                        count.push(k);
                    }
                }
            }
        }
    }
    DataFrame::new_infer_height(vec![
        Column::new("controller".into(), ctrl),
        Column::new("channel".into(), chan),
        Column::new("time_point".into(), tp),
        Column::new("t_s".into(), ts),
        Column::new("bin".into(), bin),
        Column::new("error_low".into(), low),
        Column::new("error_high".into(), high),
        Column::new("unit".into(), unit),
        Column::new("count".into(), count),
    ])
}

/// Reads envelopes back from [`to_frame`]'s table, for `controllers` in order; also returns the
/// time of each grid point.
pub fn from_frame(df: &DataFrame, controllers: &[String]) -> PolarsResult<(Vec<Envelope>, Vec<f64>)> {
    let mut envs = vec![Envelope::default(); controllers.len()];
    let mut times = vec![f64::NAN; TIME_POINTS];
    let ctrl = df.column("controller")?.str()?.clone();
    let chan = df.column("channel")?.str()?.clone();
    let tp = df.column("time_point")?.u32()?.clone();
    let ts = df.column("t_s")?.f64()?.clone();
    let bin = df.column("bin")?.u32()?.clone();
    let count = df.column("count")?.u32()?.clone();
    for i in 0..df.height() {
        let (Some(name), Some(cn), Some(t), Some(b), Some(k)) =
            (ctrl.get(i), chan.get(i), tp.get(i), bin.get(i), count.get(i))
        else {
            continue;
        };
        let Some(ci) = controllers.iter().position(|c| c == name) else {
            continue;
        };
        let Some(c) = CHANNELS.iter().position(|(n, _, _)| *n == cn) else {
            continue;
        };
        let (t, b) = (t as usize, b as usize);
        if t < TIME_POINTS && b < BINS + 2 {
            envs[ci].counts[Envelope::at(c, t, b)] += k;
            times[t] = ts.get(i).unwrap_or(f64::NAN);
        }
    }
    Ok((envs, times))
}
