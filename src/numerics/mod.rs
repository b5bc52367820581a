//! Numerical building blocks with no knowledge of quadrotors: dense linear algebra for the
//! controller designs ([`linalg`]), fixed-size copies ([`small`]) and the fixed-step RK4
//! integrator ([`integrator`]), the number type the simulation is generic over ([`real`]: `f64`
//! for one sample, one `f64` per SIMD lane for several), and the Euler angles' inverse
//! trigonometry for several samples at once, bit for bit libm's ([`lanes`]).

pub mod integrator;
pub mod lanes;
pub mod linalg;
pub mod real;
pub mod small;

/// SplitMix64 finaliser: a bijective 64-bit mix (Steele, Lea and Flood 2014); seeds every random
/// stream (campaign samples, subset-simulation chains).
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
