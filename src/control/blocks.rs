//! Channel-block storage of the design matrices for the simulation loop.
//!
//! The design model of eq. 15 decouples into four channels (z, phi, theta, psi), each owning the
//! design states [c, 4 + c, 8 + c] (integrated error, output, rate). With diagonal weights every
//! design matrix inherits that structure: K_LQR has three entries per row, P_v, L_v and the Lyapunov
//! matrices are block-diagonal with 3 x 3 blocks, P B has three entries per column. (SciPy's
//! solutions have exact zeros outside the blocks; ours have rounding there, below 1e-12 of the
//! largest entry.) Storing only the blocks turns the 12 x 12 products of every evaluation into
//! four 3 x 3 ones. The dense matrices stay the reference; construction refuses a matrix whose
//! off-block entries are not negligible.

use nalgebra::{Matrix3, SVector, Vector3, Vector4};

use super::design::{Mat4x12, Mat12, Mat12x4, N_X};
use crate::numerics::real::Real;
use crate::numerics::small::const_mat_vec;

/// Design-state indices of channel `c`.
#[inline]
pub const fn channel_states(c: usize) -> [usize; 3] {
    [c, 4 + c, 8 + c]
}

/// Relative size below which an off-block entry counts as rounding.
const OFF_BLOCK_TOLERANCE: f64 = 1e-10;

#[inline(always)]
fn gather<T: Real>(x: &SVector<T, N_X>, c: usize) -> Vector3<T> {
    let [a, b, d] = channel_states(c);
    Vector3::new(x[a], x[b], x[d])
}

/// A 12 x 12 matrix that is block-diagonal by channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelBlocks {
    blocks: [Matrix3<f64>; 4],
}

impl ChannelBlocks {
    /// The channel blocks of `m`, or `None` when `m` couples channels.
    pub fn from_dense(m: &Mat12) -> Option<Self> {
        let scale = m.amax().max(f64::MIN_POSITIVE);
        let mut blocks = [Matrix3::zeros(); 4];
        for i in 0..N_X {
            for j in 0..N_X {
                if i % 4 == j % 4 {
                    blocks[i % 4][(i / 4, j / 4)] = m[(i, j)];
                } else if m[(i, j)].abs() > OFF_BLOCK_TOLERANCE * scale {
                    return None;
                }
            }
        }
        Some(Self { blocks })
    }

    /// M x.
    #[inline(always)]
    pub fn mul<T: Real>(&self, x: &SVector<T, N_X>) -> SVector<T, N_X> {
        let mut out = SVector::<T, N_X>::zeros();
        for c in 0..4 {
            let y = const_mat_vec(&self.blocks[c], &gather(x, c));
            let [a, b, d] = channel_states(c);
            out[a] = y.x;
            out[b] = y.y;
            out[d] = y.z;
        }
        out
    }
}

/// A 4 x 12 gain whose row c reads only channel c's states (K_LQR), or the transpose of a 12 x 4
/// matrix whose column c is nonzero only there (P B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelGain {
    rows: [Vector3<f64>; 4],
}

impl ChannelGain {
    /// The channel rows of a 4 x 12 gain, or `None` when it couples channels.
    pub fn from_dense(k: &Mat4x12) -> Option<Self> {
        let scale = k.amax().max(f64::MIN_POSITIVE);
        let mut rows = [Vector3::zeros(); 4];
        for c in 0..4 {
            for j in 0..N_X {
                if j % 4 == c {
                    rows[c][j / 4] = k[(c, j)];
                } else if k[(c, j)].abs() > OFF_BLOCK_TOLERANCE * scale {
                    return None;
                }
            }
        }
        Some(Self { rows })
    }

    /// The channel rows of Mᵀ for a 12 x 4 matrix M.
    pub fn from_dense_transpose(m: &Mat12x4) -> Option<Self> {
        Self::from_dense(&m.transpose())
    }

    /// K x.
    #[inline(always)]
    pub fn mul<T: Real>(&self, x: &SVector<T, N_X>) -> Vector4<T> {
        // nalgebra's 3-vector dot: k0 x0 + k1 x1 + k2 x2, left to right (a loop, not a closure:
        // see `numerics::small`).
        let mut out = Vector4::<T>::zeros();
        for c in 0..4 {
            let (k, x) = (&self.rows[c], gather(x, c));
            out[c] = T::splat(k.x) * x.x + T::splat(k.y) * x.y + T::splat(k.z) * x.z;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::design::{DesignModel, LqrWeights, observer_design};
    use crate::model::vehicle::VehicleParams;

    #[test]
    fn block_products_agree_with_the_dense_design_matrices() {
        let d = DesignModel::new(&VehicleParams::paper_nominal());
        let k = d.lqr_gain(&LqrWeights::default()).unwrap();
        let obs = observer_design(&d.a_ref(&k), 0.1, 0.0, 0.0).unwrap();
        let x = SVector::<f64, N_X>::from_fn(|i, _| (1.3 * i as f64).cos());
        let kb = ChannelGain::from_dense(&k).unwrap();
        assert!((kb.mul(&x) - k * x).amax() < 1e-12);
        let lb = ChannelBlocks::from_dense(&obs.l_v).unwrap();
        assert!((lb.mul(&x) - obs.l_v * x).amax() < 1e-12);
        let pb = obs.p_tilde * d.b;
        let pbt = ChannelGain::from_dense_transpose(&pb).unwrap();
        assert!((pbt.mul(&x) - pb.transpose() * x).amax() < 1e-12);
    }

    #[test]
    fn coupled_matrices_are_refused() {
        let mut m = Mat12::identity();
        m[(0, 1)] = 0.5;
        assert!(ChannelBlocks::from_dense(&m).is_none());
        let mut k = Mat4x12::zeros();
        k[(0, 5)] = 1.0;
        assert!(ChannelGain::from_dense(&k).is_none());
    }
}
