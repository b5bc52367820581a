//! Closed-loop reference model MRAC augmenting the LQR baseline (eq. 22-36), as implemented here
//! (`docs/model.md` §4 gives every choice and why):
//!
//! - reference model  x_ref_dot = A_ref x_ref + B_ref y_c + L_v (x - x_ref),  A_ref = A - B K_LQR
//!   (eq. 22 prints `A_ref x`; `x_ref` is meant, erratum E14);
//! - control  u = u_bl + u_ad,  u_bl = -K_LQR x,  u_ad = -Theta_hat^T Phi_bar,  Phi_bar = [u_bl; Phi(x)];
//! - adaptive law  Theta_hat_dot = Gamma Phi_bar e^T P B,  e = x - x_ref, optionally restricted to the
//!   block structure of eq. 16 and passed through a projection operator that bounds each column;
//! - P is P~_v = P_v^-1 from eq. 24 when L_v is computed (the matrix eq. 31-32 make a Lyapunov
//!   matrix; eq. 34's "P" is read as P~_v), otherwise the solution of A_v^T P + P A_v = -I.

use nalgebra::{SMatrix, SVector, Vector4};
use serde::{Deserialize, Serialize};

use super::blocks::{ChannelBlocks, ChannelGain};
use super::controller::{ControlOutput, Controller, design_state};
use super::design::{self, DesignModel, Mat12, Mat12x4, N_X, l_v_paper};
use super::lqr::{Lqr, LqrSettings};
use crate::model::plant::Measurement;
use crate::model::vehicle::VehicleParams;
use crate::numerics::integrator::{LaneState, OdeState};
use crate::numerics::linalg::{self, LinalgError};
use crate::numerics::real::Real;
use crate::numerics::small::{add, const_mat_vec, dot, neg, norm, put, rows, scale, sub};

/// Number of regressor entries Phi(x) (eq. 16).
pub const N_PHI: usize = 13;
/// Number of extended regressor entries Phi_bar = [u_bl; Phi] (4 + 13).
pub const N_PHI_BAR: usize = 4 + N_PHI;

/// Adaptive parameter matrix Theta_hat (17 x 4): one column per input channel.
pub type ThetaHat = SMatrix<f64, N_PHI_BAR, 4>;

/// Where the observer-like gain L_v comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LvSource {
    /// From the Riccati equation of eq. 24 with nu (default).
    #[default]
    Computed,
    /// The printed diag(10 I4, 5 I4, I4) of eq. 25.
    Paper,
    /// L_v = 0: the classical open-loop reference model MRAC.
    Zero,
}

/// Which entries of Theta_hat adapt.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RegressorStructure {
    /// The structure of eq. 16: the u_bl rows adapt in every channel; each entry of Phi adapts only
    /// in the channel whose dynamics it appears in (g in z; |p|p, qr, f_z, f_y in roll; |q|q, rp,
    /// f_x, f_z in pitch; |r|r, pq, f_y, f_x in yaw). Default.
    #[default]
    Block,
    /// Every entry adapts in every channel (the literal eq. 34 without structure).
    Dense,
}

/// Projection operator bounding each column of Theta_hat (Lavretsky and Wise, ch. 11), applied in
/// the adaptive law and, after every integration step, as a radial clamp of each column onto
/// |column| <= theta_max.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectionSettings {
    /// Bound on the Euclidean norm of each column of Theta_hat.
    pub theta_max: f64,
    /// Width of the boundary layer, as a fraction (the projection starts acting at
    /// theta_max / sqrt(1 + epsilon)).
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
}

fn default_epsilon() -> f64 {
    0.1
}

