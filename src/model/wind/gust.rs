//! Discrete "1 - cosine" gust (MIL-F-8785C, as MATLAB's Aerospace Blockset "Discrete Wind
//! Gust Model" implements it), in time rather than distance: a hovering vehicle has no airspeed to
//! turn a gust length into a time.
//!
//! Magnitude, with amplitude V_m, rise time d_m > 0, onset t_0 and hold time t_h >= 0 (may be +inf):
//!
//!   g(t) = 0                                             t < t_0
//!        = V_m/2 (1 - cos(pi (t - t_0) / d_m))           t_0 <= t <= t_0 + d_m
//!        = V_m                                           t_0 + d_m < t <= t_0 + d_m + t_h
//!        = V_m/2 (1 + cos(pi (t - t_0 - d_m - t_h)/d_m)) t_0 + d_m + t_h < t <= t_0 + 2 d_m + t_h
//!        = 0                                             after.
//!
//! MATLAB's block rises and then stays at V_m (t_h = +inf here); the finite hold and the
//! symmetric fall are this model's extension (the same shape as JSBSim's one-minus-cosine gust with
//! its startup, steady and end durations). The profile is continuous, so the choice of < or <= at
//! the phase boundaries changes nothing.
//!
//! The gust vector is g(t) e, e a unit NED vector: built from the direction the gust blows FROM
//! (degrees clockwise from north) and an elevation (degrees, positive for a gust blowing upwards),
//! like the steady wind: e = (-cos(el) cos(az), -cos(el) sin(az), -sin(el)).

// Validation is written `!(x >= 0.0)` on purpose: it rejects NaN, which `x < 0.0` lets through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::WindError;
use super::steady::sincos_deg;

/// A 1-cosine gust: see the module documentation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gust {
    amplitude: f64,
    rise: f64,
    onset: f64,
    hold: f64,
    direction: [f64; 3],
    /// pi / d_m.
    w: f64,
}

impl Gust {
    /// A gust along `direction` (any non-zero finite NED vector; it is normalised). Validates:
    /// amplitude finite, rise time finite and > 0, onset finite, hold >= 0 (+inf allowed).
    pub fn new(amplitude: f64, rise_time: f64, onset: f64, hold: f64, direction: [f64; 3]) -> Result<Self, WindError> {
        if !amplitude.is_finite() {
            return Err(WindError::new("gust amplitude", amplitude, "must be finite"));
        }
        if !(rise_time.is_finite() && rise_time > 0.0) {
            return Err(WindError::new("gust rise time", rise_time, "must be finite and > 0"));
        }
        if !onset.is_finite() {
            return Err(WindError::new("gust onset", onset, "must be finite"));
        }
        if !(hold >= 0.0) {
            return Err(WindError::new("gust hold time", hold, "must be >= 0 (+inf allowed)"));
        }
        let n = libm::sqrt(direction.iter().map(|d| d * d).sum::<f64>());
        if !(n.is_finite() && n > 0.0) {
            return Err(WindError::new("gust direction norm", n, "must be finite and > 0"));
        }
        let direction = direction.map(|d| d / n);
        let w = core::f64::consts::PI / rise_time;
        Ok(Self {
            amplitude,
            rise: rise_time,
            onset,
            hold,
            direction,
            w,
        })
    }

    /// A gust blowing from azimuth `from_deg` (clockwise from north) at elevation `elevation_deg`
    /// (positive: the gust velocity points upwards).
    pub fn from_angles(
        amplitude: f64,
        rise_time: f64,
        onset: f64,
        hold: f64,
        from_deg: f64,
        elevation_deg: f64,
    ) -> Result<Self, WindError> {
        if !(from_deg.is_finite() && elevation_deg.is_finite()) {
            return Err(WindError::new(
                "gust direction angle",
                from_deg + elevation_deg,
                "must be finite",
            ));
        }
        Self::new(
            amplitude,
            rise_time,
            onset,
            hold,
            direction_from_angles(from_deg, elevation_deg),
        )
    }

    /// Unit direction vector (NED).
    pub fn direction(&self) -> [f64; 3] {
        self.direction
    }

