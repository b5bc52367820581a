//! Dryden turbulence (MIL-F-8785C / MIL-HDBK-1797 low-altitude model), exactly discretised.
//!
//! # Spectra
//! With V the speed at which the frozen turbulence field passes the vehicle (Taylor's hypothesis:
//! for a hovering vehicle, the mean wind speed), L the scale lengths and sigma the intensities, the
//! one-sided PSDs in (m/s)²/(rad/s), omega in rad/s, each integrating over 0..inf to sigma², are
//!
//!   Phi_u(w) = sigma_u² (2 L_u/(pi V)) / (1 + (L_u w/V)²)
//!   Phi_v(w) = sigma_v² (L_v/(pi V)) (1 + 3 (L_v w/V)²) / (1 + (L_v w/V)²)²   (and the same for w).
//!
//! # Filters (the gains differ from MATLAB's table by sqrt(pi): see below)
//! Driven by unit-intensity white noise (two-sided PSD 1, E[n(t) n(t+tau)] = delta(tau)), a filter H
//! gives the one-sided PSD |H(jw)|²/pi, so the filters are
//!
//!   H_u(s) = sigma_u sqrt(2 L_u/V) / (1 + (L_u/V) s)
//!   H_v(s) = sigma_v sqrt(L_v/V) (1 + sqrt(3) (L_v/V) s) / (1 + (L_v/V) s)²   (and the same for w).
//!
//! The forms with sqrt(2 L/(pi V)) and sqrt(L/(pi V)) (MATLAB's "Dryden Wind Turbulence Model
//! (Continuous)" documentation, Modelica's DrydenContinuousTurbulence example) are for a noise of
//! one-sided PSD 1, i.e. intensity pi; fed unit-intensity noise they give the variance sigma²/pi.
//!
//! # Realisation (unit-variance states, a = L/V, p = 1/a; D = 0 as every H is strictly proper)
//!   u:     dx = -p x dt + sqrt(2p) dW,                                   u_g = sigma_u x
//!   v, w:  dx1 = p (x2 - x1) dt,  dx2 = -p x2 dt + sqrt(2p) dW,
//!          v_g = sigma_v ((1 - sqrt 3)/sqrt 2 x1 + sqrt(3/2) x2)
//! with stationary covariances 1 and [[1/2, 1/2], [1/2, 1]].
//!
//! # Discretisation (exact)
//! x_{k+1} = Phi x_k + L_d n_k, Phi = e^{A dt}, L_d = chol(Q_d), Q_d = int_0^dt e^{As} B B^T e^{A^T s} ds
//! (Van Loan 1978), n_k standard normals; x_0 = chol(P_inf) n_init with P_inf from the discrete
//! Lyapunov equation P = Phi P Phi^T + Q_d. The sampled sequence y_k = C x_k is then exactly the
//! continuous process at t_k = k dt: every finite-dimensional distribution of (y_0, y_1, ...) is
//! that of (y(t_0), y(t_1), ...), for any dt, with no discretisation error (only rounding).
//!
//! Normals: 5 at initialisation, 5 per step, in the order [u, v1, v2, w1, w2].

// Validation is written `!(x >= 0.0)` on purpose: it rejects NaN, which `x < 0.0` lets through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use nalgebra::{Matrix1, Matrix2};

use super::WindError;
use super::steady::sincos_deg;
use crate::numerics::gauss::NormalStream;
use crate::numerics::lti::{chol2, dlyap, van_loan};

/// One foot in metres.
pub const FT: f64 = 0.3048;
/// One knot in m/s.
pub const KNOT: f64 = 1852.0 / 3600.0;
/// The altitude below which the low-altitude formulas are evaluated at this altitude (ft), as
/// MATLAB's Dryden blocks do: the scale length L_w = h vanishes at the ground.
pub const H_MIN_FT: f64 = 10.0;
/// The upper end of the low-altitude model (ft).
pub const H_MAX_FT: f64 = 1000.0;
/// Normals consumed by [`Dryden::initialise`].
pub const NORMALS_AT_START: usize = 5;
/// Normals consumed by each [`Dryden::step`]: 1 (u) + 2 (v) + 2 (w).
pub const NORMALS_PER_STEP: usize = 5;

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// Output coefficients of the 2-state filter with unit-variance states: (1 - sqrt 3)/sqrt 2 and
/// sqrt(3/2).
pub const C2: [f64; 2] = [
    (1.0 - SQRT3) * core::f64::consts::FRAC_1_SQRT_2,
    1.224_744_871_391_589, // sqrt(3/2)
];