/// Settings of the MRAC augmentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MracSettings {
    /// Adaptation gain Gamma (Gamma_Theta = gamma I_17; the paper uses 500).
    pub gamma: f64,
    /// nu of eq. 24 (the paper uses 0.1).
    pub nu: f64,
    /// Q_0 = q0 I in eq. 24 (unspecified in the paper; 0).
    pub q0: f64,
    /// R_0 = r0 I in eq. 24 (unspecified in the paper; 0).
    pub r0: f64,
    pub l_v: LvSource,
    pub regressor: RegressorStructure,
    pub projection: Option<ProjectionSettings>,
    /// sigma-modification (Ioannou and Kokotovic): the law gains the leakage -Gamma sigma
    /// Theta_hat, a pull towards 0 at the rate Gamma sigma (1/s). 0: off.
    #[serde(skip_serializing_if = "is_zero")]
    pub sigma: f64,
    /// e-modification (Narendra and Annaswamy): the leakage -Gamma mu |B^T P e| Theta_hat, which
    /// vanishes with the tracking error. 0: off.
    #[serde(skip_serializing_if = "is_zero")]
    pub e_modification: f64,
    /// Dead-zone: no adaptation while the tracking error's Lyapunov level sqrt(e^T P e) is at
    /// most this. 0: off.
    #[serde(skip_serializing_if = "is_zero")]
    pub dead_zone: f64,
    /// Normalised adaptation: the gradient term is divided by 1 + n Phi_bar^T Phi_bar, which
    /// bounds the adaptation rate however large the regressor. 0: off.
    #[serde(skip_serializing_if = "is_zero")]
    pub normalization: f64,
    /// Hedge the reference model with the input the motors could not deliver (pseudo-control
    /// hedging): x_ref_dot gains B (u_delivered - u), so saturation does not feed the adaptive law.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub hedging: bool,
    /// The LQR baseline the MRAC augments.
    pub baseline: LqrSettings,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for MracSettings {
    fn default() -> Self {
        Self {
            gamma: 500.0,
            nu: 0.1,
            q0: 0.0,
            r0: 0.0,
            l_v: LvSource::Computed,
            regressor: RegressorStructure::Block,
            projection: None,
            sigma: 0.0,
            e_modification: 0.0,
            dead_zone: 0.0,
            normalization: 0.0,
            hedging: false,
            baseline: LqrSettings::default(),
        }
    }
}

/// Number of adaptive parameters in the block structure of eq. 16 (16 u_bl entries + 1 + 3 x 4).
pub const N_BLOCK_PARAMS: usize = 29;
/// Number of adaptive parameters without structure (17 x 4).
pub const N_DENSE_PARAMS: usize = N_PHI_BAR * 4;

/// MRAC controller state: e_I (4) and x_ref (12) in `core`, and the `P` free entries of Theta_hat
/// in `theta` (the others are structurally zero and never integrated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MracState<const P: usize, T: Real = f64> {
    pub core: SVector<T, { 4 + N_X }>,
    pub theta: SVector<T, P>,
}

impl<const P: usize, T: Real> MracState<P, T> {
    /// Integrated tracking errors e_I.
    #[inline(always)]
    pub fn e_i(&self) -> Vector4<T> {
        rows::<4, _>(self.core.as_slice(), 0)
    }

    /// Reference model state x_ref.
    #[inline(always)]
    pub fn x_ref(&self) -> SVector<T, N_X> {
        rows::<N_X, _>(self.core.as_slice(), 4)
    }
}

impl<const P: usize, T: Real> OdeState for MracState<P, T> {
    type Real = T;

    #[inline(always)]
    fn set_axpy(&mut self, x: &Self, h: T, k: &Self) {
        self.core.set_axpy(&x.core, h, &k.core);
        self.theta.set_axpy(&x.theta, h, &k.theta);
    }

    #[inline(always)]
    fn add_rk4(&mut self, h: T, k1: &Self, k2: &Self, k3: &Self, k4: &Self) {
        self.core.add_rk4(h, &k1.core, &k2.core, &k3.core, &k4.core);
        self.theta.add_rk4(h, &k1.theta, &k2.theta, &k3.theta, &k4.theta);
    }

    #[inline(always)]
    fn is_finite(&self) -> T::Mask {
        (self.core.sum() + self.theta.sum()).is_finite()
    }
}

/// The regressor Phi(x) of eq. 16, as reconstructed (`docs/model.md` §4.3):
/// [g, |p|p, qr, f_z, f_y, |q|q, rp, f_x, f_z, |r|r, pq, f_y, f_x], where f is the specific force at
/// the body origin, f = [u_dot - vr + wq + g sin(theta), v_dot - wp + ur - g cos(theta) sin(phi),
/// w_dot - uq + vp - g cos(theta) cos(phi)] (the brackets of eq. 9 and 16).
#[inline(always)]
pub fn regressor<T: Real>(meas: &Measurement<T>, gravity: f64) -> SVector<T, N_PHI> {
    let (p, q, r) = (meas.rates.x, meas.rates.y, meas.rates.z);
    let f = &meas.specific_force;
    SVector::<T, N_PHI>::from([
        T::splat(gravity),
        p.abs() * p,
        q * r,
        f.z,
        f.y,
        q.abs() * q,
        r * p,
        f.x,
        f.z,
        r.abs() * r,
        p * q,
        f.y,
        f.x,
    ])
}

