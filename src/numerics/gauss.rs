//! Standard-normal draws that give the same bits on every platform.
//!
//! Generator: the 256-layer ziggurat of Marsaglia & Tsang (2000, "The ziggurat method for generating
//! random variables", J. Stat. Softw. 5(8)) over the 64-bit outputs of [`SplitMix64`],
//! with Doornik's (2005, "An improved ziggurat method to generate normal random samples") fix of
//! taking the layer index and the uniform from disjoint bits of the word. Its tables are computed
//! once, at first use, with `libm`'s exp, ln and sqrt (never std's, whose exp and ln are the
//! platform's libm and may differ in the last bit). All other arithmetic is IEEE-754 double, which
//! Rust does not contract into FMAs, so a draw is bit-identical on every platform.
//!
//! One draw:
//!  1. b = next_u64(); layer i = b & 0xff; sign = bit 8; u = (b >> 11) * 2^-53 in [0, 1) (bits 11..63,
//!     disjoint from the index and the sign bit).
//!  2. x = u X[i]. If x < X[i+1] (inside the part of layer i that lies under the curve; 98.8 % of the
//!     draws), return ±x.
//!  3. If i = 0 (the base strip), return ±(a draw from the tail x > R), by Marsaglia's (1964)
//!     method: repeat { x = -ln(U1)/R, y = -ln(U2) } until 2y > x², return R + x, with U1, U2 in (0, 1]
//!     from one 64-bit word each, (w >> 11 + 1) 2^-53.
//!  4. Otherwise draw U2 in [0, 1) from a fresh word and accept ±x if F[i] + (F[i+1] - F[i]) U2 <
//!     exp(-x²/2); else start again at 1.
//!
//! Tables (f(x) = exp(-x²/2), unnormalised): R = 3.6541528853610088, V = R f(R) + sqrt(pi/2) erfc(R/√2)
//! (the common area of the 256 layers); X[0] = V/f(R), X[1] = R, X[i+1] = sqrt(-2 ln(V/X[i] + f(X[i])))
//! for i = 1..254, X[256] = 0; F[i] = f(X[i]) (F[256] = 1).

use std::sync::OnceLock;

use super::splitmix64;

/// The SplitMix64 generator: a Weyl sequence of states mixed by [`splitmix64`]. It passes
/// BigCrush, needs one addition and the finaliser per word (about a nanosecond) and is
/// integer arithmetic only, so it gives the same words on every platform. The turbulence and the
/// sensors draw 5 to 20 normals per 1 ms step of every sample, which rules out a cryptographic
/// generator on the simulation's budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// The generator whose first output is `splitmix64(seed)`.
    pub const fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next word: splitmix64 of the current state, then the state advances by the golden gamma.
    #[inline(always)]
    pub fn next_u64(&mut self) -> u64 {
        let z = splitmix64(self.state);
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z
    }
}

/// The random stream of one stochastic process of one Monte Carlo sample:
/// `SplitMix64::new(splitmix64(sample_seed ^ splitmix64(process)))`. Each process (the turbulence,
/// each sensor group) has its own id, so what one process draws never depends on another, nor on
/// lanes, threads or the order the processes are stepped in.
pub fn stream(sample_seed: u64, process: u64) -> SplitMix64 {
    SplitMix64::new(splitmix64(sample_seed ^ splitmix64(process)))
}

/// Number of layers.
pub const LAYERS: usize = 256;
/// Start of the tail, R.
pub const ZIG_R: f64 = 3.654_152_885_361_009; // 3.6541528853610088 (rand_distr's ZIG_NORM_R)

/// The ziggurat tables: X[0..=256] and F[0..=256].
pub struct Ziggurat {
    /// Right edges of the layers; x[0] = V/f(R) (the base strip's width), x[1] = R, x[256] = 0.
    pub x: [f64; LAYERS + 1],
    /// f(x[i]) = exp(-x[i]²/2).
    pub f: [f64; LAYERS + 1],
    /// The area of each layer, V.
    pub v: f64,
}

fn pdf(x: f64) -> f64 {
    libm::exp(-0.5 * x * x)
}

impl Ziggurat {
    fn build() -> Self {
        let r = ZIG_R;
        let v = r * pdf(r) + libm::sqrt(core::f64::consts::FRAC_PI_2) * libm::erfc(r / core::f64::consts::SQRT_2);
        let mut x = [0.0; LAYERS + 1];
        let mut f = [0.0; LAYERS + 1];
        x[0] = v / pdf(r);
        x[1] = r;
        for i in 1..LAYERS - 1 {
            x[i + 1] = libm::sqrt(-2.0 * libm::log(v / x[i] + pdf(x[i])));
        }
        x[LAYERS] = 0.0;
        for i in 0..=LAYERS {
            f[i] = pdf(x[i]);
        }
        f[LAYERS] = 1.0;
        Self { x, f, v }
    }
}

