//! A measured channel group of K values (K = 3 for position, attitude, rates, velocity, specific
//! force; 1 for altitude): constant bias, white noise, zero-order hold at a sample rate that is a
//! whole number of simulation steps, and a transport delay of a whole number of steps.
//!
//! # Definition
//! With y(k) the true signal at step k (t_k = k dt), m >= 1 the sample period in steps (f_s = 1/(m dt))
//! and d the delay in steps (0 <= d <= D_MAX = 255), at step k:
//!
//!   k_s    = m floor(k/m)                           the newest sample instant,
//!   y_m(k) = (y(k_s - d) + b) + sigma n(k_s)         component by component,
//!   y(j)   = y(0) for j < 0                          (the vehicle was at its initial state before t = 0,
//!                                                    so a delayed sensor reports it, not zero or garbage).
//!
//! n(k_s) is a vector of K standard normals drawn once per sample instant, so a held sample keeps
//! its noise. Order of operations: the delayed value first, then + b, then + sigma n, each component
//! as written (left to right). A component with b = 0 and sigma = 0 is passed through unchanged,
//! bit for bit (y + 0 would turn -0.0 into +0.0).
//!
//! # Draws
//! Exactly K normals per sample instant, in component order, whatever sigma is (a zero sigma still
//! consumes its normal), from the sensor's own stream ([`crate::numerics::gauss::stream`] of (sample seed,
//! process id)): the normals of the j-th sample instant (k_s = j m) are draws jK .. jK + K - 1 of
//! that stream, a function of (sample, process, step) alone, never of other processes, lanes or
//! threads. A run of N steps consumes K ceil(N/m) normals.
//!
//! # Defaults
//! b = 0, sigma = 0, m = 1, d = 0: the measurement is the true signal, bit for bit.

// Validation is written `!(x >= 0.0)` on purpose: it rejects NaN, which `x < 0.0` lets through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::model::wind::WindError;
use crate::numerics::gauss::NormalStream;
use crate::numerics::real::{MAX_LANES, Mask, Real};

/// The largest transport delay, in steps.
pub const D_MAX: u32 = 255;
/// Ring buffer capacity: d + 1 <= 256 values are needed.
const RING: usize = 256;

/// The configuration of one channel group, fixed for a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorConfig<const K: usize> {
    /// Constant bias b per component (units of the signal).
    pub bias: [f64; K],
    /// Noise standard deviation sigma per component and sample (>= 0).
    pub sigma: [f64; K],
    /// Sample period m in simulation steps (>= 1).
    pub period_steps: u32,
    /// Transport delay d in simulation steps (0..=D_MAX).
    pub delay_steps: u32,
}

impl<const K: usize> Default for SensorConfig<K> {
    fn default() -> Self {
        Self::ideal()
    }
}

impl<const K: usize> SensorConfig<K> {
    /// The ideal sensor: no bias, no noise, every step, no delay.
    pub const fn ideal() -> Self {
        Self {
            bias: [0.0; K],
            sigma: [0.0; K],
            period_steps: 1,
            delay_steps: 0,
        }
    }

    /// Validates: bias finite, sigma finite and >= 0, m >= 1, d <= D_MAX.
    pub fn new(bias: [f64; K], sigma: [f64; K], period_steps: u32, delay_steps: u32) -> Result<Self, WindError> {
        for b in bias {
            if !b.is_finite() {
                return Err(WindError::new("sensor bias", b, "must be finite"));
            }
        }
        for s in sigma {
            if !(s.is_finite() && s >= 0.0) {
                return Err(WindError::new(
                    "sensor noise standard deviation",
                    s,
                    "must be finite and >= 0",
                ));
            }
        }
        if period_steps < 1 {
            return Err(WindError::new("sensor sample period (steps)", 0.0, "must be >= 1"));
        }
        if delay_steps > D_MAX {
            return Err(WindError::new(
                "sensor delay (steps)",
                f64::from(delay_steps),
                "must be <= 255",
            ));
        }
        Ok(Self {
            bias,
            sigma,
            period_steps,
            delay_steps,
        })
    }