/// 0/1 mask of the adapting entries of Theta_hat.
pub fn structure_mask(structure: RegressorStructure) -> ThetaHat {
    match structure {
        RegressorStructure::Dense => ThetaHat::repeat(1.0),
        RegressorStructure::Block => {
            let mut m = ThetaHat::zeros();
            for row in 0..4 {
                for col in 0..4 {
                    m[(row, col)] = 1.0;
                }
            }
            m[(4, 0)] = 1.0;
            for row in 5..9 {
                m[(row, 1)] = 1.0;
            }
            for row in 9..13 {
                m[(row, 2)] = 1.0;
            }
            for row in 13..17 {
                m[(row, 3)] = 1.0;
            }
            m
        }
    }
}

/// The projection operator Proj(theta, y) for the convex function
/// f(theta) = ((1 + eps) |theta|^2 - theta_max^2) / (eps theta_max^2): where f > 0 and y points
/// outward, the outward component of y is scaled down by f, so |theta| never exceeds theta_max.
#[inline]
pub fn project(
    theta: &SVector<f64, N_PHI_BAR>,
    y: &SVector<f64, N_PHI_BAR>,
    settings: &ProjectionSettings,
) -> SVector<f64, N_PHI_BAR> {
    let tmax2 = settings.theta_max * settings.theta_max;
    let n2 = theta.norm_squared();
    let f = ((1.0 + settings.epsilon) * n2 - tmax2) / (settings.epsilon * tmax2);
    let outward = theta.dot(y);
    if f > 0.0 && outward > 0.0 {
        y - theta * (f * outward / n2)
    } else {
        *y
    }
}

/// [`project`] applied to every column of Theta_hat at once, over the compact parameter vector:
/// `theta` the parameters, `d_theta` their raw update (replaced by the projected one), `slots`
/// the (row, column) of each parameter.
#[inline(always)]
pub fn project_columns<T: Real>(theta: &[T], d_theta: &mut [T], slots: &[(usize, usize)], proj: &ProjectionSettings) {
    let mut n2 = [T::zero(); 4];
    let mut outward = [T::zero(); 4];
    for ((t, d), &(_, col)) in theta.iter().zip(d_theta.iter()).zip(slots) {
        n2[col] += *t * *t;
        outward[col] += *t * *d;
    }
    let tmax2 = proj.theta_max * proj.theta_max;
    let (a, b, c) = (
        T::splat(1.0 + proj.epsilon),
        T::splat(tmax2),
        T::splat(proj.epsilon * tmax2),
    );
    let mut scale = [T::zero(); 4];
    for j in 0..4 {
        let f = (a * n2[j] - b) / c;
        let pushes_out = f.gt(T::zero()) & outward[j].gt(T::zero());
        scale[j] = T::select(pushes_out, f * outward[j] / n2[j], T::zero());
    }
    for ((d, t), &(_, col)) in d_theta.iter_mut().zip(theta).zip(slots) {
        *d -= scale[col] * *t;
    }
}

/// Consecutive free entries of one column of Theta_hat: parameters `theta..theta + len` are
/// the rows `phi..phi + len` of Phi_bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Run {
    theta: usize,
    phi: usize,
    len: usize,
}

/// Each column's free entries as two runs (the second may be empty), known at compile time so
/// that the loops over Theta_hat have constant bounds and no bounds checks: the block structure
/// of eq. 16 (u_bl rows, then the column's own rows of Phi) for [`N_BLOCK_PARAMS`], every row for
/// [`N_DENSE_PARAMS`]. [`Mrac::new`] checks them against the structure mask.
const fn column_runs<const P: usize>() -> [[Run; 2]; 4] {
    const fn run(theta: usize, phi: usize, len: usize) -> Run {
        Run { theta, phi, len }
    }
    const fn col(c: usize) -> [Run; 2] {
        [run(c * N_PHI_BAR, 0, N_PHI_BAR), run((c + 1) * N_PHI_BAR, N_PHI_BAR, 0)]
    }
    if P == N_BLOCK_PARAMS {
        [
            [run(0, 0, 5), run(5, 5, 0)],
            [run(5, 0, 4), run(9, 5, 4)],
            [run(13, 0, 4), run(17, 9, 4)],
            [run(21, 0, 4), run(25, 13, 4)],
        ]
    } else {
        [col(0), col(1), col(2), col(3)]
    }
}