/// The tables, computed at first use.
pub fn tables() -> &'static Ziggurat {
    static T: OnceLock<Ziggurat> = OnceLock::new();
    T.get_or_init(Ziggurat::build)
}

const TWO_M53: f64 = 1.0 / 9_007_199_254_740_992.0; // 2^-53

/// A uniform in [0, 1) from the top 53 bits of a word.
#[inline]
fn u01(w: u64) -> f64 {
    // (w >> 11) < 2^53 is exact as i64 and as f64; the signed conversion is one instruction.
    ((w >> 11) as i64) as f64 * TWO_M53
}

/// A uniform in (0, 1] from the top 53 bits of a word (for logarithms).
#[inline]
fn u01_open0(w: u64) -> f64 {
    (((w >> 11) + 1) as i64) as f64 * TWO_M53
}

#[cold]
fn tail(rng: &mut SplitMix64) -> f64 {
    loop {
        let x = -libm::log(u01_open0(rng.next_u64())) / ZIG_R;
        let y = -libm::log(u01_open0(rng.next_u64()));
        if y + y > x * x {
            return ZIG_R + x;
        }
    }
}

/// One standard-normal draw from `rng` (module documentation for the algorithm and the bits used).
#[inline]
pub fn standard_normal_with(rng: &mut SplitMix64, t: &Ziggurat) -> f64 {
    loop {
        let b = rng.next_u64();
        let i = (b & 0xff) as usize;
        // Bit 8 of the word becomes the sign bit (bit 63): the same bits as -v, without a branch on
        // a random bit.
        let sign_bit = (b & 0x100) << 55;
        let sign = |v: f64| f64::from_bits(v.to_bits() ^ sign_bit);
        let x = u01(b) * t.x[i];
        if x < t.x[i + 1] {
            return sign(x);
        }
        if i == 0 {
            return sign(tail(rng));
        }
        let y = t.f[i] + (t.f[i + 1] - t.f[i]) * u01(rng.next_u64());
        if y < pdf(x) {
            return sign(x);
        }
    }
}

/// One standard-normal draw from `rng`.
#[inline]
pub fn standard_normal(rng: &mut SplitMix64) -> f64 {
    standard_normal_with(rng, tables())
}

/// A stream of standard normals: a generator and the ziggurat tables.
#[derive(Clone)]
pub struct NormalStream {
    rng: SplitMix64,
    t: &'static Ziggurat,
}

impl NormalStream {
    /// Normals from a given generator.
    pub fn new(rng: SplitMix64) -> Self {
        Self { rng, t: tables() }
    }

    /// Normals of process `process` of sample `sample_seed` ([`stream`]).
    pub fn for_process(sample_seed: u64, process: u64) -> Self {
        Self::new(stream(sample_seed, process))
    }

    /// The next draw.
    #[inline]
    pub fn next_normal(&mut self) -> f64 {
        standard_normal_with(&mut self.rng, self.t)
    }

    /// Fills `out` with draws, in order.
    #[inline]
    pub fn fill(&mut self, out: &mut [f64]) {
        for o in out {
            *o = standard_normal_with(&mut self.rng, self.t);
        }
    }

    /// The next N draws as an array.
    #[inline]
    pub fn array<const N: usize>(&mut self) -> [f64; N] {
        let mut a = [0.0; N];
        self.fill(&mut a);
        a
    }
}