fn low_altitude_ft(h_m: f64) -> Result<f64, WindError> {
    if !(h_m.is_finite() && h_m >= 0.0) {
        return Err(WindError::new("altitude (m)", h_m, "must be finite and >= 0"));
    }
    let h_ft = h_m / FT;
    if h_ft > H_MAX_FT {
        return Err(WindError::new(
            "altitude (m)",
            h_m,
            "must be at most 1000 ft (304.8 m): the low-altitude Dryden model only",
        ));
    }
    Ok(h_ft.max(H_MIN_FT))
}

/// Low-altitude intensities [sigma_u, sigma_v, sigma_w] (m/s) from the wind speed at 20 ft, W20
/// (m/s; 15 kt light, 30 kt moderate, 45 kt severe), at altitude h (m, clamped to >= 10 ft):
/// sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, h in feet.
pub fn low_altitude_intensities(h_m: f64, w20: f64) -> Result<[f64; 3], WindError> {
    let h = low_altitude_ft(h_m)?;
    if !(w20.is_finite() && w20 >= 0.0) {
        return Err(WindError::new("W20 (m/s)", w20, "must be finite and >= 0"));
    }
    let sw = 0.1 * w20;
    let su = sw / libm::pow(0.177 + 0.000823 * h, 0.4);
    Ok([su, su, sw])
}

/// Low-altitude scale lengths [L_u, L_v, L_w] (m), MIL-F-8785C: L_w = h, L_u = L_v = h / (0.177 +
/// 0.000823 h)^1.2, h in feet (clamped to >= 10 ft), returned in metres. (MIL-HDBK-1797 writes the
/// same spectra with lengths half as long for v and w, 2 L_v = L_u and 2 L_w = h, and 2L in its
/// filters: the two are one model.)
pub fn low_altitude_lengths(h_m: f64) -> Result<[f64; 3], WindError> {
    let h = low_altitude_ft(h_m)?;
    let lu = h / libm::pow(0.177 + 0.000823 * h, 1.2);
    Ok([lu * FT, lu * FT, h * FT])
}

/// The parameters of the three filters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrydenParams {
    /// Intensities [sigma_u, sigma_v, sigma_w] (m/s).
    pub sigma: [f64; 3],
    /// Scale lengths [L_u, L_v, L_w] (m), MIL-F-8785C convention.
    pub length: [f64; 3],
    /// Speed V at which the frozen field passes the vehicle (m/s).
    pub speed: f64,
}

impl DrydenParams {
    /// Intensities and lengths given directly. Validates: sigma finite and >= 0, L finite and > 0,
    /// V finite and > 0.
    pub fn new(sigma: [f64; 3], length: [f64; 3], speed: f64) -> Result<Self, WindError> {
        for s in sigma {
            if !(s.is_finite() && s >= 0.0) {
                return Err(WindError::new(
                    "turbulence intensity (m/s)",
                    s,
                    "must be finite and >= 0",
                ));
            }
        }
        for l in length {
            if !(l.is_finite() && l > 0.0) {
                return Err(WindError::new(
                    "turbulence scale length (m)",
                    l,
                    "must be finite and > 0",
                ));
            }
        }
        if !(speed.is_finite() && speed > 0.0) {
            return Err(WindError::new(
                "turbulence passing speed V (m/s)",
                speed,
                "must be finite and > 0 (for a hovering vehicle, the mean wind speed)",
            ));
        }
        Ok(Self { sigma, length, speed })
    }

    /// The low-altitude model at altitude h (m) for a wind W20 (m/s) at 20 ft, passing at V (m/s).
    pub fn low_altitude(h_m: f64, w20: f64, speed: f64) -> Result<Self, WindError> {
        Self::new(low_altitude_intensities(h_m, w20)?, low_altitude_lengths(h_m)?, speed)
    }

    /// The time constant a = L/V of component `c` (0 u, 1 v, 2 w), s.
    pub fn time_constant(&self, c: usize) -> f64 {
        self.length[c] / self.speed
    }

    /// The one-sided PSD of component `c` at omega (rad/s), (m/s)²/(rad/s).
    pub fn psd(&self, c: usize, omega: f64) -> f64 {
        let (s2, l, v) = (self.sigma[c] * self.sigma[c], self.length[c], self.speed);
        let x = l * omega / v;
        let x2 = x * x;
        if c == 0 {
            s2 * (2.0 * l / (core::f64::consts::PI * v)) / (1.0 + x2)
        } else {
            s2 * (l / (core::f64::consts::PI * v)) * (1.0 + 3.0 * x2) / ((1.0 + x2) * (1.0 + x2))
        }
    }