/// The (row, column) of each parameter that [`column_runs`] describes, in parameter order.
fn slots_of_runs<const P: usize>() -> Vec<(usize, usize)> {
    let mut slots = Vec::new();
    for (col, runs) in column_runs::<P>().iter().enumerate() {
        for run in runs {
            slots.extend((run.phi..run.phi + run.len).map(|row| (row, col)));
        }
    }
    slots
}

/// The MRAC controller designed on one nominal model, with `P` adaptive parameters: the free
/// entries of Theta_hat, [`N_BLOCK_PARAMS`] for the block structure, [`N_DENSE_PARAMS`] dense.
#[derive(Debug, Clone, PartialEq)]
pub struct Mrac<const P: usize> {
    pub baseline: Lqr,
    pub a_ref: Mat12,
    pub l_v: Mat12,
    /// The Lyapunov matrix P of the adaptive law.
    pub p: Mat12,
    /// P B, precomputed (12 x 4).
    pub p_b: Mat12x4,
    /// L_v and (P B)ᵀ by channel, for the simulation loop.
    l_v_blocks: ChannelBlocks,
    p_b_t_blocks: ChannelGain,
    pub gamma: f64,
    /// Entry (row of Phi_bar, column = input channel) of Theta_hat that each parameter is, in
    /// column-major order.
    pub slots: [(usize, usize); P],
    pub projection: Option<ProjectionSettings>,
    /// The robust modifications of the law (all off by default; see [`MracSettings`]).
    pub sigma: f64,
    pub e_modification: f64,
    pub dead_zone: f64,
    pub normalization: f64,
    pub hedging: bool,
    gravity: f64,
}

/// The MRAC with the block structure of eq. 16.
pub type MracBlock = Mrac<N_BLOCK_PARAMS>;
/// The MRAC with every entry of Theta_hat adapting.
pub type MracDense = Mrac<N_DENSE_PARAMS>;

impl<const P: usize> Mrac<P> {
    /// Designs the MRAC; `settings.regressor` must have exactly `P` free entries.
    pub fn new(nominal: &VehicleParams, settings: &MracSettings) -> Result<Self, LinalgError> {
        let mask = structure_mask(settings.regressor);
        let mut slots = [(0usize, 0usize); P];
        let mut n = 0;
        for col in 0..4 {
            for row in 0..N_PHI_BAR {
                if mask[(row, col)] != 0.0 {
                    if n < P {
                        slots[n] = (row, col);
                    }
                    n += 1;
                }
            }
        }
        if n != P {
            return Err(LinalgError::Dimensions(format!(
                "{:?} has {n} adaptive parameters, not {P}",
                settings.regressor
            )));
        }
        let baseline = Lqr::new(nominal, &settings.baseline)?;
        let design: &DesignModel = &baseline.design;
        let a_ref = design.a_ref(&baseline.k_lqr);
        let (l_v, p) = match settings.l_v {
            LvSource::Computed => {
                let obs = design::observer_design(&a_ref, settings.nu, settings.q0, settings.r0)?;
                (obs.l_v, obs.p_tilde)
            }
            LvSource::Paper => {
                let l_v = l_v_paper();
                (l_v, design::lyapunov(&(a_ref - l_v), &Mat12::identity())?)
            }
            LvSource::Zero => (Mat12::zeros(), design::lyapunov(&a_ref, &Mat12::identity())?),
        };
        if !linalg::is_hurwitz(&design::dyn_of(&(a_ref - l_v))) {
            return Err(LinalgError::NoStabilisingSolution);
        }
        let p_b = p * design.b;
        if slots_of_runs::<P>() != slots {
            return Err(LinalgError::Dimensions(format!(
                "{:?}: the parameter runs do not match the structure",
                settings.regressor
            )));
        }
        Ok(Self {
            l_v_blocks: ChannelBlocks::from_dense(&l_v).ok_or(LinalgError::Coupled("observer-like gain L_v"))?,
            p_b_t_blocks: ChannelGain::from_dense_transpose(&p_b)
                .ok_or(LinalgError::Coupled("adaptive-law matrix P B"))?,
            p_b,
            baseline,
            a_ref,
            l_v,
            p,
            gamma: settings.gamma,
            slots,
            projection: settings.projection,
            sigma: settings.sigma,
            e_modification: settings.e_modification,
            dead_zone: settings.dead_zone,
            normalization: settings.normalization,
            hedging: settings.hedging,
            gravity: nominal.gravity,
        })
    }

