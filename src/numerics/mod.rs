//! Numerical building blocks with no knowledge of quadrotors: dense linear algebra for the
//! controller designs ([`linalg`]), fixed-size copies ([`small`]) and the fixed-step RK4
//! integrator ([`integrator`]), the number type the simulation is generic over ([`real`]: `f64`
//! for one sample, one `f64` per SIMD lane for several), and the Euler angles' inverse
//! trigonometry for several samples at once, bit for bit libm's ([`lanes`]), standard-normal
//! draws that are the same on every platform ([`gauss`]) and the exact discretisation of linear
//! stochastic systems ([`lti`]).

pub mod gauss;
pub mod integrator;
pub mod lanes;
pub mod linalg;
pub mod lti;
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

/// A value as an error message quotes it: as `Display` writes it, except a number whose full
/// decimal form is longer than 24 characters (`1e308` has 309 digits), shown as `{:e}` writes it.
pub fn shown(value: impl ToString) -> String {
    let text = value.to_string();
    match text.parse::<f64>() {
        Ok(v) if text.len() > 24 => format!("{v:e}"),
        _ => text,
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn long_numbers_in_messages_are_shown_in_scientific_notation() {
        assert_eq!(super::shown(1e308), "1e308");
        assert_eq!(super::shown(-1.5e-300), "-1.5e-300");
        assert_eq!(super::shown(f64::NAN), "NaN");
        assert_eq!(super::shown(0.25), "0.25");
        assert_eq!(super::shown(u64::MAX), "18446744073709551615");
        assert_eq!(
            super::shown("a string longer than twenty-four characters"),
            "a string longer than twenty-four characters"
        );
    }
}