    /// The gust magnitude g(t) (m/s).
    #[inline]
    pub fn magnitude_at(&self, t: f64) -> f64 {
        let s = t - self.onset;
        if !(s >= 0.0) {
            return 0.0;
        }
        if s <= self.rise {
            return 0.5 * self.amplitude * (1.0 - libm::cos(self.w * s));
        }
        // With an infinite hold, s - d_m - inf = -inf: the gust holds for ever.
        let f = (s - self.rise) - self.hold;
        if f <= 0.0 {
            return self.amplitude;
        }
        if f <= self.rise {
            return 0.5 * self.amplitude * (1.0 + libm::cos(self.w * f));
        }
        0.0
    }

    /// The gust vector g(t) e (NED, m/s).
    #[inline]
    pub fn gust_at(&self, t: f64) -> [f64; 3] {
        let g = self.magnitude_at(t);
        self.direction.map(|e| g * e)
    }

    /// Evaluation on the simulation grid t_k = k dt, step by step.
    pub fn steps(&self, dt: f64) -> Result<GustSteps, WindError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(WindError::new("time step", dt, "must be finite and > 0"));
        }
        Ok(GustSteps { gust: *self, dt, k: 0 })
    }
}

/// Unit NED vector of a wind blowing from azimuth `from_deg` at elevation `elevation_deg` (positive
/// up): (-cos el cos az, -cos el sin az, -sin el).
pub fn direction_from_angles(from_deg: f64, elevation_deg: f64) -> [f64; 3] {
    let (sa, ca) = sincos_deg(from_deg);
    let (se, ce) = sincos_deg(elevation_deg);
    [-ce * ca, -ce * sa, -se]
}

/// The gust on the grid t_k = k dt: each call to [`GustSteps::next_step`] returns the gust at the
/// current step and advances. The time is always k dt from the integer step (never accumulated as
/// t += dt, which drifts by up to k ulps), so the sequence is the closed form on the grid.
#[derive(Clone, Copy, Debug)]
pub struct GustSteps {
    gust: Gust,
    dt: f64,
    k: u64,
}

impl GustSteps {
    /// The index of the next step.
    pub fn step_index(&self) -> u64 {
        self.k
    }