    /// Theta_hat (17 x 4) of a state, structural zeros included.
    pub fn theta_hat(&self, s: &MracState<P>) -> ThetaHat {
        let mut m = ThetaHat::zeros();
        for (p, &(row, col)) in self.slots.iter().enumerate() {
            m[(row, col)] = s.theta[p];
        }
        m
    }

    /// Squared norm of each column of Theta_hat.
    #[inline(always)]
    fn column_norms_squared<T: Real>(&self, theta: &SVector<T, P>) -> [T; 4] {
        let mut n2 = [T::zero(); 4];
        for (t, &(_, col)) in theta.as_slice().iter().zip(&self.slots) {
            n2[col] += *t * *t;
        }
        n2
    }
}

impl<const P: usize> Controller for Mrac<P> {
    type State<T: Real> = MracState<P, T>;

    fn initial_state(&self, meas: &Measurement) -> MracState<P> {
        // The reference model starts where the plant is, so e(0) = 0; Theta_hat starts at 0.
        let mut core = SVector::<f64, { 4 + N_X }>::zeros();
        core.fixed_rows_mut::<N_X>(4)
            .copy_from(&design_state(&Vector4::zeros(), meas));
        MracState {
            core,
            theta: SVector::zeros(),
        }
    }

    fn splat_state<T: Real>(one: &MracState<P>) -> MracState<P, T> {
        MracState {
            core: one.core.map(T::splat),
            theta: one.theta.map(T::splat),
        }
    }

    fn load_lane<T: Real>(state: &mut MracState<P, T>, i: usize, one: &MracState<P>) {
        state.core.load(i, &one.core);
        state.theta.load(i, &one.theta);
    }

    fn lane_state<T: Real>(state: &MracState<P, T>, i: usize) -> MracState<P> {
        MracState {
            core: state.core.map(|v| v.lane(i)),
            theta: state.theta.map(|v| v.lane(i)),
        }
    }