    /// The autocovariance of component `c` at lag tau (s): sigma² e^{-|tau|/a} for u,
    /// sigma² e^{-|tau|/a} (1 - |tau|/(2a)) for v and w.
    pub fn autocovariance(&self, c: usize, tau: f64) -> f64 {
        let r = tau.abs() / self.time_constant(c);
        let s2 = self.sigma[c] * self.sigma[c];
        if c == 0 {
            s2 * libm::exp(-r)
        } else {
            s2 * libm::exp(-r) * (1.0 - 0.5 * r)
        }
    }

    /// The continuous realisation of component `c`, padded to 2 states for u (whose second state is
    /// unused): (A, B, C) with dx = A x dt + B dW, y = C x.
    pub fn realisation(&self, c: usize) -> (Matrix2<f64>, [f64; 2], [f64; 2]) {
        let p = 1.0 / self.time_constant(c);
        let b = libm::sqrt(2.0 * p);
        let s = self.sigma[c];
        if c == 0 {
            (Matrix2::new(-p, 0.0, 0.0, 0.0), [b, 0.0], [s, 0.0])
        } else {
            (Matrix2::new(-p, p, 0.0, -p), [0.0, b], [s * C2[0], s * C2[1]])
        }
    }

    /// H(j omega) of the implemented filter of component `c`, computed from its realisation as
    /// C (j omega I - A)^{-1} B; returns (re, im).
    pub fn frequency_response(&self, c: usize, omega: f64) -> (f64, f64) {
        let (a, b, cc) = self.realisation(c);
        if c == 0 {
            // C B / (j w - a11).
            let (re, im) = (-a[(0, 0)], omega);
            let d = re * re + im * im;
            let g = cc[0] * b[0];
            return (g * re / d, -g * im / d);
        }
        // M = j w I - A = [[m11, m12], [m21, m22]] complex; solve M z = B by Cramer's rule.
        type C64 = (f64, f64);
        let mul = |x: C64, y: C64| (x.0 * y.0 - x.1 * y.1, x.0 * y.1 + x.1 * y.0);
        let sub = |x: C64, y: C64| (x.0 - y.0, x.1 - y.1);
        let div = |x: C64, y: C64| {
            let d = y.0 * y.0 + y.1 * y.1;
            ((x.0 * y.0 + x.1 * y.1) / d, (x.1 * y.0 - x.0 * y.1) / d)
        };
        let m11 = (-a[(0, 0)], omega);
        let m12 = (-a[(0, 1)], 0.0);
        let m21 = (-a[(1, 0)], 0.0);
        let m22 = (-a[(1, 1)], omega);
        let det = sub(mul(m11, m22), mul(m12, m21));
        let (b1, b2) = ((b[0], 0.0), (b[1], 0.0));
        let z1 = div(sub(mul(b1, m22), mul(m12, b2)), det);
        let z2 = div(sub(mul(m11, b2), mul(m21, b1)), det);
        (cc[0] * z1.0 + cc[1] * z2.0, cc[0] * z1.1 + cc[1] * z2.1)
    }
}

/// The exactly discretised Dryden filters of one run: coefficients computed once, and the state.
///
/// State layout: [x_u, x_v1, x_v2, x_w1, x_w2] (unit variance each in the stationary regime).
#[derive(Clone, Debug)]
pub struct Dryden {
    params: DrydenParams,
    dt: f64,
    /// Phi_u, L_u, C_u.
    u: [f64; 3],
    /// v and w: [phi11, phi12, phi21, phi22, l11, l21, l22, c1, c2].
    vw: [[f64; 9]; 2],
    /// chol(P_inf): u (1 entry), then v and w as (l11, l21, l22).
    p_chol: [f64; 7],
    x: [f64; 5],
}

/// The discrete matrices of one component (for tests and documentation).
#[derive(Clone, Copy, Debug)]
pub struct DiscreteFilter {
    /// Phi = e^{A dt}.
    pub phi: Matrix2<f64>,
    /// Q_d.
    pub q: Matrix2<f64>,
    /// P_inf.
    pub p_inf: Matrix2<f64>,
    /// Output row C.
    pub c: [f64; 2],
}

