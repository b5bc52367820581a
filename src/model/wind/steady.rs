//! Steady (mean) wind in NED, from a horizontal speed, the meteorological direction it blows from
//! and a vertical component.
//!
//! Convention: `from_deg` is the direction the wind blows FROM, in degrees clockwise from north (a
//! wind "from 270°" is a westerly: it blows towards the east, w_E > 0). `vertical_up` is positive
//! upwards (an updraft), so w_D = -vertical_up. The vector returned is the velocity of the air
//! relative to the ground, in m/s, in NED:
//!
//!   w_N = -V_h cos(from),   w_E = -V_h sin(from),   w_D = -vertical_up.

// Validation is written `!(x >= 0.0)` on purpose: it rejects NaN, which `x < 0.0` lets through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::WindError;

/// sin and cos of an angle in degrees, exact at multiples of 90° (the angle is reduced in degrees
/// to [-45°, 45°] around the nearest multiple of 90°, which is exact, before libm's sincos): a wind
/// from 270° has w_N exactly 0, not -1.8e-16 V_h.
pub fn sincos_deg(deg: f64) -> (f64, f64) {
    let r = deg.rem_euclid(360.0); // [0, 360], exact
    let q = libm::round(r / 90.0); // 0..=4
    let x = (r - 90.0 * q).to_radians(); // |r - 90 q| <= 45, the subtraction is exact (Sterbenz)
    let (s, c) = libm::sincos(x);
    match (q as u32) % 4 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// A steady wind: horizontal speed (m/s, >= 0), the direction it blows from (degrees clockwise from
/// north) and the vertical component (m/s, positive up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyWind {
    /// Horizontal speed V_h (m/s).
    pub speed: f64,
    /// Direction the wind blows from, degrees clockwise from north.
    pub from_deg: f64,
    /// Vertical component, m/s, positive up.
    pub vertical_up: f64,
}

impl SteadyWind {
    /// Validates: speed finite and >= 0, direction and vertical component finite.
    pub fn new(speed: f64, from_deg: f64, vertical_up: f64) -> Result<Self, WindError> {
        if !(speed.is_finite() && speed >= 0.0) {
            return Err(WindError::new("steady wind speed", speed, "must be finite and >= 0"));
        }
        if !from_deg.is_finite() {
            return Err(WindError::new("steady wind direction", from_deg, "must be finite"));
        }
        if !vertical_up.is_finite() {
            return Err(WindError::new(
                "steady wind vertical component",
                vertical_up,
                "must be finite",
            ));
        }
        Ok(Self {
            speed,
            from_deg,
            vertical_up,
        })
    }

    /// No wind.
    pub const CALM: SteadyWind = SteadyWind {
        speed: 0.0,
        from_deg: 0.0,
        vertical_up: 0.0,
    };

    /// The wind vector (w_N, w_E, w_D) in m/s.
    pub fn ned(&self) -> [f64; 3] {
        let (s, c) = sincos_deg(self.from_deg);
        [-self.speed * c, -self.speed * s, -self.vertical_up]
    }

    /// Unit horizontal vector of the direction the wind blows TOWARDS, (N, E); (-1, 0) for a wind
    /// from the north. Defined from the direction alone, so also for a calm wind.
    pub fn downwind_unit(&self) -> [f64; 2] {
        let (s, c) = sincos_deg(self.from_deg);
        [-c, -s]
    }
}

/// The wind vector of a steady wind, see [`SteadyWind::ned`] (unvalidated).
pub fn steady_wind_ned(speed: f64, from_deg: f64, vertical_up: f64) -> [f64; 3] {
    SteadyWind {
        speed,
        from_deg,
        vertical_up,
    }
    .ned()
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    #[test]
    fn cardinal_directions() {
        let v = 7.5;
        // From the north: blows south.
        assert_eq!(steady_wind_ned(v, 0.0, 0.0), [-v, -0.0, -0.0]);
        // From the east: blows west.
        let w = steady_wind_ned(v, 90.0, 0.0);
        assert_eq!((w[0], w[1]), (0.0, -v));
        // From the south: blows north.
        let w = steady_wind_ned(v, 180.0, 0.0);
        assert_eq!((w[0], w[1]), (v, 0.0));
        // From the west (270°): blows east, w_E > 0.
        let w = steady_wind_ned(v, 270.0, 0.0);
        assert_eq!((w[0], w[1]), (0.0, v));
        assert!(w[0] == 0.0 && w[1] > 0.0);
        // Same directions outside [0, 360).
        assert_eq!(steady_wind_ned(v, -90.0, 0.0), steady_wind_ned(v, 270.0, 0.0));
        assert_eq!(steady_wind_ned(v, 450.0, 0.0), steady_wind_ned(v, 90.0, 0.0));
    }

    #[test]
    fn vertical_is_positive_up() {
        assert_eq!(steady_wind_ned(0.0, 0.0, 2.0)[2], -2.0);
        assert_eq!(steady_wind_ned(0.0, 0.0, -1.5)[2], 1.5);
    }

    #[test]
    fn oblique_direction_and_magnitude() {
        // From 225° (south-west): blows to the north-east, both components positive and equal.
        let w = steady_wind_ned(10.0, 225.0, 0.0);
        assert!((w[0] - 10.0 / 2f64.sqrt()).abs() < 1e-14 && (w[1] - w[0]).abs() < 1e-14);
        for d in [0.0, 17.0, 123.4, 301.0] {
            let w = steady_wind_ned(3.0, d, 0.0);
            assert!((w[0].hypot(w[1]) - 3.0).abs() < 1e-14);
        }
    }

    #[test]
    fn sincos_deg_matches_radians() {
        for i in -800..800 {
            let d = f64::from(i) * 0.7;
            let (s, c) = sincos_deg(d);
            assert!((s - d.to_radians().sin()).abs() < 1e-14, "{d}");
            assert!((c - d.to_radians().cos()).abs() < 1e-14, "{d}");
        }
    }

    #[test]
    fn validation() {
        assert!(SteadyWind::new(-1.0, 0.0, 0.0).is_err());
        assert!(SteadyWind::new(f64::NAN, 0.0, 0.0).is_err());
        assert!(SteadyWind::new(1.0, f64::INFINITY, 0.0).is_err());
        assert!(SteadyWind::new(1.0, 0.0, f64::NAN).is_err());
        assert!(SteadyWind::new(1.0, 370.0, -0.5).is_ok());
    }
}