    #[inline(always)]
    fn evaluate<T: Real>(
        &self,
        meas: &Measurement<T>,
        y_c: &Vector4<T>,
        s: &MracState<P, T>,
        ds: &mut MracState<P, T>,
    ) -> ControlOutput<T> {
        let x = design_state(&s.e_i(), meas);
        let x_ref = s.x_ref();
        let k = &self.baseline.k_blocks;
        let u_bl = neg(&k.mul(&x));

        let mut phi_bar = SVector::<T, N_PHI_BAR>::zeros();
        put(phi_bar.as_mut_slice(), 0, &u_bl);
        put(phi_bar.as_mut_slice(), 4, &regressor(meas, self.gravity));

        // u_ad = -Theta_hat^T Phi_bar over the free entries, column by column (the hot loop).
        let phi: &[T] = phi_bar.as_slice();
        let theta: &[T] = s.theta.as_slice();
        let runs = const { column_runs::<P>() };
        let mut u_ad = [T::zero(); 4];
        for (u, col) in u_ad.iter_mut().zip(&runs) {
            let mut acc = T::zero();
            for run in col {
                for (t, f) in theta[run.theta..][..run.len].iter().zip(&phi[run.phi..][..run.len]) {
                    acc += *t * *f;
                }
            }
            *u = -acc;
        }

        let e = sub(&x, &x_ref);
        // A_ref x_ref = A x_ref - B (K x_ref), with the structured products of the design model.
        let design = &self.baseline.design;
        let x_ref_dot = add(
            &add(
                &sub(&design.a_times(&x_ref), &design.b_times(&k.mul(&x_ref))),
                &design.b_ref_times(y_c),
            ),
            &self.l_v_blocks.mul(&e),
        );
        put(ds.core.as_mut_slice(), 0, &sub(&meas.outputs(), y_c));
        put(ds.core.as_mut_slice(), 4, &x_ref_dot);

        // Theta_hat_dot = Gamma Phi_bar (e^T P B): entry (row, col) is Gamma Phi_bar[row] (B^T P e)[col].
        let b_pe = self.p_b_t_blocks.mul(&e);
        let gamma = T::splat(self.gamma);
        let gain = if self.normalization > 0.0 {
            gamma / (T::splat(1.0) + T::splat(self.normalization) * (T::zero() + dot(&phi_bar, &phi_bar)))
        } else {
            gamma
        };
        let e_pb: [T; 4] = scale(&b_pe, gain).into();
        let d_theta: &mut [T] = ds.theta.as_mut_slice();
        for (g, col) in e_pb.iter().zip(&runs) {
            for run in col {
                for (d, f) in d_theta[run.theta..][..run.len]
                    .iter_mut()
                    .zip(&phi[run.phi..][..run.len])
                {
                    *d = *f * *g;
                }
            }
        }
        if self.sigma > 0.0 || self.e_modification > 0.0 {
            let leak = gamma * (T::splat(self.sigma) + T::splat(self.e_modification) * norm(&b_pe));
            for (d, t) in d_theta.iter_mut().zip(theta) {
                *d -= leak * *t;
            }
        }
        if self.dead_zone > 0.0 {
            let inside = dot(&e, &const_mat_vec(&self.p, &e)).le(T::splat(self.dead_zone * self.dead_zone));
            for d in d_theta.iter_mut() {
                *d = T::select(inside, T::zero(), *d);
            }
        }
        if let Some(proj) = &self.projection {
            project_columns(theta, d_theta, &self.slots, proj);
        }
        let u_ad = Vector4::from(u_ad);
        ControlOutput {
            u: add(&u_bl, &u_ad),
            u_bl,
        }
    }

    #[inline(always)]
    fn after_step<T: Real>(&self, s: &mut MracState<P, T>) {
        // The projection operator bounds Theta_hat in continuous time only; a high-gain RK4 step
        // can still leave the ball, so each column is pulled back radially onto it.
        if let Some(proj) = &self.projection {
            let tmax = T::splat(proj.theta_max);
            let mut shrink = self.column_norms_squared(&s.theta);
            for n2 in &mut shrink {
                *n2 = T::select(n2.sqrt().gt(tmax), tmax / n2.sqrt(), T::splat(1.0));
            }
            for (t, &(_, col)) in s.theta.as_mut_slice().iter_mut().zip(&self.slots) {
                *t *= shrink[col];
            }
        }
    }

    #[inline(always)]
    fn hedge<T: Real>(&self, deficit: &Vector4<T>, saturated: T::Mask, ds: &mut MracState<P, T>) {
        if self.hedging {
            let dx_ref = self.baseline.design.b_times(deficit);
            for (d, h) in ds.core.as_mut_slice()[4..].iter_mut().zip(dx_ref.iter()) {
                *d = T::select(saturated, *d + *h, *d);
            }
        }
    }

    #[inline(always)]
    fn theta_hat_norm<T: Real>(&self, s: &MracState<P, T>) -> T {
        norm(&s.theta)
    }