/// The standard normal CDF, Phi(x) = erfc(-x/√2)/2 (libm).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / core::f64::consts::SQRT_2)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// z_{0.9995}: the two-sided 99.9 % normal quantile.
    const Z999: f64 = 3.290_526_731_491_926;

    #[test]
    fn splitmix_matches_reference_values() {
        // Reference outputs of splitmix64 for the state sequence 0x9e37.., seeded at 0
        // (Vigna's splitmix64.c: next() returns splitmix64(state) with state += golden gamma).
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        assert_eq!(splitmix64(0x9e37_79b9_7f4a_7c15), 0x6e78_9e6a_a1b9_65f4);
    }

    #[test]
    fn tables_are_consistent() {
        let t = tables();
        // Strictly decreasing edges, increasing heights.
        for i in 0..LAYERS {
            assert!(t.x[i] > t.x[i + 1], "x[{i}]");
            assert!(t.f[i] < t.f[i + 1], "f[{i}]");
        }
        // Every layer i >= 1 has area x[i] (f[i+1] - f[i]) = V; the top one closes the recursion.
        for i in 1..LAYERS {
            let area = t.x[i] * (t.f[i + 1] - t.f[i]);
            assert!((area - t.v).abs() < 1e-9 * t.v, "layer {i}: area {area} vs {}", t.v);
        }
        assert!((t.v - 0.004_928_673_233_974_655).abs() < 1e-15, "V = {}", t.v);
        // The recursion closes: the top layer [0, x[255]] x [f[255], 1] has area V (to 1e-13 with V
        // from erfc; Marsaglia's 12-digit V = 4.92867323399e-3 closes only to ~1e-9).
        let top = t.x[255] * (1.0 - t.f[255]);
        assert!((top - t.v).abs() < 1e-12 * t.v, "top layer area {top} vs V {}", t.v);
        // Published values of the same 256-layer table (rand_distr 0.6's ZIG_NORM_X, built from
        // Marsaglia's rounded V, so they differ from these in the 10th digit).
        for (i, want) in [
            (0, 3.910_757_959_537_09),
            (2, 3.449_278_298_560_964),
            (128, 1.535_342_571_438_843_1),
            (254, 0.286_174_591_747_260_5),
            (255, 0.215_241_895_913_273_8),
        ] {
            assert!((t.x[i] - want).abs() < 1e-9 * want, "x[{i}] = {} vs {want}", t.x[i]);
        }
    }

    /// Bits pinned: the first 16 draws of stream(12345, 7). A change to the generator, its tables,
    /// the bit layout or the seeding shows here.
    #[test]
    fn golden_vector() {
        let mut s = NormalStream::for_process(12345, 7);
        let got: Vec<u64> = (0..16).map(|_| s.next_normal().to_bits()).collect();
        let want: [u64; 16] = GOLDEN;
        if got != want {
            let shown: Vec<String> = got.iter().map(|b| format!("0x{b:016x}")).collect();
            panic!("golden vector changed; now [{}]", shown.join(", "));
        }
    }

    const GOLDEN: [u64; 16] = [
        // = -0.429016, 0.011450, -0.419177, 0.317565, -0.455977, 0.187616, -0.117274, 1.322220,
        //   0.362665, 0.452156, -0.054749, 1.359130, -0.583799, 0.553248, -0.025315, 1.662374;
        // tests/reference/gauss_reference.py, written from docs/model.md §3.7 alone, gives the
        // same values to 2e-15 (its tables come from Python's math, not libm).
        0xbfdb_74fd_dfb0_b1aa,
        0x3f87_72f4_bdcc_9ab0,
        0xbfda_d3cd_7f54_bc0f,
        0x3fd4_52fd_efed_3f0a,
        0xbfdd_2eba_65b4_707b,
        0x3fc8_03cf_dc36_1ac3,
        0xbfbe_05af_c6e7_3140,
        0x3ff5_27d0_80f0_c205,
        0x3fd7_35e6_77c8_5b20,
        0x3fdc_f01d_c93f_778f,
        0xbfac_081f_5f64_568c,
        0x3ff5_beff_9b2f_24a5,
        0xbfe2_ae7a_599e_ba3a,
        0x3fe1_b434_85c3_cc8c,
        0xbf99_ec0f_66e3_fc92,
        0x3ffa_9915_1de2_edc2,
    ];

    #[test]
    fn moments_and_ks_on_a_million_draws() {
        let n = 1_000_000usize;
        let mut s = NormalStream::for_process(2024, 1);
        let mut v: Vec<f64> = (0..n).map(|_| s.next_normal()).collect();
        let nf = n as f64;
        let mean = v.iter().sum::<f64>() / nf;
        let m2 = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / nf;
        let m3 = v.iter().map(|x| (x - mean).powi(3)).sum::<f64>() / nf;
        let m4 = v.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / nf;
        let var = m2 * nf / (nf - 1.0);
        let skew = m3 / m2.powf(1.5);
        let exkurt = m4 / (m2 * m2) - 3.0;
        // 99.9 % bands from the sampling distributions under N(0, 1): sd(mean) = 1/√n,
        // sd(s²) = √(2/(n-1)), sd(skewness) ~ √(6/n), sd(excess kurtosis) ~ √(24/n).
        assert!(mean.abs() < Z999 / nf.sqrt(), "mean {mean}");
        assert!((var - 1.0).abs() < Z999 * (2.0 / (nf - 1.0)).sqrt(), "variance {var}");
        assert!(skew.abs() < Z999 * (6.0 / nf).sqrt(), "skewness {skew}");
        assert!(exkurt.abs() < Z999 * (24.0 / nf).sqrt(), "excess kurtosis {exkurt}");
        // Kolmogorov-Smirnov against Phi; the asymptotic critical value at alpha = 0.001 is
        // sqrt(-ln(alpha/2)/2)/√n = 1.94947/√n.
        v.sort_by(f64::total_cmp);
        let mut d = 0.0f64;
        for (i, &x) in v.iter().enumerate() {
            let c = normal_cdf(x);
            d = d.max(((i + 1) as f64 / nf - c).abs()).max((c - i as f64 / nf).abs());
        }
        let crit = (-(0.001f64 / 2.0).ln() / 2.0).sqrt() / nf.sqrt();
        println!(
            "normal: n = {n}: mean {mean:.3e}, var {var:.6}, skew {skew:.3e}, excess kurtosis {exkurt:.3e}, KS D = {d:.3e} (critical {crit:.3e})"
        );
        assert!(d < crit, "KS D = {d} >= {crit}");
    }

    /// ln C(n, k) p^k (1-p)^(n-k).
    fn ln_binom_pmf(n: u64, k: u64, p: f64) -> f64 {
        let (nf, kf) = (n as f64, k as f64);
        libm::lgamma(nf + 1.0) - libm::lgamma(kf + 1.0) - libm::lgamma(nf - kf + 1.0)
            + kf * p.ln()
            + (nf - kf) * (-p).ln_1p()
    }

    /// The central acceptance region [lo, hi] of Binomial(n, p) with at most alpha/2 in each tail.
    fn binomial_interval(n: u64, p: f64, alpha: f64) -> (u64, u64) {
        let mean = (n as f64 * p) as u64;
        let sd = (n as f64 * p * (1.0 - p)).sqrt();
        let from = (mean as f64 - 12.0 * sd - 10.0).max(0.0) as u64;
        let to = (mean as f64 + 12.0 * sd + 10.0) as u64;
        let pmf: Vec<f64> = (from..=to).map(|k| ln_binom_pmf(n, k, p).exp()).collect();
        let (mut lo, mut acc) = (from, 0.0);
        for (j, q) in pmf.iter().enumerate() {
            if acc + q > alpha / 2.0 {
                lo = from + j as u64;
                break;
            }
            acc += q;
        }
        let (mut hi, mut acc) = (to, 0.0);
        for (j, q) in pmf.iter().enumerate().rev() {
            if acc + q > alpha / 2.0 {
                hi = from + j as u64;
                break;
            }
            acc += q;
        }
        (lo, hi)
    }

    #[test]
    fn tails_match_exact_probabilities() {
        let n = 10_000_000u64;
        let mut s = NormalStream::for_process(99, 3);
        let (mut c3, mut c4, mut beyond_r) = (0u64, 0u64, 0u64);
        for _ in 0..n {
            let z = s.next_normal().abs();
            c3 += u64::from(z > 3.0);
            c4 += u64::from(z > 4.0);
            beyond_r += u64::from(z > ZIG_R);
        }
        for (name, count, x) in [("3", c3, 3.0), ("4", c4, 4.0), ("R", beyond_r, ZIG_R)] {
            let p = libm::erfc(x / core::f64::consts::SQRT_2); // P(|z| > x)
            let (lo, hi) = binomial_interval(n, p, 0.001);
            println!(
                "normal: P(|z| > {name}) = {:.4e} (exact {p:.4e}), count {count} in [{lo}, {hi}]",
                count as f64 / n as f64
            );
            assert!(
                lo <= count && count <= hi,
                "P(|z| > {name}): {count} outside [{lo}, {hi}]"
            );
        }
    }

    #[test]
    fn streams_are_distinct_and_reproducible() {
        let a: Vec<f64> = {
            let mut s = NormalStream::for_process(1, 2);
            (0..8).map(|_| s.next_normal()).collect()
        };
        let b: Vec<f64> = {
            let mut s = NormalStream::for_process(1, 2);
            (0..8).map(|_| s.next_normal()).collect()
        };
        let c: Vec<f64> = {
            let mut s = NormalStream::for_process(1, 3);
            (0..8).map(|_| s.next_normal()).collect()
        };
        let d: Vec<f64> = {
            let mut s = NormalStream::for_process(2, 2);
            (0..8).map(|_| s.next_normal()).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
        // The documented seeding.
        let mut r1 = stream(5, 9);
        let mut r2 = SplitMix64::new(splitmix64(5 ^ splitmix64(9)));
        assert_eq!(r1.next_u64(), r2.next_u64());
    }
}
