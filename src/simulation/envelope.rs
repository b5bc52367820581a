//! Time-series envelopes across samples, accumulated while a campaign runs (no trajectories are
//! stored): for each controller, tracked channel (z, phi, theta, psi) and point of a coarse time
//! grid, a histogram of the tracking error y - y_c. Histograms are integer counts, so merging chunks
//! or shards in any order gives identical envelopes; percentiles are read off the cumulative
//! counts with linear interpolation inside a bin.

use crate::model::scenario::Scenario;
use crate::simulation::flight::{GridPoint, Recorder};

/// Channels, their error half-range and units: errors beyond +/- range fall in the end bins.
pub const CHANNELS: [(&str, f64, &str); 4] = [
    ("z", 2.0, "m"),
    ("phi", 30.0, "deg"),
    ("theta", 30.0, "deg"),
    ("psi", 30.0, "deg"),
];
/// Bins across [-range, range]; plus one underflow and one overflow bin.
pub const BINS: usize = 400;
/// Points of the time grid.
pub const TIME_POINTS: usize = 201;

/// Error of channel `c` at a grid point, in the channel's units (m or deg).
fn channel_error(g: &GridPoint<'_>, c: usize) -> f64 {
    let e = g.meas.outputs()[c] - g.y_c[c];
    if c == 0 { e } else { e.to_degrees() }
}

/// Histogram bin (0 = underflow, BINS + 1 = overflow) of an error in channel `c`.
pub fn bin_of(c: usize, e: f64) -> usize {
    let r = CHANNELS[c].1;
    if e.is_nan() {
        return BINS + 1;
    }
    let x = (e + r) / (2.0 * r) * BINS as f64;
    if x < 0.0 {
        0
    } else if x >= BINS as f64 {
        BINS + 1
    } else {
        x as usize + 1
    }
}

/// The error range `[low, high)` of bin `b` of channel `c`, in the channel's units: the end bins
/// reach to -inf and +inf (the overflow bin also holds a NaN error, a diverged state).
pub fn bin_edges(c: usize, b: usize) -> (f64, f64) {
    let r = CHANNELS[c].1;
    let width = 2.0 * r / BINS as f64;
    let edge = |k: usize| -r + k as f64 * width;
    match b {
        0 => (f64::NEG_INFINITY, -r),
        b if b > BINS => (r, f64::INFINITY),
        b => (edge(b - 1), edge(b)),
    }
}

/// Histograms of one controller: counts[channel][time point][bin].
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope {
    pub counts: Vec<u32>,
}

impl Default for Envelope {
    fn default() -> Self {
        Self {
            counts: vec![0; 4 * TIME_POINTS * (BINS + 2)],
        }
    }
}

impl Envelope {
    /// Index of (channel, time point, bin) in `counts`.
    pub fn at(c: usize, t: usize, b: usize) -> usize {
        (c * TIME_POINTS + t) * (BINS + 2) + b
    }

    pub fn count(&self, c: usize, t: usize, b: usize) -> u32 {
        self.counts[Self::at(c, t, b)]
    }

    /// Adds another envelope's counts.
    pub fn merge(&mut self, other: &Envelope) {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
    }

    /// Adds one flight's bins.
    pub fn add(&mut self, flight: &FlightBins) {
        for c in 0..4 {
            for t in 0..flight.reached {
                self.counts[Self::at(c, t, flight.bins[c][t] as usize)] += 1;
            }
        }
    }

    /// Samples flying at time point `t`.
    pub fn total(&self, t: usize) -> u32 {
        (0..BINS + 2).map(|b| self.count(0, t, b)).sum()
    }

    /// The `q`-quantile of channel `c`'s error at time point `t` (NaN with no samples). Values in
    /// the end bins are reported at the range limit.
    pub fn quantile(&self, c: usize, t: usize, q: f64) -> f64 {
        let n = self.total(t);
        if n == 0 {
            return f64::NAN;
        }
        let r = CHANNELS[c].1;
        let width = 2.0 * r / BINS as f64;
        let target = q * n as f64;
        let mut cum = 0.0;
        for b in 0..BINS + 2 {
            let k = self.count(c, t, b) as f64;
            if k > 0.0 && cum + k >= target {
                return match b {
                    0 => -r,
                    b if b == BINS + 1 => r,
                    b => -r + width * ((b - 1) as f64 + ((target - cum) / k).clamp(0.0, 1.0)),
                };
            }
            cum += k;
        }
        r
    }
}

/// The time grid of a scenario: TIME_POINTS points evenly spread from 0 to the duration (every
/// duration/200 s), as integration grid indices.
pub fn grid_steps(scenario: &Scenario) -> [usize; TIME_POINTS] {
    let n = scenario.steps();
    std::array::from_fn(|t| (t * n) / (TIME_POINTS - 1))
}

/// One flight's bin at each time point it reached.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightBins {
    pub bins: [[u16; TIME_POINTS]; 4],
    pub reached: usize,
}

/// Records a flight's bins on the coarse grid.
pub struct EnvelopeRecorder {
    steps: [usize; TIME_POINTS],
    pub flight: FlightBins,
}

impl EnvelopeRecorder {
    pub fn new(scenario: &Scenario) -> Self {
        Self {
            steps: grid_steps(scenario),
            flight: FlightBins {
                bins: [[0; TIME_POINTS]; 4],
                reached: 0,
            },
        }
    }
}

impl Recorder for EnvelopeRecorder {
    /// Only the grid points of the coarse grid (the batched kernel gathers a lane's point only
    /// for these).
    #[inline]
    fn wants(&self, k: usize) -> bool {
        self.flight.reached < TIME_POINTS && k == self.steps[self.flight.reached]
    }

    #[inline]
    fn record(&mut self, g: &GridPoint<'_>) {
        // A scenario of fewer than TIME_POINTS steps maps several grid points to one step.
        while self.flight.reached < TIME_POINTS && g.k == self.steps[self.flight.reached] {
            let t = self.flight.reached;
            for c in 0..4 {
                self.flight.bins[c][t] = bin_of(c, channel_error(g, c)) as u16;
            }
            self.flight.reached += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_cover_the_range_with_end_bins() {
        assert_eq!(bin_of(0, -5.0), 0);
        assert_eq!(bin_of(0, 5.0), BINS + 1);
        assert_eq!(bin_of(0, 0.0), BINS / 2 + 1);
        assert_eq!(bin_of(1, -29.99), 1);
    }

    #[test]
    fn quantiles_of_a_known_histogram() {
        let mut e = Envelope::default();
        // 100 flights at time point 0 with z errors spread uniformly over [-1, 1) m
        for i in 0..100 {
            let mut f = FlightBins {
                bins: [[0; TIME_POINTS]; 4],
                reached: 1,
            };
            let err = -1.0 + 2.0 * (i as f64 + 0.5) / 100.0;
            for c in 0..4 {
                f.bins[c][0] = bin_of(0, err) as u16;
            }
            e.add(&f);
        }
        assert_eq!(e.total(0), 100);
        let w = 2.0 * CHANNELS[0].1 / BINS as f64;
        assert!((e.quantile(0, 0, 0.5)).abs() <= w, "{}", e.quantile(0, 0, 0.5));
        assert!((e.quantile(0, 0, 0.95) - 0.9).abs() <= w + 0.02);
        assert!(e.quantile(0, 1, 0.5).is_nan(), "no samples reached time point 1");
        // merging is addition
        let mut m = e.clone();
        m.merge(&e);
        assert_eq!(m.total(0), 200);
        assert_eq!(m.quantile(0, 0, 0.5), e.quantile(0, 0, 0.5));
    }
}