    /// The gust vector at t_k = k dt, then k += 1.
    #[inline]
    pub fn next_step(&mut self) -> [f64; 3] {
        let t = self.k as f64 * self.dt;
        self.k += 1;
        self.gust.gust_at(t)
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    /// The brief's piecewise definition, written independently of the implementation.
    fn reference(vm: f64, dm: f64, t0: f64, th: f64, t: f64) -> f64 {
        use core::f64::consts::PI;
        if t < t0 {
            0.0
        } else if t <= t0 + dm {
            vm / 2.0 * (1.0 - (PI * (t - t0) / dm).cos())
        } else if t <= t0 + dm + th {
            vm
        } else if t <= t0 + 2.0 * dm + th {
            vm / 2.0 * (1.0 + (PI * (t - t0 - dm - th) / dm).cos())
        } else {
            0.0
        }
    }

    #[test]
    fn per_step_matches_closed_form_over_whole_profile() {
        let dt = 1e-3;
        for &(vm, dm, t0, th) in &[
            (5.0, 0.75, 1.2345, 2.0),
            (12.0, 2.0, 0.0, 0.0),
            (-3.0, 0.0105, 0.5, 0.3),
            (8.0, 1.5, 3.0, f64::INFINITY),
        ] {
            let g = Gust::from_angles(vm, dm, t0, th, 270.0, 10.0).unwrap();
            let e = g.direction();
            let mut steps = g.steps(dt).unwrap();
            let end = if th.is_finite() {
                t0 + 2.0 * dm + th + 1.0
            } else {
                t0 + dm + 20.0
            };
            let n = (end / dt) as u64;
            let (mut saw_rise, mut saw_hold, mut saw_fall, mut saw_after) = (false, false, false, false);
            let mut worst = 0.0f64;
            for k in 0..n {
                let t = k as f64 * dt;
                let want = reference(vm, dm, t0, th, t);
                let got = steps.next_step();
                for i in 0..3 {
                    worst = worst.max((got[i] - want * e[i]).abs());
                }
                assert!((g.magnitude_at(t) - want).abs() <= 1e-12, "t = {t}");
                let s = t - t0;
                saw_rise |= s > 0.0 && s < dm;
                saw_hold |= s > dm && s < dm + th;
                saw_fall |= s > dm + th && s < 2.0 * dm + th;
                saw_after |= s > 2.0 * dm + th;
            }
            println!("gust vm={vm} dm={dm} t0={t0} th={th}: {n} steps, largest difference {worst:.3e}");
            assert!(worst <= 1e-12, "vm={vm} dm={dm} t0={t0} th={th}: worst {worst}");
            assert!(saw_rise);
            assert_eq!(saw_hold, th > 0.0);
            assert_eq!(saw_fall, th.is_finite());
            assert_eq!(saw_after, th.is_finite());
        }
    }

    #[test]
    fn shape_points() {
        let g = Gust::new(10.0, 2.0, 1.0, 3.0, [1.0, 0.0, 0.0]).unwrap();
        assert_eq!(g.magnitude_at(0.999), 0.0);
        assert_eq!(g.magnitude_at(1.0), 0.0);
        assert!((g.magnitude_at(2.0) - 5.0).abs() < 1e-14); // half way up
        assert_eq!(g.magnitude_at(3.0), 10.0);
        assert_eq!(g.magnitude_at(4.5), 10.0);
        assert_eq!(g.magnitude_at(6.0), 10.0);
        assert!((g.magnitude_at(7.0) - 5.0).abs() < 1e-14); // half way down
        assert!(g.magnitude_at(8.0).abs() < 1e-14);
        assert_eq!(g.magnitude_at(8.0001), 0.0);
        // Symmetric fall: g(t0 + dm + th + s) = g(t0 + dm - s).
        for i in 0..200 {
            let s = f64::from(i) * 0.01;
            assert!((g.magnitude_at(6.0 + s) - g.magnitude_at(3.0 - s)).abs() < 1e-13);
        }
        let inf = Gust::new(10.0, 2.0, 1.0, f64::INFINITY, [0.0, 1.0, 0.0]).unwrap();
        assert_eq!(inf.magnitude_at(1e9), 10.0);
    }

    #[test]
    fn direction_convention() {
        // From the west, horizontal: blows east.
        let e = direction_from_angles(270.0, 0.0);
        assert_eq!(e, [0.0, 1.0, -0.0]);
        // Straight up (elevation 90°): NED down component -1.
        let e = direction_from_angles(0.0, 90.0);
        assert_eq!(e[2], -1.0);
        assert!(e[0].abs() < 1e-16 && e[1].abs() < 1e-16);
        // A non-unit direction is normalised.
        let g = Gust::new(1.0, 1.0, 0.0, 0.0, [3.0, 4.0, 0.0]).unwrap();
        assert_eq!(g.direction(), [0.6, 0.8, 0.0]);
    }

    #[test]
    fn validation() {
        assert!(Gust::new(1.0, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0]).is_err());
        assert!(Gust::new(1.0, -1.0, 0.0, 0.0, [1.0, 0.0, 0.0]).is_err());
        assert!(Gust::new(1.0, 1.0, 0.0, -1.0, [1.0, 0.0, 0.0]).is_err());
        assert!(Gust::new(1.0, 1.0, 0.0, f64::NAN, [1.0, 0.0, 0.0]).is_err());
        assert!(Gust::new(f64::NAN, 1.0, 0.0, 0.0, [1.0, 0.0, 0.0]).is_err());
        assert!(Gust::new(1.0, 1.0, f64::INFINITY, 0.0, [1.0, 0.0, 0.0]).is_err());
        assert!(Gust::new(1.0, 1.0, 0.0, 0.0, [0.0, 0.0, 0.0]).is_err());
        assert!(Gust::new(1.0, 1.0, 0.0, f64::INFINITY, [0.0, 0.0, 1.0]).is_ok());
        assert!(
            Gust::new(1.0, 1.0, 0.0, 0.0, [1.0, 0.0, 0.0])
                .unwrap()
                .steps(0.0)
                .is_err()
        );
    }
}