impl Dryden {
    /// The filters at step dt (s, finite and > 0), state zero; call [`Dryden::initialise`] to start
    /// in the stationary distribution.
    pub fn new(params: DrydenParams, dt: f64) -> Result<Self, WindError> {
        let params = DrydenParams::new(params.sigma, params.length, params.speed)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(WindError::new("time step (s)", dt, "must be finite and > 0"));
        }
        let mut d = Self {
            params,
            dt,
            u: [0.0; 3],
            vw: [[0.0; 9]; 2],
            p_chol: [0.0; 7],
            x: [0.0; 5],
        };
        let fu = d.discrete_filter(0);
        d.u = [fu.phi[(0, 0)], libm::sqrt(fu.q[(0, 0)]), fu.c[0]];
        d.p_chol[0] = libm::sqrt(fu.p_inf[(0, 0)]);
        for (j, c) in [1usize, 2].into_iter().enumerate() {
            let f = d.discrete_filter(c);
            let (l11, l21, l22) = chol2(f.q[(0, 0)], f.q[(0, 1)], f.q[(1, 1)]).ok_or(WindError::new(
                "Q_d of the turbulence filter",
                f.q[(0, 0)],
                "must be positive semi-definite",
            ))?;
            d.vw[j] = [
                f.phi[(0, 0)],
                f.phi[(0, 1)],
                f.phi[(1, 0)],
                f.phi[(1, 1)],
                l11,
                l21,
                l22,
                f.c[0],
                f.c[1],
            ];
            let (p11, p21, p22) = chol2(f.p_inf[(0, 0)], f.p_inf[(0, 1)], f.p_inf[(1, 1)]).ok_or(WindError::new(
                "P_inf of the turbulence filter",
                f.p_inf[(0, 0)],
                "must be positive semi-definite",
            ))?;
            d.p_chol[1 + 3 * j..4 + 3 * j].copy_from_slice(&[p11, p21, p22]);
        }
        Ok(d)
    }

    /// The filters started in their stationary distribution with 5 normals from `normals`.
    pub fn stationary(params: DrydenParams, dt: f64, normals: &mut NormalStream) -> Result<Self, WindError> {
        let mut d = Self::new(params, dt)?;
        d.initialise(&normals.array::<NORMALS_AT_START>());
        Ok(d)
    }

    /// The parameters.
    pub fn params(&self) -> &DrydenParams {
        &self.params
    }

    /// The step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Phi, Q_d (Van Loan), P_inf (discrete Lyapunov) and C of component `c` (u padded to 2x2 with
    /// zeros).
    pub fn discrete_filter(&self, c: usize) -> DiscreteFilter {
        let (a, b, cc) = self.params.realisation(c);
        if c == 0 {
            let (phi, q) = van_loan::<1, 2>(&Matrix1::new(a[(0, 0)]), &Matrix1::new(b[0] * b[0]), self.dt);
            let p = dlyap::<1, 1>(&phi, &q).expect("a stable 1-state filter");
            let pad = |m: Matrix1<f64>| Matrix2::new(m[(0, 0)], 0.0, 0.0, 0.0);
            return DiscreteFilter {
                phi: pad(phi),
                q: pad(q),
                p_inf: pad(p),
                c: cc,
            };
        }
        let bbt = Matrix2::new(b[0] * b[0], b[0] * b[1], b[1] * b[0], b[1] * b[1]);
        let (phi, q) = van_loan::<2, 4>(&a, &bbt, self.dt);
        let p = dlyap::<2, 4>(&phi, &q).expect("a stable 2-state filter");
        DiscreteFilter {
            phi,
            q,
            p_inf: p,
            c: cc,
        }
    }

    /// Sets the state to a draw from the stationary distribution, x_0 = chol(P_inf) n (5 normals,
    /// order [u, v1, v2, w1, w2]).
    pub fn initialise(&mut self, n: &[f64; NORMALS_AT_START]) {
        let p = &self.p_chol;
        self.x[0] = p[0] * n[0];
        for j in 0..2 {
            let (l11, l21, l22) = (p[1 + 3 * j], p[2 + 3 * j], p[3 + 3 * j]);
            let (a, b) = (n[1 + 2 * j], n[2 + 2 * j]);
            self.x[1 + 2 * j] = l11 * a;
            self.x[2 + 2 * j] = l21 * a + l22 * b;
        }
    }

    /// Sets the state (unit-variance coordinates, layout [x_u, x_v1, x_v2, x_w1, x_w2]).
    pub fn set_state(&mut self, x: [f64; 5]) {
        self.x = x;
    }

    /// The state.
    pub fn state(&self) -> [f64; 5] {
        self.x
    }

    /// The turbulence at the current step, (u_g, v_g, w_g) in m/s, turbulence frame.
    #[inline]
    pub fn output(&self) -> [f64; 3] {
        let x = &self.x;
        let (v, w) = (&self.vw[0], &self.vw[1]);
        [self.u[2] * x[0], v[7] * x[1] + v[8] * x[2], w[7] * x[3] + w[8] * x[4]]
    }

    /// Returns the turbulence at the current step k, (u_g, v_g, w_g) = C x_k, and advances the state
    /// to x_{k+1} = Phi x_k + chol(Q_d) n_k with the 5 normals n_k = [u, v1, v2, w1, w2].
    /// Multiplications and additions only.
    #[inline]
    pub fn step(&mut self, n: &[f64; NORMALS_PER_STEP]) -> [f64; 3] {
        let y = self.output();
        let x = &mut self.x;
        x[0] = self.u[0] * x[0] + self.u[1] * n[0];
        for j in 0..2 {
            let c = &self.vw[j];
            let (x1, x2) = (x[1 + 2 * j], x[2 + 2 * j]);
            let (a, b) = (n[1 + 2 * j], n[2 + 2 * j]);
            x[1 + 2 * j] = c[0] * x1 + c[1] * x2 + c[4] * a;
            x[2 + 2 * j] = c[2] * x1 + c[3] * x2 + c[5] * a + c[6] * b;
        }
        y
    }
}