    /// From a sample rate (Hz) and a delay (s) at simulation step dt (s): the sample period 1/f_s
    /// must be a whole number m >= 1 of steps and the delay a whole number d <= 255 of steps, each to
    /// a relative 1e-9 (so 1/(400 Hz) at dt = 1/2000 s is accepted despite rounding); otherwise an
    /// error, never a silent rounding.
    pub fn from_times(
        bias: [f64; K],
        sigma: [f64; K],
        sample_rate_hz: f64,
        delay_s: f64,
        dt: f64,
    ) -> Result<Self, WindError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(WindError::new("time step (s)", dt, "must be finite and > 0"));
        }
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(WindError::new(
                "sensor sample rate (Hz)",
                sample_rate_hz,
                "must be finite and > 0",
            ));
        }
        let mf = 1.0 / (sample_rate_hz * dt);
        let m = libm::round(mf);
        if !(m >= 1.0 && m <= f64::from(u32::MAX) && (mf - m).abs() <= 1e-9 * m) {
            return Err(WindError::new(
                "sensor sample period / time step",
                mf,
                "must be a whole number >= 1 of simulation steps",
            ));
        }
        if !(delay_s.is_finite() && delay_s >= 0.0) {
            return Err(WindError::new("sensor delay (s)", delay_s, "must be finite and >= 0"));
        }
        let df = delay_s / dt;
        let d = libm::round(df);
        if !((df - d).abs() <= 1e-9 * d.max(1.0) && d <= f64::from(D_MAX)) {
            return Err(WindError::new(
                "sensor delay / time step",
                df,
                "must be a whole number of steps, 0..=255",
            ));
        }
        Self::new(bias, sigma, m as u32, d as u32)
    }
}

/// One channel group's measurement process over a run.
#[derive(Clone, Debug)]
pub struct Sensor<const K: usize> {
    cfg: SensorConfig<K>,
    /// True components passed through unchanged (b = 0 and sigma = 0).
    exact: [bool; K],
    ring: [[f64; K]; RING],
    /// Index of the next step.
    k: u64,
    /// Steps until the next sample instant (0: the next step is one).
    until_sample: u32,
    held: [f64; K],
}

impl<const K: usize> Sensor<K> {
    /// A sensor at step 0.
    pub fn new(cfg: SensorConfig<K>) -> Self {
        let exact = core::array::from_fn(|i| cfg.bias[i] == 0.0 && cfg.sigma[i] == 0.0);
        Self {
            cfg,
            exact,
            ring: [[0.0; K]; RING],
            k: 0,
            until_sample: 0,
            held: [0.0; K],
        }
    }

    /// The configuration.
    pub fn config(&self) -> &SensorConfig<K> {
        &self.cfg
    }

    /// Index of the next step.
    pub fn step_index(&self) -> u64 {
        self.k
    }

    /// Whether the next step is a sample instant (and so uses K normals).
    #[inline]
    pub fn is_sample_instant(&self) -> bool {
        self.until_sample == 0
    }

    /// Step k: records the true signal y(k) and returns the measurement y_m(k). `normals` (K standard
    /// normals) are used only at a sample instant ([`Sensor::is_sample_instant`]); at other steps
    /// they are ignored and the held sample is returned.
    #[inline]
    pub fn step(&mut self, y: &[f64; K], normals: &[f64; K]) -> [f64; K] {
        let k = self.k;
        let delayed = self.cfg.delay_steps > 0;
        // Without a delay the ring is never read: y(k - 0) is y(k).
        if delayed {
            if k == 0 {
                // y(j) = y(0) for j < 0.
                self.ring = [*y; RING];
            } else {
                self.ring[(k as usize) & (RING - 1)] = *y;
            }
        }
        if self.until_sample == 0 {
            let src = if delayed {
                self.ring[(k.wrapping_sub(u64::from(self.cfg.delay_steps)) as usize) & (RING - 1)]
            } else {
                *y
            };
            for i in 0..K {
                self.held[i] = if self.exact[i] {
                    src[i]
                } else {
                    (src[i] + self.cfg.bias[i]) + self.cfg.sigma[i] * normals[i]
                };
            }
            self.until_sample = self.cfg.period_steps;
        }
        self.until_sample -= 1;
        self.k = k + 1;
        self.held
    }

    /// Step k, drawing the K normals from `normals` only at a sample instant.
    #[inline]
    pub fn step_drawing(&mut self, y: &[f64; K], normals: &mut NormalStream) -> [f64; K] {
        let n = if self.is_sample_instant() {
            normals.array::<K>()
        } else {
            [0.0; K]
        };
        self.step(y, &n)
    }
}