    fn reference_outputs(&self, s: &MracState<P>) -> Option<Vector4<f64>> {
        Some(s.core.fixed_rows::<4>(8).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_mask_follows_eq16() {
        let m = structure_mask(RegressorStructure::Block);
        assert_eq!(m.sum(), 16.0 + 1.0 + 4.0 * 3.0);
        assert_eq!(m[(4, 0)], 1.0);
        assert_eq!(m[(4, 1)], 0.0);
        assert_eq!(m[(12, 2)], 1.0);
        assert_eq!(m[(13, 2)], 0.0);
        assert_eq!(structure_mask(RegressorStructure::Dense).sum(), 68.0);
    }

    #[test]
    fn projection_keeps_the_norm_bounded_and_leaves_the_interior_alone() {
        let s = ProjectionSettings {
            theta_max: 2.0,
            epsilon: 0.1,
        };
        let mut theta = SVector::<f64, N_PHI_BAR>::zeros();
        theta[0] = 1.0;
        let y = SVector::<f64, N_PHI_BAR>::repeat(0.3);
        assert_eq!(
            project(&theta, &y, &s),
            y,
            "inside theta_max/sqrt(1+eps) nothing changes"
        );
        // On the outer boundary (f = 1) the outward component is removed entirely.
        theta[0] = 2.0;
        let py = project(&theta, &y, &s);
        assert!(theta.dot(&py).abs() < 1e-12);
        // Inward directions are never altered.
        let inward = -y;
        assert_eq!(project(&theta, &inward, &s), inward);
    }

    #[test]
    fn mrac_design_builds_for_every_lv_source() {
        let p = VehicleParams::paper_nominal();
        for l_v in [LvSource::Computed, LvSource::Paper, LvSource::Zero] {
            let m = MracBlock::new(
                &p,
                &MracSettings {
                    l_v,
                    ..Default::default()
                },
            )
            .unwrap();
            assert!(
                m.p.symmetric_eigenvalues().min() > 0.0,
                "{l_v:?}: P must be positive definite"
            );
        }
    }

    #[test]
    fn the_compact_projection_equals_the_textbook_operator_column_by_column() {
        let dense = MracSettings {
            regressor: RegressorStructure::Dense,
            ..Default::default()
        };
        let m = MracDense::new(&VehicleParams::paper_nominal(), &dense).unwrap();
        let proj = ProjectionSettings {
            theta_max: 1.0,
            epsilon: 0.2,
        };
        // Columns inside the ball, in the boundary layer, and outside it, with outward updates.
        let scale = [0.2, 1.0, 2.0, 0.9];
        let theta: Vec<f64> = (0..N_DENSE_PARAMS)
            .map(|i| 0.1 * ((i * 7 % 11) as f64 - 3.0) * scale[i / N_PHI_BAR])
            .collect();
        let raw: Vec<f64> = (0..N_DENSE_PARAMS).map(|i| ((i * 5 % 13) as f64 - 4.0) * 0.3).collect();
        let mut d = raw.clone();
        project_columns(&theta, &mut d, &m.slots, &proj);
        let mut changed = 0;
        for j in 0..4 {
            let col = |v: &[f64]| SVector::<f64, N_PHI_BAR>::from_column_slice(&v[j * N_PHI_BAR..(j + 1) * N_PHI_BAR]);
            let expected = project(&col(&theta), &col(&raw), &proj);
            assert!((col(&d) - expected).amax() < 1e-12, "column {j}");
            changed += (col(&d) != col(&raw)) as usize;
        }
        assert!(changed >= 1, "the test data must exercise the projection");
        // The after-step clamp holds every column to theta_max.
        let mut s = MracState {
            core: SVector::zeros(),
            theta: SVector::from_column_slice(&theta),
        };
        let clamped = MracDense {
            projection: Some(proj),
            ..m
        };
        clamped.after_step(&mut s);
        let th = clamped.theta_hat(&s);
        for j in 0..4 {
            assert!(
                th.column(j).norm() <= 1.0 + 1e-12,
                "column {j}: {}",
                th.column(j).norm()
            );
        }
        assert!(
            (th.column(2).norm() - 1.0).abs() < 1e-12,
            "a column outside the ball is pulled onto it"
        );
    }

    #[test]
    fn parameter_slots_follow_the_mask() {
        let p = VehicleParams::paper_nominal();
        let m = MracBlock::new(&p, &MracSettings::default()).unwrap();
        let mask = structure_mask(RegressorStructure::Block);
        for &(row, col) in &m.slots {
            assert_eq!(mask[(row, col)], 1.0);
        }
        assert_eq!(slots_of_runs::<N_BLOCK_PARAMS>(), m.slots);
        assert!(
            MracDense::new(&p, &MracSettings::default()).is_err(),
            "a dense controller needs the dense structure"
        );
        let dense = MracSettings {
            regressor: RegressorStructure::Dense,
            ..Default::default()
        };
        let d = MracDense::new(&p, &dense).unwrap();
        assert_eq!(d.slots[17], (0, 1));
        assert_eq!(slots_of_runs::<N_DENSE_PARAMS>(), d.slots);
    }
}