/// The turbulence frame: u along the mean wind's horizontal direction (the way it blows), v 90° to
/// its right seen from above (clockwise), w down, a right-handed frame like a body frame FRD whose
/// heading is the direction the wind blows towards, chi = from + 180°:
///
///   N = u cos chi - v sin chi,   E = u sin chi + v cos chi,   D = w.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurbulenceFrame {
    cos_chi: f64,
    sin_chi: f64,
}

impl TurbulenceFrame {
    /// The frame of a mean wind blowing from `from_deg` (clockwise from north).
    pub fn from_wind_direction(from_deg: f64) -> Self {
        let (s, c) = sincos_deg(from_deg);
        Self {
            cos_chi: -c,
            sin_chi: -s,
        }
    }

    /// (u_g, v_g, w_g) to NED.
    #[inline]
    pub fn to_ned(&self, t: [f64; 3]) -> [f64; 3] {
        [
            self.cos_chi * t[0] - self.sin_chi * t[1],
            self.sin_chi * t[0] + self.cos_chi * t[1],
            t[2],
        ]
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::numerics::gauss::NormalStream;
    use core::f64::consts::PI;

    fn cases() -> Vec<(f64, f64, DrydenParams)> {
        let mut v = Vec::new();
        for h in [10.0, 50.0, 200.0] {
            for kt in [15.0, 30.0, 45.0] {
                let w20 = kt * KNOT;
                v.push((h, kt, DrydenParams::low_altitude(h, w20, w20).unwrap()));
            }
        }
        v
    }

    #[test]
    fn low_altitude_formulas() {
        // h = 50 m = 164.04 ft: 0.177 + 0.000823 h = 0.31200.
        let h = 50.0;
        let hf = h / FT;
        let d = 0.177 + 0.000823 * hf;
        let w20 = 30.0 * KNOT;
        let s = low_altitude_intensities(h, w20).unwrap();
        assert!((s[2] - 0.1 * w20).abs() < 1e-15);
        assert!((s[0] - 0.1 * w20 / d.powf(0.4)).abs() < 1e-14 && s[0] == s[1]);
        let l = low_altitude_lengths(h).unwrap();
        assert!((l[2] - 50.0).abs() < 1e-12);
        assert!((l[0] - hf / d.powf(1.2) * FT).abs() < 1e-11 && l[0] == l[1]);
        // Worked numbers: L_u(50 m) = 663.69 ft = 202.29 m, sigma_u/sigma_w = 1.5934.
        assert!((l[0] - 202.29).abs() < 0.005, "L_u = {}", l[0]);
        assert!((s[0] / s[2] - 1.5934).abs() < 1e-3, "ratio {}", s[0] / s[2]);
        // Clamp at 10 ft: the ground gives the values at 10 ft.
        assert_eq!(
            low_altitude_lengths(0.0).unwrap(),
            low_altitude_lengths(10.0 * FT).unwrap()
        );
        assert_eq!(
            low_altitude_lengths(1.0).unwrap(),
            low_altitude_lengths(10.0 * FT).unwrap()
        );
        assert!((low_altitude_lengths(0.0).unwrap()[2] - 3.048).abs() < 1e-12);
        assert_eq!(
            low_altitude_intensities(0.5, w20).unwrap(),
            low_altitude_intensities(10.0 * FT, w20).unwrap()
        );
        // Validation.
        assert!(low_altitude_lengths(305.0).is_err());
        assert!(low_altitude_lengths(304.8).is_ok());
        assert!(low_altitude_lengths(-1.0).is_err());
        assert!(low_altitude_intensities(10.0, -1.0).is_err());
        assert!(DrydenParams::low_altitude(10.0, 5.0, 0.0).is_err());
        assert!(DrydenParams::new([1.0; 3], [1.0, 0.0, 1.0], 1.0).is_err());
        assert!(DrydenParams::new([1.0, f64::NAN, 1.0], [1.0; 3], 1.0).is_err());
        assert!(Dryden::new(DrydenParams::new([1.0; 3], [1.0; 3], 1.0).unwrap(), 0.0).is_err());
    }

    /// The PSDs integrate to sigma² over 0..inf: analytically (int (1+3x²)/(1+x²)² dx = pi/4 + 3 pi/4,
    /// int 1/(1+x²) = pi/2) and numerically, composite Simpson in ln(omega) over 24 decades.
    #[test]
    fn psd_integrates_to_variance() {
        for (_, _, p) in cases() {
            for c in 0..3 {
                let a = p.time_constant(c);
                let (lo, hi) = ((1e-12 / a).ln(), (1e12 / a).ln());
                let n = 200_000;
                let hstep = (hi - lo) / n as f64;
                let f = |x: f64| {
                    let w = x.exp();
                    p.psd(c, w) * w
                };
                let mut s = f(lo) + f(hi);
                for i in 1..n {
                    s += f(lo + i as f64 * hstep) * if i % 2 == 1 { 4.0 } else { 2.0 };
                }
                let integral = s * hstep / 3.0;
                let var = p.sigma[c] * p.sigma[c];
                assert!((integral / var - 1.0).abs() < 1e-9, "c={c}: {integral} vs {var}");
            }
        }
    }

    /// The implemented filter's |H(j w)|² equals pi Phi(w) (unit-intensity input) at every frequency;
    /// this is what fixes the gains, the lengths and the sqrt(3).
    #[test]
    fn filter_response_matches_psd() {
        for (_, _, p) in cases() {
            for c in 0..3 {
                let wb = 1.0 / p.time_constant(c);
                for i in -60..=60 {
                    let w = wb * 10f64.powf(f64::from(i) / 20.0);
                    let (re, im) = p.frequency_response(c, w);
                    let h2 = re * re + im * im;
                    let want = PI * p.psd(c, w);
                    assert!((h2 / want - 1.0).abs() < 1e-12, "c={c} w={w}: {h2} vs {want}");
                }
            }
        }
    }

    /// Variance normalisation of the discrete filter: C P_inf C^T = sigma², with P_inf from the
    /// discrete Lyapunov equation; and P_inf equals the continuous stationary covariance.
    #[test]
    fn stationary_variance_is_sigma_squared() {
        for dt in [1e-3, 0.05, 1.0] {
            for (_, _, p) in cases() {
                let d = Dryden::new(p, dt).unwrap();
                for c in 0..3 {
                    let f = d.discrete_filter(c);
                    let cv = nalgebra::Vector2::new(f.c[0], f.c[1]);
                    let var = (cv.transpose() * f.p_inf * cv)[(0, 0)];
                    let s2 = p.sigma[c] * p.sigma[c];
                    assert!((var / s2 - 1.0).abs() < 1e-9, "dt={dt} c={c}: {var} vs {s2}");
                    let want = if c == 0 {
                        Matrix2::new(1.0, 0.0, 0.0, 0.0)
                    } else {
                        Matrix2::new(0.5, 0.5, 0.5, 1.0)
                    };
                    assert!((f.p_inf - want).abs().max() < 1e-9, "dt={dt} c={c}: P_inf {}", f.p_inf);
                }
            }
        }
    }

    /// Exactness: the discrete model's autocovariance C Phi^k P_inf C^T equals the continuous R(k dt)
    /// at every lag, for a fine and a very coarse step (no discretisation error at any dt).
    #[test]
    fn discrete_autocovariance_equals_continuous() {
        for dt in [1e-3, 0.25, 2.0] {
            for (_, _, p) in cases() {
                let d = Dryden::new(p, dt).unwrap();
                for c in 0..3 {
                    let f = d.discrete_filter(c);
                    let cv = nalgebra::Vector2::new(f.c[0], f.c[1]);
                    let s2 = p.sigma[c] * p.sigma[c];
                    let mut m = f.p_inf; // Phi^k P_inf
                    let kmax = ((8.0 * p.time_constant(c) / dt) as usize).clamp(4, 20_000);
                    let stride = (kmax / 200).max(1);
                    for k in 0..=kmax {
                        if k % stride == 0 {
                            let got = (cv.transpose() * m * cv)[(0, 0)];
                            let want = p.autocovariance(c, k as f64 * dt);
                            assert!((got - want).abs() < 1e-9 * s2, "dt={dt} c={c} k={k}: {got} vs {want}");
                        }
                        m = f.phi * m;
                    }
                }
            }
        }
    }

    fn sample_stats(d: &mut Dryden, s: &mut NormalStream, n: usize, lags: &[usize]) -> ([f64; 3], Vec<[f64; 3]>) {
        let mut hist = vec![[0.0; 3]; n];
        for h in hist.iter_mut() {
            *h = d.step(&s.array::<5>());
        }
        let mut var = [0.0; 3];
        let mut cov = vec![[0.0; 3]; lags.len()];
        for c in 0..3 {
            var[c] = hist.iter().map(|y| y[c] * y[c]).sum::<f64>() / n as f64;
            for (j, &l) in lags.iter().enumerate() {
                cov[j][c] = (0..n - l).map(|k| hist[k][c] * hist[k + l][c]).sum::<f64>() / (n - l) as f64;
            }
        }
        (var, cov)
    }

    /// At a step as long as the time constant (dt = L_w/V) the sampled sequence still has variance
    /// sigma² and the lag-1 and lag-2 autocovariances R(dt), R(2 dt): the discretisation is exact.
    /// Control: the Euler-Maruyama discretisation of the same u filter at the same step has
    /// variance 1/(1 - p dt/2) = 2 sigma_u², which this test would reject.
    #[test]
    fn coarse_step_statistics_are_exact() {
        let p = DrydenParams::new([1.5, 1.5, 1.0], [20.0, 20.0, 8.0], 8.0).unwrap();
        let dt = 1.0; // = L_w / V; L_u/V = 2.5
        let mut d = Dryden::new(p, dt).unwrap();
        let mut s = NormalStream::for_process(31, 4);
        d.initialise(&s.array::<5>());
        let n = 400_000;
        let (var, cov) = sample_stats(&mut d, &mut s, n, &[1, 2]);
        for c in 0..3 {
            let s2 = p.sigma[c] * p.sigma[c];
            // sd of the variance estimate ~ sqrt(2 int rho² / T): 2a for u, 1.25a for v, w (MODEL.md).
            let a = p.time_constant(c);
            let sd = (if c == 0 { 2.0 } else { 1.25 } * a / (n as f64 * dt))
                .sqrt()
                .max((2.0 / n as f64).sqrt());
            assert!((var[c] / s2 - 1.0).abs() < 5.0 * sd, "c={c}: var {} vs {s2}", var[c]);
            for (j, lag) in [1.0, 2.0].iter().enumerate() {
                let want = p.autocovariance(c, lag * dt);
                assert!(
                    (cov[j][c] - want).abs() < 5.0 * sd * s2,
                    "c={c} lag={lag}: {} vs {want}",
                    cov[j][c]
                );
            }
        }
        // The Euler control.
        let a = p.time_constant(0);
        let (phi_e, g_e) = (1.0 - dt / a, p.sigma[0] * (2.0 * dt / a).sqrt());
        let mut x = 0.0;
        let mut acc = 0.0;
        let mut s2 = NormalStream::for_process(31, 5);
        for _ in 0..n {
            x = phi_e * x + g_e * s2.next_normal();
            acc += x * x;
        }
        let euler_var = acc / n as f64 / (p.sigma[0] * p.sigma[0]);
        assert!(
            (euler_var - 1.0 / (1.0 - 0.5 * dt / a)).abs() < 0.05,
            "Euler variance ratio {euler_var}"
        );
        assert!(
            euler_var > 1.2,
            "the Euler control should fail the exactness test: {euler_var}"
        );
    }

    /// Started with `initialise`, the turbulence has variance sigma² from step 0 on: an ensemble of
    /// 40 000 independent runs, checked at steps 0, 1 and 1000 against the chi-square 99.9 %
    /// interval (Wilson-Hilferty) of the ensemble variance; the zero start has variance 0 at step 0.
    #[test]
    fn stationary_from_the_first_step() {
        let p = DrydenParams::low_altitude(50.0, 30.0 * KNOT, 30.0 * KNOT).unwrap();
        let runs = 40_000usize;
        let checks = [0usize, 1, 1000];
        let mut sums = vec![[0.0f64; 3]; checks.len()];
        let mut corr12 = 0.0; // E[x_v1 x_v2] at step 0: 1/2
        let proto = Dryden::new(p, 1e-3).unwrap();
        for r in 0..runs {
            let mut s = NormalStream::for_process(77, r as u64);
            let mut d = proto.clone();
            d.initialise(&s.array::<5>());
            corr12 += d.state()[1] * d.state()[2];
            let mut j = 0;
            for k in 0..=checks[checks.len() - 1] {
                let y = d.step(&s.array::<5>());
                if k == checks[j] {
                    for c in 0..3 {
                        sums[j][c] += y[c] * y[c];
                    }
                    j += 1;
                }
            }
        }
        let nu = runs as f64;
        let z = 3.290_526_731_491_926;
        let wh = |z: f64| nu * (1.0 - 2.0 / (9.0 * nu) + z * (2.0 / (9.0 * nu)).sqrt()).powi(3) / nu;
        let (lo, hi) = (wh(-z), wh(z));
        for (j, k) in checks.iter().enumerate() {
            for c in 0..3 {
                let ratio = sums[j][c] / nu / (p.sigma[c] * p.sigma[c]);
                assert!(
                    lo < ratio && ratio < hi,
                    "step {k} component {c}: variance ratio {ratio} outside [{lo}, {hi}]"
                );
            }
        }
        let c12 = corr12 / nu;
        // var(x1 x2) = P11 P22 + P12² = 3/4.
        assert!((c12 - 0.5).abs() < z * (0.75f64 / nu).sqrt(), "E[x1 x2] = {c12}");
        let mut zero = proto.clone();
        assert_eq!(zero.step(&[1.0; 5]), [0.0; 3]);
    }

    #[test]
    fn step_consumes_five_normals_in_documented_order() {
        let p = DrydenParams::new([1.0, 2.0, 3.0], [10.0, 20.0, 30.0], 5.0).unwrap();
        let mut d = Dryden::new(p, 0.01).unwrap();
        // A unit impulse on each normal excites only its own component.
        for (i, comp) in [(0usize, 0usize), (1, 1), (2, 1), (3, 2), (4, 2)] {
            d.set_state([0.0; 5]);
            let mut n = [0.0; 5];
            n[i] = 1.0;
            assert_eq!(d.step(&n), [0.0; 3]);
            let y = d.output();
            for c in 0..3 {
                assert_eq!(y[c] != 0.0, c == comp, "normal {i} -> component {c}: {y:?}");
            }
        }
        assert_eq!(NORMALS_PER_STEP, 5);
        // Bit-reproducible from (seed, process).
        let run = || {
            let mut s = NormalStream::for_process(9, 1);
            let mut d = Dryden::stationary(p, 0.01, &mut s).unwrap();
            (0..1000).map(|_| d.step(&s.array::<5>())).collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn turbulence_frame_rotation() {
        // Wind from the west (270°) blows east: u along +E, v to its right = south, w down.
        let f = TurbulenceFrame::from_wind_direction(270.0);
        assert_eq!(f.to_ned([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]);
        assert_eq!(f.to_ned([0.0, 1.0, 0.0]), [-1.0, 0.0, 0.0]);
        assert_eq!(f.to_ned([0.0, 0.0, 1.0]), [0.0, 0.0, 1.0]);
        // From the north: u along -N (south), v to its right = west.
        let f = TurbulenceFrame::from_wind_direction(0.0);
        assert_eq!(f.to_ned([1.0, 0.0, 0.0]), [-1.0, 0.0, 0.0]);
        assert_eq!(f.to_ned([0.0, 1.0, 0.0]), [0.0, -1.0, 0.0]);
        // u is along the steady wind.
        let dir = 123.0;
        let w = crate::model::wind::steady::steady_wind_ned(4.0, dir, 0.0);
        let u = TurbulenceFrame::from_wind_direction(dir).to_ned([4.0, 0.0, 0.0]);
        assert!((u[0] - w[0]).abs() < 1e-14 && (u[1] - w[1]).abs() < 1e-14);
    }
}