/// One channel group's sensors in every lane of the batched kernel: [`Sensor::step_drawing`]'s
/// operations on each lane, in the same order, so each lane's measurement has the bits the scalar
/// sensor gives its run. Each lane holds its own run's configuration, noise stream and age (steps
/// since the run started); a lane without a sensor passes its true signal through unchanged.
#[derive(Clone)]
pub struct SensorLanes<T: Real, const K: usize> {
    bias: [T; K],
    sigma: [T; K],
    /// 1.0 where a component passes through unchanged (b = 0 and sigma = 0).
    exact: [T; K],
    period: T,
    /// Steps until each lane's next sample instant (0: this step is one).
    until: T,
    held: [T; K],
    delay: [u32; MAX_LANES],
    /// Steps each lane's run has flown (saturating: only compared with delays <= 255).
    age: [u32; MAX_LANES],
    normals: [Option<NormalStream>; MAX_LANES],
    /// The true signals of the last [`RING`] steps, indexed by this bank's step: allocated when a
    /// lane first has a delay (a lane's own history is the last `age` slots, so a run started in
    /// a lane reads its y(0) until its delay has elapsed, as [`Sensor`] does).
    ring: Option<Box<[[T; K]; RING]>>,
    j: usize,
}

impl<T: Real, const K: usize> Default for SensorLanes<T, K> {
    fn default() -> Self {
        Self {
            bias: [T::zero(); K],
            sigma: [T::zero(); K],
            exact: [T::splat(1.0); K],
            period: T::splat(1.0),
            until: T::zero(),
            held: [T::zero(); K],
            delay: [0; MAX_LANES],
            age: [0; MAX_LANES],
            normals: std::array::from_fn(|_| None),
            ring: None,
            j: 0,
        }
    }
}

impl<T: Real, const K: usize> SensorLanes<T, K> {
    /// Puts a run's sensor (or none: the true signal) into lane `i`, at the run's step 0.
    pub fn load(&mut self, i: usize, sensor: Option<(SensorConfig<K>, NormalStream)>) {
        let (cfg, normals) = match sensor {
            Some((cfg, n)) => (cfg, Some(n)),
            None => (SensorConfig::ideal(), None),
        };
        for c in 0..K {
            self.bias[c].set_lane(i, cfg.bias[c]);
            self.sigma[c].set_lane(i, cfg.sigma[c]);
            let exact = cfg.bias[c] == 0.0 && cfg.sigma[c] == 0.0;
            self.exact[c].set_lane(i, if exact { 1.0 } else { 0.0 });
            self.held[c].set_lane(i, 0.0);
        }
        self.period.set_lane(i, f64::from(cfg.period_steps));
        self.until.set_lane(i, 0.0);
        self.delay[i] = cfg.delay_steps;
        self.age[i] = 0;
        self.normals[i] = normals;
        if cfg.delay_steps > 0 && self.ring.is_none() {
            self.ring = Some(Box::new([[T::zero(); K]; RING]));
        }
    }

    /// Step of every lane: records the true signals `y` and returns the measurements.
    #[inline(always)]
    pub fn step(&mut self, y: &[T; K]) -> [T; K] {
        let slot = self.j & (RING - 1);
        if let Some(ring) = &mut self.ring {
            ring[slot] = *y;
        }
        let sample = self.until.le(T::zero());
        if sample.any() {
            let src = match &self.ring {
                None => *y,
                Some(ring) => std::array::from_fn(|c| {
                    let mut v = [0.0; MAX_LANES];
                    for (i, v) in v.iter_mut().enumerate().take(T::LANES) {
                        let back = self.delay[i].min(self.age[i]) as usize;
                        *v = ring[self.j.wrapping_sub(back) & (RING - 1)][c].lane(i);
                    }
                    T::from_lanes(&v[..T::LANES])
                }),
            };
            let mut n = [[0.0; MAX_LANES]; K];
            for (i, normals) in self.normals.iter_mut().enumerate().take(T::LANES) {
                if let Some(s) = normals
                    && sample.lane(i)
                {
                    for (n, d) in n.iter_mut().zip(s.array::<K>()) {
                        n[i] = d;
                    }
                }
            }
            for c in 0..K {
                let v = (src[c] + self.bias[c]) + self.sigma[c] * T::from_lanes(&n[c][..T::LANES]);
                let m = T::select(self.exact[c].gt(T::zero()), src[c], v);
                self.held[c] = T::select(sample, m, self.held[c]);
            }
            self.until = T::select(sample, self.period, self.until);
        }
        self.until -= T::splat(1.0);
        self.j = self.j.wrapping_add(1);
        for a in &mut self.age[..T::LANES] {
            *a = a.saturating_add(1);
        }
        self.held
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::numerics::gauss::NormalStream;

    /// A deterministic, bit-rich true signal (3 components), including -0.0 and a subnormal.
    fn truth(k: u64) -> [f64; 3] {
        let t = k as f64 * 1e-3;
        match k {
            5 => [-0.0, 0.0, f64::MIN_POSITIVE / 8.0],
            _ => [
                libm::sin(3.1 * t) * 12.345,
                libm::cos(0.7 * t) - 0.3,
                t * t * 1e-7 - 1e5,
            ],
        }
    }

    fn same_bits(a: &[f64; 3], b: &[f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    #[test]
    fn defaults_are_the_true_signal_bit_for_bit() {
        let mut s = Sensor::<3>::new(SensorConfig::default());
        let mut n = NormalStream::for_process(1, 1);
        for k in 0..5000 {
            let y = truth(k);
            let m = s.step_drawing(&y, &mut n);
            assert!(same_bits(&m, &y), "k = {k}: {m:?} vs {y:?}");
        }
    }

    #[test]
    fn delay_is_an_exact_shift() {
        for d in [1u32, 7, 100, 255] {
            let cfg = SensorConfig::new([0.25, -1.0, 0.0], [0.0; 3], 1, d).unwrap();
            let mut undelayed = Sensor::<3>::new(SensorConfig { delay_steps: 0, ..cfg });
            let mut delayed = Sensor::<3>::new(cfg);
            let zeros = [0.0; 3];
            let ref_out: Vec<[f64; 3]> = (0..3000).map(|k| undelayed.step(&truth(k), &zeros)).collect();
            for k in 0..3000u64 {
                let m = delayed.step(&truth(k), &zeros);
                // Before the delay has elapsed: the initial state, y(0) (+ bias).
                let want = if k < u64::from(d) {
                    ref_out[0]
                } else {
                    ref_out[(k - u64::from(d)) as usize]
                };
                assert!(same_bits(&m, &want), "d = {d}, k = {k}");
            }
        }
    }

    #[test]
    fn zero_order_hold_is_exact() {
        for m in [1u32, 2, 5, 10, 333] {
            let cfg = SensorConfig::new([0.0; 3], [0.0; 3], m, 0).unwrap();
            let mut s = Sensor::<3>::new(cfg);
            for k in 0..4000u64 {
                let got = s.step(&truth(k), &[0.0; 3]);
                let ks = u64::from(m) * (k / u64::from(m));
                assert!(same_bits(&got, &truth(ks)), "m = {m}, k = {k}");
                assert_eq!(s.is_sample_instant(), (k + 1) % u64::from(m) == 0);
            }
        }
    }

    #[test]
    fn hold_and_delay_combine_as_defined() {
        let (m, d) = (4u32, 10u32);
        let b = [0.5, -2.0, 3.0];
        let mut s = Sensor::<3>::new(SensorConfig::new(b, [0.0; 3], m, d).unwrap());
        for k in 0..500u64 {
            let got = s.step(&truth(k), &[0.0; 3]);
            let ks = u64::from(m) * (k / u64::from(m));
            let src = truth(ks.saturating_sub(u64::from(d)));
            let want: [f64; 3] = core::array::from_fn(|i| src[i] + b[i]);
            assert!(same_bits(&got, &want), "k = {k}");
        }
    }

    #[test]
    fn bias_is_exact() {
        let b = [1e-3, -7.5, 123.0];
        let mut s = Sensor::<3>::new(SensorConfig::new(b, [0.0; 3], 1, 0).unwrap());
        for k in 0..1000 {
            let y = truth(k);
            let got = s.step(&y, &[9.0; 3]);
            for i in 0..3 {
                assert_eq!(got[i].to_bits(), (y[i] + b[i]).to_bits());
            }
        }
    }

    /// d = 0, m = 1: true signal + bias + sigma n(k), with n(k) the k-th triple of the sensor's stream.
    #[test]
    fn no_delay_no_hold_is_signal_plus_noise() {
        let (b, sg) = ([0.1, 0.0, -0.2], [0.5, 2.0, 0.0]);
        let mut s = Sensor::<3>::new(SensorConfig::new(b, sg, 1, 0).unwrap());
        let mut draws = NormalStream::for_process(42, 17);
        let mut replay = NormalStream::for_process(42, 17);
        for k in 0..2000 {
            let y = truth(k);
            let got = s.step_drawing(&y, &mut draws);
            let n = replay.array::<3>();
            for i in 0..3 {
                let want = if b[i] == 0.0 && sg[i] == 0.0 {
                    y[i]
                } else {
                    (y[i] + b[i]) + sg[i] * n[i]
                };
                assert_eq!(got[i].to_bits(), want.to_bits(), "k = {k}, component {i}");
            }
        }
    }

    /// Wilson-Hilferty chi-square quantile.
    fn chi2_quantile(nu: f64, z: f64) -> f64 {
        nu * (1.0 - 2.0 / (9.0 * nu) + z * (2.0 / (9.0 * nu)).sqrt()).powi(3)
    }

    /// Cornish-Fisher Student t quantile (error O(nu^-3), 1e-12 at nu = 1e5).
    fn t_quantile(nu: f64, z: f64) -> f64 {
        z + (z.powi(3) + z) / (4.0 * nu) + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * nu * nu)
    }

    /// Noise over 1e5 sample instants, with a hold of 3 steps (so 3e5 steps): 99.9 % t-interval of
    /// the mean contains 0 and 99.9 % chi-square interval of the variance contains sigma², per
    /// component; every held step repeats its sample's noise.
    #[test]
    fn noise_mean_and_variance() {
        let z = 3.290_526_731_491_926;
        let (b, sg) = ([0.3, -1.0, 0.0], [0.02, 1.5, 4.0]);
        let m = 3u32;
        let mut s = Sensor::<3>::new(SensorConfig::new(b, sg, m, 2).unwrap());
        let mut draws = NormalStream::for_process(8, 8);
        let y = [10.0, -20.0, 0.5];
        let n = 100_000usize;
        let mut e = vec![[0.0; 3]; n];
        for j in 0..n {
            for r in 0..m {
                let got = s.step_drawing(&y, &mut draws);
                let err: [f64; 3] = core::array::from_fn(|i| got[i] - (y[i] + b[i]));
                if r == 0 {
                    e[j] = err;
                } else {
                    assert!(same_bits(&err, &e[j]), "held sample {j} changed at step {r}");
                }
            }
        }
        let nu = (n - 1) as f64;
        for i in 0..3 {
            let mean = e.iter().map(|v| v[i]).sum::<f64>() / n as f64;
            let s2 = e.iter().map(|v| (v[i] - mean).powi(2)).sum::<f64>() / nu;
            let half = t_quantile(nu, z) * (s2 / n as f64).sqrt();
            assert!(mean.abs() < half, "component {i}: mean {mean} not within ±{half}");
            let (lo, hi) = (nu * s2 / chi2_quantile(nu, z), nu * s2 / chi2_quantile(nu, -z));
            let v = sg[i] * sg[i];
            assert!(lo < v && v < hi, "component {i}: sigma² {v} outside [{lo}, {hi}]");
        }
    }

    /// The draws depend only on (sample, process, step): a sensor's noise is the same whether
    /// another process draws in between or not, and whatever the sigma of the other components.
    #[test]
    fn draws_depend_only_on_sample_process_step() {
        let run = |sigma: [f64; 3], interleave: bool| {
            let mut s = Sensor::<3>::new(SensorConfig::new([0.0; 3], sigma, 2, 3).unwrap());
            let mut mine = NormalStream::for_process(5, 100);
            let mut other = NormalStream::for_process(5, 101);
            (0..1000)
                .map(|k| {
                    if interleave {
                        let _ = other.array::<7>();
                    }
                    s.step_drawing(&truth(k), &mut mine)[0]
                })
                .collect::<Vec<f64>>()
        };
        let a = run([1.0, 1.0, 1.0], false);
        assert_eq!(a, run([1.0, 1.0, 1.0], true));
        assert_eq!(a, run([1.0, 0.0, 5.0], false));
    }

    #[test]
    fn validation() {
        assert!(SensorConfig::<1>::new([0.0], [-1.0], 1, 0).is_err());
        assert!(SensorConfig::<1>::new([f64::NAN], [0.0], 1, 0).is_err());
        assert!(SensorConfig::<1>::new([0.0], [0.0], 0, 0).is_err());
        assert!(SensorConfig::<1>::new([0.0], [0.0], 1, 256).is_err());
        assert!(SensorConfig::<1>::new([0.0], [0.0], 1, 255).is_ok());
        let dt = 1.0 / 2000.0;
        let c = SensorConfig::<3>::from_times([0.0; 3], [0.0; 3], 400.0, 0.0125, dt).unwrap();
        assert_eq!((c.period_steps, c.delay_steps), (5, 25));
        let c = SensorConfig::<1>::from_times([0.0], [0.0], 1000.0, 0.0, 1e-3).unwrap();
        assert_eq!((c.period_steps, c.delay_steps), (1, 0));
        // 300 Hz at 1 ms: 3.33 steps. 3 kHz: faster than the simulation. Delays off the grid or too long.
        assert!(SensorConfig::<1>::from_times([0.0], [0.0], 300.0, 0.0, 1e-3).is_err());
        assert!(SensorConfig::<1>::from_times([0.0], [0.0], 3000.0, 0.0, 1e-3).is_err());
        assert!(SensorConfig::<1>::from_times([0.0], [0.0], 100.0, 0.0105, 1e-3).is_err());
        assert!(SensorConfig::<1>::from_times([0.0], [0.0], 100.0, 0.256, 1e-3).is_err());
        assert!(SensorConfig::<1>::from_times([0.0], [0.0], 100.0, -0.001, 1e-3).is_err());
    }

    /// An altitude channel (K = 1) works the same way.
    #[test]
    fn single_component_group() {
        let mut s = Sensor::<1>::new(SensorConfig::new([0.5], [0.0], 2, 1).unwrap());
        let out: Vec<f64> = (0..6).map(|k| s.step(&[k as f64], &[0.0])[0]).collect();
        // k_s = 0,0,2,2,4,4; y(k_s - 1) = y(0), y(0), y(1), y(1), y(3), y(3).
        assert_eq!(out, vec![0.5, 0.5, 1.5, 1.5, 3.5, 3.5]);
    }

    /// Every lane of the lane-wise sensors gives its run the bits of the scalar sensor: lanes with
    /// different noise, bias, rates and delays, an ideal lane, and a lane that starts a new run
    /// mid-way (its delay reads the new run's y(0), not the old run's history).
    #[test]
    fn lanes_give_each_run_the_scalar_sensor_bits() {
        use crate::numerics::real::{Portable, Real, Wide};
        type W = Wide<4, Portable>;
        let cfgs = [
            Some(SensorConfig::new([0.1, -0.2, 0.0], [0.5, 0.0, 2.0], 1, 0).unwrap()),
            Some(SensorConfig::new([0.0; 3], [0.3; 3], 4, 2).unwrap()),
            None,
            Some(SensorConfig::new([1.0, 0.0, -0.5], [0.0, 0.1, 0.0], 3, 255).unwrap()),
        ];
        let restart_at = 700u64;
        let restart_cfg = SensorConfig::new([0.0, 0.25, 0.0], [0.2; 3], 5, 7).unwrap();
        let signal = |lane: usize, run: u64, k: u64| truth(k + 1000 * lane as u64 + 5000 * run);
        let mut lanes = SensorLanes::<W, 3>::default();
        let mut scalar: Vec<Sensor<3>> = Vec::new();
        let mut streams: Vec<NormalStream> = Vec::new();
        for (i, c) in cfgs.iter().enumerate() {
            let c = c.unwrap_or_else(SensorConfig::ideal);
            lanes.load(i, cfgs[i].map(|c| (c, NormalStream::for_process(9, i as u64))));
            scalar.push(Sensor::new(c));
            streams.push(NormalStream::for_process(9, i as u64));
        }
        let mut run = [0u64; 4];
        let mut k = [0u64; 4];
        for step in 0..2000u64 {
            if step == restart_at {
                lanes.load(2, Some((restart_cfg, NormalStream::for_process(9, 42))));
                scalar[2] = Sensor::new(restart_cfg);
                streams[2] = NormalStream::for_process(9, 42);
                run[2] = 1;
                k[2] = 0;
            }
            let y: [[f64; 3]; 4] = std::array::from_fn(|i| signal(i, run[i], k[i]));
            let yw: [W; 3] = std::array::from_fn(|c| W::from_lanes(&y.map(|v| v[c])));
            let m = lanes.step(&yw);
            for i in 0..4 {
                let want = scalar[i].step_drawing(&y[i], &mut streams[i]);
                let got = [m[0].lane(i), m[1].lane(i), m[2].lane(i)];
                assert!(same_bits(&got, &want), "step {step}, lane {i}: {got:?} vs {want:?}");
            }
            k.iter_mut().for_each(|k| *k += 1);
        }
    }
}
